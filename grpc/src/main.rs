//! `hawkmoth-server`: the gRPC service alone (no plotting, no report, no analysis commands), as the
//! container runs it. `hawkmoth-server serve` takes the options of `hawkmoth serve`; `hawkmoth-server
//! health` probes a running server (exit 0 if SERVING).

use clap::Parser;
use hawkmoth_grpc::cli::{health, serve, HealthArgs, ServeArgs};

/// The hawkmoth gRPC service.
#[derive(Debug, Parser)]
#[command(name = "hawkmoth-server", version, about)]
enum Command {
    /// Serve hawkmoth.v1 (Simulation, Analysis, Control), health and reflection until SIGINT/SIGTERM.
    Serve(ServeArgs),
    /// Ask a running server for its health: exit 0 if SERVING.
    Health(HealthArgs),
}

fn main() {
    let r = match Command::parse() {
        Command::Serve(a) => serve(a),
        Command::Health(a) => health(a).map(|()| println!("SERVING")),
    };
    if let Err(e) = r {
        eprintln!("hawkmoth-server: {e}");
        std::process::exit(1);
    }
}
