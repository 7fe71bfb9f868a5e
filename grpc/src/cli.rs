//! The server's own command line, shared by `hawkmoth serve` / `hawkmoth health` and the lean
//! `hawkmoth-server` binary (the one the container runs): the options, start-up and the health probe.

use std::path::PathBuf;

/// The options of `serve`.
#[derive(Debug, clap::Args)]
pub struct ServeArgs {
    /// Listen address (use 0.0.0.0:50051 inside a container).
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub addr: std::net::SocketAddr,
    /// File of bearer tokens the hawkmoth services then require, one per line, one per tenant: a tenant sees
    /// only its own sessions (health and reflection stay open).
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// Most sessions at once.
    #[arg(long, default_value_t = 1024)]
    pub max_sessions: usize,
    /// Seconds after which an untouched session is dropped.
    #[arg(long, default_value_t = 900)]
    pub idle_timeout: u64,
    /// Seconds in-flight calls may run after SIGINT/SIGTERM.
    #[arg(long, default_value_t = 4)]
    pub drain: u64,
}

/// The options of `health`.
#[derive(Debug, clap::Args)]
pub struct HealthArgs {
    /// Server address.
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub addr: std::net::SocketAddr,
}

/// Serves until SIGINT/SIGTERM (see [`crate::server::serve`]); an error is one line for stderr.
pub fn serve(ServeArgs { addr, token_file, max_sessions, idle_timeout, drain }: ServeArgs) -> Result<(), String> {
    let tokens: Vec<String> = match token_file {
        Some(p) => {
            let text = std::fs::read_to_string(&p).map_err(|e| format!("cannot read `{}`: {e}", p.display()))?;
            let t: Vec<String> = text.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect();
            if t.is_empty() {
                return Err(format!("{}: no token in it", p.display()));
            }
            t
        }
        None => Vec::new(),
    };
    if !addr.ip().is_loopback() && tokens.is_empty() {
        eprintln!("hawkmoth: warning: serving on {addr} without --token-file: anyone who can reach it can use it");
    }
    let opts = crate::server::Options {
        addr,
        tokens,
        limits: crate::sessions::Limits {
            max_sessions,
            idle_timeout: std::time::Duration::from_secs(idle_timeout),
            ..Default::default()
        },
        drain: std::time::Duration::from_secs(drain),
    };
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build().map_err(|e| e.to_string())?;
    rt.block_on(crate::server::serve(opts)).map_err(|e| format!("server: {e}"))
}

/// Asks a running server for its health: `Ok` if it is SERVING (for container HEALTHCHECKs).
pub fn health(HealthArgs { addr }: HealthArgs) -> Result<(), String> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build().map_err(|e| e.to_string())?;
    rt.block_on(async {
        let ch = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))
            .map_err(|e| e.to_string())?
            .connect_timeout(std::time::Duration::from_secs(2))
            .timeout(std::time::Duration::from_secs(2))
            .connect()
            .await
            .map_err(|e| format!("cannot reach {addr}: {e}"))?;
        let mut c = tonic_health::pb::health_client::HealthClient::new(ch);
        let r = c
            .check(tonic_health::pb::HealthCheckRequest { service: String::new() })
            .await
            .map_err(|e| format!("health check failed: {e}"))?;
        if r.into_inner().status == tonic_health::pb::health_check_response::ServingStatus::Serving as i32 {
            Ok(())
        } else {
            Err("not serving".into())
        }
    })
}
