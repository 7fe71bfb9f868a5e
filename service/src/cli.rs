//! Argument parsing and dispatch of the subcommands.

use crate::support::{ModelArg, ModelArgs};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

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
    Lqr {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        weights: crate::control_cmds::WeightArgs,
        /// Search the pitch and integrator weights for this input crossover (rad/s) instead of using
        /// the weights as given (Table 5.1's design families).
        #[arg(long)]
        crossover: Option<f64>,
        /// Write the singular values of every loop map (Figs. 5.2–5.9) to this .json or .csv file.
        #[arg(long)]
        loops: Option<PathBuf>,
        /// Plot those singular values to this .svg file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Closed-loop step commands on the linear, averaged and/or time-periodic model (Figs. 5.10–5.31).
    /// Exits 3 if a run diverges (its samples up to then are written).
    Scenario {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        weights: crate::control_cmds::WeightArgs,
        /// Step command NAME=VALUE with NAME in u, w (m/s), theta_deg. Repeatable.
        #[arg(long = "command", value_name = "NAME=VALUE")]
        commands: Vec<String>,
        /// linear, averaged, periodic or all.
        #[arg(long, value_enum, default_value = "all")]
        fidelity: crate::control_cmds::FidelityChoice,
        /// Simulated time (s).
        #[arg(long, default_value_t = 5.0)]
        duration: f64,
        /// Model the controller is designed on (default: the flown model).
        #[arg(long, value_enum)]
        controller_model: Option<ModelArg>,
        /// RK4 steps per wing beat (periodic model; the others take a tenth).
        #[arg(long, default_value_t = 100)]
        steps_per_beat: usize,
        /// Write every N-th step.
        #[arg(long, default_value_t = 10)]
        decimate: usize,
        /// When the continuous servo's output is recomputed: stage (every RK4 stage) or step (once per
        /// step, held: what a plant + controller co-simulation at the step does).
        #[arg(long, value_enum, default_value = "stage")]
        control_update: crate::control_cmds::UpdateArg,
        /// Operating point of the periodic run: exact (hover on the exact periodic orbit, the run
        /// starts there) or averaged (the thesis's first-order averaged trim).
        #[arg(long, value_enum, default_value = "exact")]
        trim: crate::hover_cmds::TrimArg,
        /// Feedback on the periodic model about the exact hover: beat-map (discrete LQ servo on the
        /// beat-to-beat map), beat-map-amplitude (the same with the flap amplitude as a fourth control;
        /// the CSV gains a d_phi_m column), beat-mean (the continuous design fed the beat mean) or
        /// continuous (the thesis's servo fed the instantaneous state). The averaged trim always uses
        /// continuous.
        #[arg(long, value_enum, default_value = "beat-map")]
        feedback: crate::hover_cmds::FeedbackArg,
        /// CSV output file, or - for standard output.
        #[arg(long, default_value = "-")]
        csv: String,
        /// Plot the runs to this .svg file.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Closed-loop studies: speed (largest step followed), wing-mass (the heaviest wings each controller
    /// flies, beside the heaviest that can hover at all), bandwidth (where averaging stops being valid, in
    /// the time domain), floquet (the same from closed-loop Floquet multipliers), envelope (fastest steady
    /// climb, descent and horizontal flight on exact periodic orbits).
    Study {
        #[command(flatten)]
        model: ModelArgs,
        /// speed, wing-mass, bandwidth, floquet or envelope.
        #[arg(value_enum)]
        study: crate::control_cmds::StudyArg,
        /// Plot to this .svg file (bandwidth and floquet studies).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Periodic orbits and Floquet exponents beside the averaged poles (beyond the thesis): the orbit at
    /// the averaged trim controls, the exact hover with its beat-to-beat map, the lift peak, and the
    /// closed-loop Floquet multipliers of the three feedback kinds.
    Floquet {
        #[command(flatten)]
        model: ModelArgs,
        /// RK4 steps per wing beat.
        #[arg(long, default_value_t = 200)]
        steps_per_beat: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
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
    /// Regenerate docs/reproduction.md: the thesis's tables beside our numbers.
    Reproduce(crate::cmd::reproduce::Args),
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Trim(a) => crate::cmd::trim::run(a),
        Command::Model3(a) => crate::cmd::model3::run(a),
        Command::Linearize(a) => crate::cmd::linearize::run(a),
        Command::Simulate(a) => crate::cmd::simulate::run(a),
        Command::Sweep(a) => crate::cmd::sweep::run(a),
        Command::Lqr { model, weights, crossover, loops, plot, json } => {
            crate::control_cmds::lqr(&model, &weights, crossover, loops.as_deref(), plot.as_deref(), json)
        }
        Command::Scenario {
            model,
            weights,
            commands,
            fidelity,
            duration,
            controller_model,
            steps_per_beat,
            decimate,
            control_update,
            trim,
            feedback,
            csv,
            plot,
        } => crate::control_cmds::scenario(crate::control_cmds::ScenarioArgs {
            control_update,
            trim,
            feedback: feedback.into(),
            model: &model,
            weights: &weights,
            commands: &commands,
            fidelity,
            duration,
            controller_model: controller_model.map(Into::into),
            steps_per_beat,
            decimate,
            csv: &csv,
            plot: plot.as_deref(),
        }),
        Command::Study { model, study, plot, json } => crate::control_cmds::study(&model, study, plot.as_deref(), json),
        Command::Floquet { model, steps_per_beat, json } => crate::hover_cmds::floquet(&model, steps_per_beat, json),
        Command::Serve(a) => crate::cmd::serve::run(a),
        Command::Health(a) => crate::cmd::health::run(a),
        Command::Params(a) => crate::cmd::params::run(a),
        Command::Reproduce(a) => crate::cmd::reproduce::run(a),
    }
}
