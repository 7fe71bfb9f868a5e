//! `hawkmoth linearize`: Averaged linear model about the trim: A, B, C, D, poles, DC SVD, stroke Jacobian (eqs. 4.7–4.15).

use super::prelude::*;

/// The options of `hawkmoth linearize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Averaging order, 1 or 2.
    #[arg(long, default_value_t = 1)]
    pub order: u32,
    /// Second order's transformation: stroboscopic (the thesis; the averaged state is the state at
    /// mid-downstroke) or mean (the averaged state is the beat mean, as hover on the exact orbit is defined).
    #[arg(long, value_enum, default_value_t = GaugeArg::Stroboscopic)]
    pub gauge: GaugeArg,
    /// Forward speed of the operating point (m/s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub speed: f64,
    /// Trim with free body pitch in forward flight (see `trim --help`).
    #[arg(long)]
    pub free_pitch: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth linearize`.
pub fn run(Args { model, order, gauge, speed, free_pitch, json }: Args) -> Result<()> {
    check_speed(speed)?;
    let avg = averaged(&model, order, gauge)?;
    let t = trim_with(&avg, speed, unknowns(free_pitch))?;
    let ss = linearize(&avg, &t);
    let svd = dc_svd(&ss).ok();
    let jac = stroke_jacobian(&Averaged::first(avg.plant().clone()), &t)?;
    let out = output::LinearOut::new(avg.plant().model(), order, &ss, svd, jac)?;
    if json {
        print_json(&out)
    } else {
        emit(&out.text())
    }
}
