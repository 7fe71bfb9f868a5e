//! Argument parsing and dispatch of the subcommands.

use clap::{Parser, Subcommand};

pub use crate::support::{CliError, Result};

/// Modelling and control of a hovering flapping-wing micro air vehicle (hawkmoth).
#[derive(Debug, Parser)]
#[command(name = "hawkmoth", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Equilibrium of the averaged model at hover or a forward speed (Tables 4.1, 4.3).
    Trim(crate::cmd::trim::Args),
    /// Averaged linear model about the trim: A, B, C, D, poles, DC SVD, stroke Jacobian (eqs. 4.7–4.15).
    Linearize(crate::cmd::linearize::Args),
    /// Open-loop simulation from the trim (optionally perturbed); writes CSV.
    /// Exits 3 if the run diverges (the samples before it are written).
    Simulate(crate::cmd::simulate::Args),
    /// Trade studies of section 4.3 (Tables 4.6, 4.7).
    Sweep(crate::cmd::sweep::Args),
    /// LQ-servo design on the averaged hover model (section 5.1): gains, closed-loop poles, crossovers.
    Lqr(crate::cmd::lqr::Args),
    /// Closed-loop step commands on the linear, averaged and/or time-periodic model (Figs. 5.10–5.31).
    /// Exits 3 if a run diverges (its samples up to then are written).
    Scenario(crate::cmd::scenario::Args),
    /// Closed-loop studies: speed (largest step followed), wing-mass (the heaviest wings each controller
    /// flies, beside the heaviest that can hover at all), bandwidth (where averaging stops being valid, in
    /// the time domain), floquet (the same from closed-loop Floquet multipliers), envelope (fastest steady
    /// climb, descent and horizontal flight on exact periodic orbits).
    Study(crate::cmd::study::Args),
    /// Periodic orbits and Floquet exponents beside the averaged poles (beyond the thesis): the orbit at
    /// the averaged trim controls, the exact hover with its beat-to-beat map, the lift peak, and the
    /// closed-loop Floquet multipliers of the three feedback kinds.
    Floquet(crate::cmd::floquet::Args),
    /// Validity maps over wing mass x flapping frequency from the exact periodic hover of Model 2: the
    /// error of first- and second-order averaging, the cost of neglecting wing mass, the averaged against
    /// the Floquet growth rate, and the fastest stable closed loop (beyond the thesis).
    Map(crate::cmd::map::Args),
    /// Start the gRPC service (the main job): hawkmoth.v1 Simulation/Analysis/Control services, health,
    /// reflection. Loopback only unless --addr says otherwise.
    Serve(crate::cmd::serve::Args),
    /// Ask a running server for its health (exit 0 if SERVING): for container HEALTHCHECKs.
    Health(crate::cmd::health::Args),
    /// Model 3 (section 2.2.4, Fig. 5.32): the flap driven by a resonant drive; its hover power, hover
    /// orbit with the inner flap loop, and a closed-loop run of the hierarchical controller.
    Model3(crate::cmd::model3::Args),
    /// List every parameter with its unit, default and description.
    Params(crate::cmd::params::Args),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Trim(a) => crate::cmd::trim::run(a),
        Command::Model3(a) => crate::cmd::model3::run(a),
        Command::Linearize(a) => crate::cmd::linearize::run(a),
        Command::Simulate(a) => crate::cmd::simulate::run(a),
        Command::Sweep(a) => crate::cmd::sweep::run(a),
        Command::Lqr(a) => crate::cmd::lqr::run(a),
        Command::Scenario(a) => crate::cmd::scenario::run(a),
        Command::Study(a) => crate::cmd::study::run(a),
        Command::Floquet(a) => crate::cmd::floquet::run(a),
        Command::Map(a) => crate::cmd::map::run(a),
        Command::Serve(a) => crate::cmd::serve::run(a),
        Command::Health(a) => crate::cmd::health::run(a),
        Command::Params(a) => crate::cmd::params::run(a),
    }
}
