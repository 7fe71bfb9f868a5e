//! Serving: the tonic server with health, reflection, an optional bearer token, bounded work and
//! graceful shutdown.

use super::convert::status;
use super::pb;
use super::sessions::{Limits, Store};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::Duration;
use tokio::sync::Semaphore;
use tonic::{Request, Status};

/// Which bounded pool a call's work waits in. Each kind of call has its own, so short calls are never
/// queued behind long ones; the long scenarios get one slot per core, which is all the throughput CPU-bound
/// work can have and leaves the scheduler room for the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pool {
    /// ComputeTrim, Linearize, LinearizeBeatMap, DesignLqr, CreateSession (milliseconds each).
    Analysis,
    /// Step and Simulate on sessions.
    Simulation,
    /// RunScenario and every value of RunSweep (seconds each).
    Scenario,
}

/// Jobs of a pool running at once (the rest wait): bounded so a burst cannot start hundreds of threads.
fn jobs(pool: Pool) -> &'static Semaphore {
    static SIM: OnceLock<Semaphore> = OnceLock::new();
    static ANALYSIS: OnceLock<Semaphore> = OnceLock::new();
    static SCENARIO: OnceLock<Semaphore> = OnceLock::new();
    let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
    match pool {
        Pool::Simulation => SIM.get_or_init(|| Semaphore::new(cores * 2)),
        Pool::Analysis => ANALYSIS.get_or_init(|| Semaphore::new(cores * 2)),
        Pool::Scenario => SCENARIO.get_or_init(|| Semaphore::new(cores)),
    }
}

/// Set when the server starts shutting down: every running job watches it and stops.
pub static SHUTDOWN: OnceLock<Arc<AtomicBool>> = OnceLock::new();

fn shutdown_flag() -> Arc<AtomicBool> {
    SHUTDOWN.get_or_init(|| Arc::new(AtomicBool::new(false))).clone()
}

/// Whether the server is shutting down.
pub fn shutting_down() -> bool {
    shutdown_flag().load(Ordering::Relaxed)
}

/// A slot of a bounded pool, held for as long as a job runs (streams included).
pub async fn job_permit(pool: Pool) -> Result<tokio::sync::SemaphorePermit<'static>, Status> {
    if shutting_down() {
        return Err(Status::unavailable("server is shutting down"));
    }
    jobs(pool).acquire().await.map_err(|_| Status::unavailable("server is shutting down"))
}

/// Runs `f` on the blocking pool in the simulation pool; core errors become statuses. The work stops
/// (core's [`hawkmoth::cancel`]) when this future is dropped (the client cancelled or its deadline passed)
/// or the server shuts down.
pub async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
) -> Result<T, Status> {
    blocking_in(Pool::Simulation, f).await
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

/// [`blocking`] in the scenario pool.
pub async fn scenario_job<T: Send + 'static>(
    f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
) -> Result<T, Status> {
    blocking_in(Pool::Scenario, f).await
}

/// [`blocking`] in the analysis pool.
pub async fn analysis<T: Send + 'static>(
    f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
) -> Result<T, Status> {
    blocking_in(Pool::Analysis, f).await
}

async fn blocking_in<T: Send + 'static>(
    pool: Pool,
    f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
) -> Result<T, Status> {
    let _permit = job_permit(pool).await?;
    let guard = CancelOnDrop::new();
    let flags = [guard.flag(), shutdown_flag()];
    let r = tokio::task::spawn_blocking(move || hawkmoth::cancel::cancellable(&flags, f))
        .await
        .map_err(|e| Status::internal(format!("worker failed: {e}")))?
        .map_err(status);
    drop(guard);
    r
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

/// Server options.
#[derive(Debug, Clone)]
pub struct Options {
    /// Listen address.
    pub addr: SocketAddr,
    /// Bearer tokens accepted on the hawkmoth services, one per tenant (health and reflection stay open);
    /// empty: no token required. A tenant sees only the sessions created with its token.
    pub tokens: Vec<String>,
    /// Session limits.
    pub limits: Limits,
    /// How long in-flight calls may run after SIGINT/SIGTERM.
    pub drain: Duration,
}

/// Who is calling: the index of the bearer token it presented (0 when the server requires none). Sessions
/// belong to the tenant that created them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tenant(pub usize);

/// The caller's tenant (set by the token check; the default when no token is configured).
pub fn tenant<T>(req: &Request<T>) -> Tenant {
    req.extensions().get::<Tenant>().copied().unwrap_or_default()
}

/// Equality that takes the same time wherever the strings differ (a token check must not leak how much
/// of a guess was right).
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

fn check_token(tokens: Arc<[String]>) -> impl Fn(Request<()>) -> Result<Request<()>, Status> + Clone {
    move |mut req: Request<()>| {
        if tokens.is_empty() {
            return Ok(req);
        }
        let given = req
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .map(str::as_bytes);
        // Every token is compared, so the time does not tell which one matched.
        let found = given.and_then(|g| {
            tokens.iter().enumerate().fold(None, |hit, (i, t)| if same(g, t.as_bytes()) { Some(i) } else { hit })
        });
        match found {
            Some(i) => {
                req.extensions_mut().insert(Tenant(i + 1));
                Ok(req)
            }
            None => Err(Status::unauthenticated("missing or wrong bearer token")),
        }
    }
}

async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        let mut term =
            tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()).expect("SIGTERM handler");
        tokio::select! {
            _ = ctrl_c => {},
            _ = term.recv() => {},
        }
    }
    #[cfg(not(unix))]
    let _ = ctrl_c.await;
}

/// The fully qualified service names, for health.
pub const SERVICES: [&str; 3] =
    ["hawkmoth.v1.SimulationService", "hawkmoth.v1.AnalysisService", "hawkmoth.v1.ControlService"];

/// Serves on `opts.addr` until SIGINT/SIGTERM, then drains for at most `drain`. Prints the bound address
/// (`hawkmoth serving on …`), which tests and scripts read when binding port 0.
pub async fn serve(opts: Options) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let listener = tokio::net::TcpListener::bind(opts.addr).await?;
    let local = listener.local_addr()?;
    println!("hawkmoth serving on {local}");
    use std::io::Write;
    let _ = std::io::stdout().flush();
    serve_with(listener, opts, shutdown_signal()).await
}

/// Serves on an already bound `listener` until `shutdown` completes, then drains for at most
/// `opts.drain` (`opts.addr` is not used): the server in-process, for tests and embedding.
pub async fn serve_with(
    listener: tokio::net::TcpListener,
    opts: Options,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
    let store = Arc::new(Store::new(opts.limits));
    let (health_reporter, health_service) = tonic_health::server::health_reporter();
    health_reporter.set_service_status("", tonic_health::ServingStatus::Serving).await;
    for s in SERVICES {
        health_reporter.set_service_status(s, tonic_health::ServingStatus::Serving).await;
    }
    let reflection_v1 = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1()?;
    let reflection_v1alpha = tonic_reflection::server::Builder::configure()
        .register_encoded_file_descriptor_set(pb::FILE_DESCRIPTOR_SET)
        .register_encoded_file_descriptor_set(tonic_health::pb::FILE_DESCRIPTOR_SET)
        .build_v1alpha()?;
    let auth = check_token(opts.tokens.clone().into());
    const MAX_MESSAGE: usize = 4 * 1024 * 1024;
    let sim = pb::simulation_service_server::SimulationServiceServer::new(super::simulation::Simulation {
        store: store.clone(),
    })
    .max_decoding_message_size(MAX_MESSAGE);
    let ana = pb::analysis_service_server::AnalysisServiceServer::new(super::analysis::Analysis)
        .max_decoding_message_size(MAX_MESSAGE);
    let ctl = pb::control_service_server::ControlServiceServer::new(super::control::Control)
        .max_decoding_message_size(MAX_MESSAGE);
    // Reap idle sessions every 10 s.
    let reaper_store = store.clone();
    tokio::spawn(async move {
        let mut tick = tokio::time::interval(Duration::from_secs(10));
        loop {
            tick.tick().await;
            reaper_store.reap();
        }
    });
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    // TCP_NODELAY: small responses must not wait for a delayed ACK (a 40 ms tail otherwise).
    let server = tonic::transport::Server::builder()
        .tcp_nodelay(true)
        .layer(super::deadline::DeadlineLayer)
        .add_service(health_service)
        .add_service(reflection_v1)
        .add_service(reflection_v1alpha)
        .add_service(tonic::service::interceptor::InterceptedService::new(sim, auth.clone()))
        .add_service(tonic::service::interceptor::InterceptedService::new(ana, auth.clone()))
        .add_service(tonic::service::interceptor::InterceptedService::new(ctl, auth))
        .serve_with_incoming_shutdown(tokio_stream::wrappers::TcpListenerStream::new(listener), async {
            let _ = stop_rx.await;
        });
    let mut server = Box::pin(server);
    tokio::select! {
        r = &mut server => return Ok(r?),
        _ = shutdown => {}
    }
    eprintln!("hawkmoth: shutting down, draining for at most {:?}", opts.drain);
    // Running work stops at its next poll; calls still arriving are answered UNAVAILABLE.
    shutdown_flag().store(true, Ordering::Relaxed);
    health_reporter.set_service_status("", tonic_health::ServingStatus::NotServing).await;
    let _ = stop_tx.send(());
    match tokio::time::timeout(opts.drain, server).await {
        Ok(r) => Ok(r?),
        Err(_) => {
            eprintln!("hawkmoth: drain timed out; exiting");
            Ok(())
        }
    }
}
