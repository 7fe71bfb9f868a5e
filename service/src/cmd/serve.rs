//! `hawkmoth serve`: Start the gRPC service (the main job): hawkmoth.v1 Simulation/Analysis/Control services, health,

use super::prelude::*;

/// The options of `hawkmoth serve`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Listen address (use 0.0.0.0:50051 inside a container).
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub addr: std::net::SocketAddr,
    /// File holding a bearer token the hawkmoth services then require (health and reflection stay open).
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

/// Runs `hawkmoth serve`.
pub fn run(Args { addr, token_file, max_sessions, idle_timeout, drain }: Args) -> Result<()> {
    let token = match token_file {
        Some(p) => {
            let t = std::fs::read_to_string(&p)?.trim().to_string();
            if t.is_empty() {
                return Err(CliError::Other(format!("{}: empty token", p.display())));
            }
            Some(t)
        }
        None => None,
    };
    if !addr.ip().is_loopback() && token.is_none() {
        eprintln!("hawkmoth: warning: serving on {addr} without --token-file: anyone who can reach it can use it");
    }
    let opts = crate::grpc::server::Options {
        addr,
        token,
        limits: crate::grpc::sessions::Limits {
            max_sessions,
            idle_timeout: std::time::Duration::from_secs(idle_timeout),
            ..Default::default()
        },
        drain: std::time::Duration::from_secs(drain),
    };
    let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
    rt.block_on(crate::grpc::server::serve(opts)).map_err(|e| CliError::Other(format!("server: {e}")))
}
