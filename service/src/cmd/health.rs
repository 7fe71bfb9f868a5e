//! `hawkmoth health`: Ask a running server for its health (exit 0 if SERVING): for container HEALTHCHECKs.

use super::prelude::*;

/// The options of `hawkmoth health`.
pub type Args = hawkmoth_grpc::cli::HealthArgs;

/// Runs `hawkmoth health`.
pub fn run(a: Args) -> Result<()> {
    hawkmoth_grpc::cli::health(a).map_err(CliError::Other)?;
    emit("SERVING")
}
