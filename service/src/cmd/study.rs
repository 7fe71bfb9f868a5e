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
    /// Plot to this .svg or .png file (bandwidth and floquet studies).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth study`.
pub fn run(Args { model, study, plot, json }: Args) -> Result<()> {
    crate::control_cmds::study(&model, study, plot.as_deref(), json)
}
