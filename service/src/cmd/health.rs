//! `hawkmoth health`: Ask a running server for its health (exit 0 if SERVING): for container HEALTHCHECKs.

use super::prelude::*;

/// The options of `hawkmoth health`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Server address.
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub addr: std::net::SocketAddr,
}

/// Runs `hawkmoth health`.
pub fn run(Args { addr }: Args) -> Result<()> {
    let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
    rt.block_on(async {
        let ch = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))
            .map_err(|e| CliError::Other(e.to_string()))?
            .connect_timeout(std::time::Duration::from_secs(2))
            .timeout(std::time::Duration::from_secs(2))
            .connect()
            .await
            .map_err(|e| CliError::Other(format!("cannot reach {addr}: {e}")))?;
        let mut c = tonic_health::pb::health_client::HealthClient::new(ch);
        let r = c
            .check(tonic_health::pb::HealthCheckRequest { service: String::new() })
            .await
            .map_err(|e| CliError::Other(format!("health check failed: {e}")))?;
        if r.into_inner().status == tonic_health::pb::health_check_response::ServingStatus::Serving as i32 {
            emit("SERVING")
        } else {
            Err(CliError::Other("not serving".into()))
        }
    })
}
