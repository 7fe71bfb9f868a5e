//! `hawkmoth floquet`: periodic orbits, the exact hover and Floquet exponents beside the averaged poles.

use super::prelude::*;

/// The options of `hawkmoth floquet`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// RK4 steps per wing beat.
    #[arg(long, default_value_t = 200)]
    pub steps_per_beat: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth floquet`.
pub fn run(Args { model, steps_per_beat, json }: Args) -> Result<()> {
    crate::hover_cmds::floquet(&model, steps_per_beat, json)
}
