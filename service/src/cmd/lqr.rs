//! `hawkmoth lqr`: LQ-servo design on the averaged hover model (section 5.1).

use super::prelude::*;

/// The options of `hawkmoth lqr`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub weights: crate::control_cmds::WeightArgs,
    /// Search the pitch and integrator weights for this input crossover (rad/s) instead of using
    /// the weights as given (Table 5.1's design families).
    #[arg(long, allow_negative_numbers = true)]
    pub crossover: Option<f64>,
    /// Which variables the design's averaged model averages: velocity (the thesis's) or momentum (first order; Model
    /// 2's averaged hover within 0.5 deg of the exact orbit's).
    #[arg(long, value_enum, default_value_t = Coordinates::Velocity)]
    pub averaging: Coordinates,
    /// Write the singular values of every loop map (Figs. 5.2–5.9) to this .json or .csv file.
    #[arg(long)]
    pub loops: Option<PathBuf>,
    /// Plot those singular values to this .svg or .png file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth lqr`.
pub fn run(Args { model, weights, crossover, averaging, loops, plot, json }: Args) -> Result<()> {
    crate::control_cmds::lqr(&model, &weights, crossover, averaging, loops.as_deref(), plot.as_deref(), json)
}
