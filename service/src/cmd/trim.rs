//! `hawkmoth trim`: Equilibrium of the averaged model at hover or a forward speed (Tables 4.1, 4.3).

use super::prelude::*;

/// The options of `hawkmoth trim`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Forward speed (m/s); the body stays vertical.
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub speed: f64,
    #[command(flatten)]
    pub averaging: AveragingArgs,
    /// In forward flight, solve for body pitch, phi_0 and alpha_m (alpha_0 held) instead of keeping
    /// the body vertical and solving for the three controls.
    #[arg(long)]
    pub free_pitch: bool,
    /// Trim on the exact periodic orbit of the time-periodic model instead of the averaged model: the
    /// controls whose orbit has beat-mean u = 0, w = --speed and the body upright (beyond the thesis;
    /// Model 2 needs 11 deg more alpha_m than its averaged trim).
    #[arg(long)]
    pub periodic: bool,
    /// RK4 steps per wing beat of the periodic trim.
    #[arg(long, default_value_t = 100)]
    pub steps_per_beat: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth trim`.
pub fn run(Args { model, speed, averaging, free_pitch, periodic, steps_per_beat, json }: Args) -> Result<()> {
    check_speed(speed)?;
    if periodic {
        if free_pitch || !averaging.is_default() {
            return Err(CliError::Input(hawkmoth::Error::BadSetting {
                name: "periodic",
                value: 1.0,
                expected:
                    "--periodic trims the time-periodic model: it takes neither --order, --gauge, --averaging nor --free-pitch",
            }));
        }
        return crate::hover_cmds::exact_trim_cmd(&model, speed, steps_per_beat, json);
    }
    let avg = averaged(&model, &averaging)?;
    let t = trim_with(&avg, speed, unknowns(free_pitch))?;
    let out = output::TrimOut::new(&avg, &t);
    if json {
        print_json(&out)
    } else {
        emit(&out.text())
    }
}
