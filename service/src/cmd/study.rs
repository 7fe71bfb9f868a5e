//! `hawkmoth study`: the closed-loop studies (speed, wing mass, bandwidth, Floquet, envelope).

use super::prelude::*;

/// The options of `hawkmoth study`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// speed, wing-mass, bandwidth, floquet or envelope.
    #[arg(value_enum)]
    pub study: crate::control_cmds::StudyArg,
    /// Which variables the averaged model of the bandwidth and floquet studies averages: velocity (the
    /// thesis's) or momentum (first order; the continuous servo designed on the momentum-averaged model).
    #[arg(long, value_enum, default_value_t = Coordinates::Velocity)]
    pub averaging: Coordinates,
    /// Plot to this .svg or .png file (bandwidth and floquet studies).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth study`.
pub fn run(Args { model, study, averaging, plot, json }: Args) -> Result<()> {
    crate::control_cmds::study(&model, study, averaging, plot.as_deref(), json)
}
