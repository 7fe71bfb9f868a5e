//! Serving: the tonic server with health, reflection, an optional bearer token, bounded work and
//! graceful shutdown.

use super::pb;
use super::runtime::{Runtime, Tenant};
use super::sessions::{Limits, Store};
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use tonic::{Request, Status};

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

/// Equality that takes the same time wherever the strings differ (a token check must not leak how much
/// of a guess was right).
fn same(a: &[u8], b: &[u8]) -> bool {
    a.len() == b.len() && a.iter().zip(b).fold(0u8, |d, (x, y)| d | (x ^ y)) == 0
}

/// The token of an `authorization: Bearer <token>` header; the scheme is case-insensitive (RFC 6750 §2.1,
/// RFC 9110 §11.1).
fn bearer(header: &str) -> Option<&str> {
    let (scheme, token) = header.trim().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim_start())
}

fn check_token(tokens: Arc<[String]>) -> impl Fn(Request<()>) -> Result<Request<()>, Status> + Clone {
    move |mut req: Request<()>| {
        if tokens.is_empty() {
            return Ok(req);
        }
        let given =
            req.metadata().get("authorization").and_then(|v| v.to_str().ok()).and_then(bearer).map(str::as_bytes);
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
    let rt = Runtime::new();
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
        rt: rt.clone(),
    })
    .max_decoding_message_size(MAX_MESSAGE);
    let ana = pb::analysis_service_server::AnalysisServiceServer::new(super::analysis::Analysis { rt: rt.clone() })
        .max_decoding_message_size(MAX_MESSAGE);
    let ctl = pb::control_service_server::ControlServiceServer::new(super::control::Control { rt: rt.clone() })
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
        .http2_max_header_list_size(super::sizes::HTTP2_HEADER_LIST)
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
    rt.shut_down();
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
