//! `hawkmoth serve`: Start the gRPC service (the main job): hawkmoth.v1 Simulation/Analysis/Control services, health,
//! reflection, on loopback unless `--addr` says otherwise. The server itself is the `hawkmoth-grpc` crate (whose
//! `hawkmoth-server` binary serves it alone).

use super::prelude::*;

/// The options of `hawkmoth serve`.
pub type Args = hawkmoth_grpc::cli::ServeArgs;

/// Runs `hawkmoth serve`.
pub fn run(a: Args) -> Result<()> {
    hawkmoth_grpc::cli::serve(a).map_err(CliError::Other)
}
