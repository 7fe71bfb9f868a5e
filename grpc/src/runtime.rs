//! What every call's work runs on: bounded pools, the server's shutdown flag, cancellation when a call is
//! dropped, the caller's deadline and tenant. One [`Runtime`] per server, held by its services (so a second
//! server in the same process has its own pools and its own shutdown).

use super::convert::status;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use tokio::sync::{OwnedSemaphorePermit, Semaphore};
use tonic::{Request, Status};

/// Which bounded pool a call's work waits in. Each kind of call has its own, so short calls are never
/// queued behind long ones; the long scenarios get one slot per core, which is all the throughput CPU-bound
/// work can have and leaves the scheduler room for the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pool {
    /// ComputeTrim, Linearize, LinearizeBeatMap, DesignLqr, CreateSession (milliseconds each).
    Analysis,
    /// The analysis calls that shoot for a periodic orbit on a fine grid (more than
    /// [`HEAVY_STEPS_PER_BEAT`]): seconds each, so they wait here, per tenant, and never fill the pool the
    /// cheap calls need.
    Heavy,
    /// Step and Simulate on sessions.
    Simulation,
    /// RunScenario and every value of RunSweep (seconds each).
    Scenario,
}

/// One server's pools and shutdown flag; clones share them.
#[derive(Debug, Clone)]
pub struct Runtime(Arc<Inner>);

/// Steps per beat above which an orbit search is heavy (about a second of one core at this many; the
/// work grows in proportion).
pub const HEAVY_STEPS_PER_BEAT: usize = 1000;
/// Most steps per beat an analysis call's orbit search may use (about 15 s of one core for the beat map of
/// Model 2); finer grids are for the CLI, which has no other callers to keep waiting.
pub const MAX_ANALYSIS_STEPS_PER_BEAT: usize = 20_000;

#[derive(Debug)]
struct Inner {
    simulation: Arc<Semaphore>,
    analysis: Arc<Semaphore>,
    heavy: Arc<Semaphore>,
    heavy_slots: usize,
    /// Heavy calls running per tenant: one tenant's queue cannot take every heavy slot.
    heavy_per_tenant: std::sync::Mutex<std::collections::HashMap<usize, Arc<Semaphore>>>,
    scenario: Arc<Semaphore>,
    /// Set when the server starts shutting down: every running job watches it and stops.
    shutdown: Arc<AtomicBool>,
}

impl Default for Runtime {
    fn default() -> Self {
        Runtime::new()
    }
}

impl Runtime {
    /// Pools sized to the machine: jobs of a pool running at once (the rest wait), bounded so a burst
    /// cannot start hundreds of threads.
    pub fn new() -> Self {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        Runtime(Arc::new(Inner {
            simulation: Arc::new(Semaphore::new(cores * 2)),
            analysis: Arc::new(Semaphore::new(cores * 2)),
            heavy: Arc::new(Semaphore::new(cores)),
            heavy_slots: cores,
            heavy_per_tenant: Default::default(),
            scenario: Arc::new(Semaphore::new(cores)),
            shutdown: Arc::new(AtomicBool::new(false)),
        }))
    }

    fn pool(&self, pool: Pool) -> &Arc<Semaphore> {
        match pool {
            Pool::Simulation => &self.0.simulation,
            Pool::Analysis => &self.0.analysis,
            Pool::Heavy => &self.0.heavy,
            Pool::Scenario => &self.0.scenario,
        }
    }

    /// Whether the server is shutting down.
    pub fn shutting_down(&self) -> bool {
        self.0.shutdown.load(Ordering::Relaxed)
    }

    /// Starts shutting down: running work stops at its next poll, new work is refused.
    pub fn shut_down(&self) {
        self.0.shutdown.store(true, Ordering::Relaxed);
    }

    /// A slot of a bounded pool, held for as long as a job runs (streams included).
    pub async fn permit(&self, pool: Pool) -> Result<OwnedSemaphorePermit, Status> {
        if self.shutting_down() {
            return Err(Status::unavailable("server is shutting down"));
        }
        self.pool(pool).clone().acquire_owned().await.map_err(|_| Status::unavailable("server is shutting down"))
    }

    /// Runs `f` on the blocking pool in the simulation pool; core errors become statuses. The work stops
    /// (core's [`hawkmoth::cancel`]) when this future is dropped (the client cancelled or its deadline
    /// passed) or the server shuts down.
    pub async fn blocking<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
    ) -> Result<T, Status> {
        self.blocking_in(Pool::Simulation, f).await
    }

    /// [`Runtime::blocking`] in the scenario pool.
    pub async fn scenario_job<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
    ) -> Result<T, Status> {
        self.blocking_in(Pool::Scenario, f).await
    }

    /// An analysis call whose cost is an orbit search on `steps_per_beat` steps per beat: refused over
    /// [`MAX_ANALYSIS_STEPS_PER_BEAT`], run in the analysis pool up to [`HEAVY_STEPS_PER_BEAT`], else in the
    /// heavy lane, where each tenant runs at most half of its slots (at least one) at once.
    pub async fn orbit_analysis<T: Send + 'static>(
        &self,
        tenant: Tenant,
        steps_per_beat: usize,
        f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
    ) -> Result<T, Status> {
        if steps_per_beat > MAX_ANALYSIS_STEPS_PER_BEAT {
            return Err(Status::resource_exhausted(format!(
                "steps_per_beat: an analysis call searches its orbit on at most {MAX_ANALYSIS_STEPS_PER_BEAT} steps per beat, got {steps_per_beat}"
            )));
        }
        if steps_per_beat <= HEAVY_STEPS_PER_BEAT {
            return self.blocking_in(Pool::Analysis, f).await;
        }
        let mine = {
            let mut m = self.0.heavy_per_tenant.lock().unwrap_or_else(|e| e.into_inner());
            let share = (self.0.heavy_slots / 2).max(1);
            m.entry(tenant.0).or_insert_with(|| Arc::new(Semaphore::new(share))).clone()
        };
        let _mine = mine.acquire_owned().await.map_err(|_| Status::unavailable("server is shutting down"))?;
        self.blocking_in(Pool::Heavy, f).await
    }

    /// [`Runtime::blocking`] in the analysis pool.
    pub async fn analysis<T: Send + 'static>(
        &self,
        f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
    ) -> Result<T, Status> {
        self.blocking_in(Pool::Analysis, f).await
    }

    async fn blocking_in<T: Send + 'static>(
        &self,
        pool: Pool,
        f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
    ) -> Result<T, Status> {
        let _permit = self.permit(pool).await?;
        let guard = CancelOnDrop::new();
        let flags = [guard.flag(), self.0.shutdown.clone()];
        let r = tokio::task::spawn_blocking(move || hawkmoth::cancel::cancellable(&flags, f))
            .await
            .map_err(|e| Status::internal(format!("worker failed: {e}")))?
            .map_err(status);
        drop(guard);
        r
    }
}

/// When the client's `grpc-timeout` (its deadline, sent with the request) runs out, if it sent one. A
/// streaming call's handler returns at once, so the streams keep their own watch on it.
pub fn deadline_of<T>(req: &tonic::Request<T>) -> Option<tokio::time::Instant> {
    let v = req.metadata().get("grpc-timeout")?.to_str().ok()?;
    let d = super::deadline::parse_timeout(v)?.saturating_sub(super::deadline::MARGIN);
    tokio::time::Instant::now().checked_add(d)
}

/// Resolves at `deadline` (never without one).
pub async fn until(deadline: Option<tokio::time::Instant>) {
    match deadline {
        Some(d) => tokio::time::sleep_until(d).await,
        None => std::future::pending().await,
    }
}

/// Sets a flag when dropped: a request future dropped by a cancelled or timed-out call stops its work.
#[derive(Default)]
pub struct CancelOnDrop(Arc<AtomicBool>);

impl CancelOnDrop {
    /// A new, unset guard.
    pub fn new() -> Self {
        CancelOnDrop(Arc::new(AtomicBool::new(false)))
    }
    /// The flag the worker polls.
    pub fn flag(&self) -> Arc<AtomicBool> {
        self.0.clone()
    }
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

/// Who is calling: the index of the bearer token it presented (0 when the server requires none). Sessions
/// belong to the tenant that created them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tenant(pub usize);

/// The caller's tenant (set by the token check; the default when no token is configured).
pub fn tenant<T>(req: &Request<T>) -> Tenant {
    req.extensions().get::<Tenant>().copied().unwrap_or_default()
}
