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

/// CPU-heavy jobs running at once (the rest wait): bounded so a burst cannot start hundreds of threads.
fn jobs() -> &'static Semaphore {
    static JOBS: OnceLock<Semaphore> = OnceLock::new();
    JOBS.get_or_init(|| Semaphore::new(std::thread::available_parallelism().map_or(2, |n| n.get()) * 4))
}

/// A slot of the bounded work pool, held for as long as a CPU-heavy job runs (streams included).
pub async fn job_permit() -> Result<tokio::sync::SemaphorePermit<'static>, Status> {
    jobs().acquire().await.map_err(|_| Status::unavailable("server is shutting down"))
}

/// Runs CPU-heavy work on the blocking pool, bounded by [`jobs`]; core errors become statuses.
pub async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> hawkmoth::Result<T> + Send + 'static,
) -> Result<T, Status> {
    let _permit = job_permit().await?;
    tokio::task::spawn_blocking(f).await.map_err(|e| Status::internal(format!("worker failed: {e}")))?.map_err(status)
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
    /// Bearer token required on the hawkmoth services (health and reflection stay open).
    pub token: Option<String>,
    /// Session limits.
    pub limits: Limits,
    /// How long in-flight calls may run after SIGINT/SIGTERM.
    pub drain: Duration,
}

fn check_token(token: Option<Arc<str>>) -> impl Fn(Request<()>) -> Result<Request<()>, Status> + Clone {
    move |req: Request<()>| {
        let Some(t) = &token else { return Ok(req) };
        let ok = req
            .metadata()
            .get("authorization")
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "))
            .is_some_and(|v| v == &**t);
        if ok {
            Ok(req)
        } else {
            Err(Status::unauthenticated("missing or wrong bearer token"))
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
    let auth = check_token(opts.token.as_deref().map(Arc::from));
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
    let server = tonic::transport::Server::builder()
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
