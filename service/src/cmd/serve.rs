//! `hawkmoth serve`: Start the gRPC service (the main job): hawkmoth.v1 Simulation/Analysis/Control services, health,

use super::prelude::*;

/// The options of `hawkmoth serve`.
#[derive(Debug, clap::Args)]
pub struct Args {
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

/// Runs `hawkmoth serve`.
pub fn run(Args { addr, token_file, max_sessions, idle_timeout, drain }: Args) -> Result<()> {
    let tokens: Vec<String> = match token_file {
        Some(p) => {
            let text = std::fs::read_to_string(&p)
                .map_err(|e| CliError::Other(format!("cannot read `{}`: {e}", p.display())))?;
            let t: Vec<String> = text.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect();
            if t.is_empty() {
                return Err(CliError::Other(format!("{}: no token in it", p.display())));
            }
            t
        }
        None => Vec::new(),
    };
    if !addr.ip().is_loopback() && tokens.is_empty() {
        eprintln!("hawkmoth: warning: serving on {addr} without --token-file: anyone who can reach it can use it");
    }
    let opts = crate::grpc::server::Options {
        addr,
        tokens,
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
