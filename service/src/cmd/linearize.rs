//! `hawkmoth linearize`: Averaged linear model about the trim: A, B, C, D, poles, DC SVD, stroke Jacobian (eqs. 4.7–4.15).

use super::prelude::*;

/// The options of `hawkmoth linearize`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub averaging: AveragingArgs,
    /// Forward speed of the operating point (m/s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub speed: f64,
    /// Trim with free body pitch in forward flight (see `trim --help`).
    #[arg(long)]
    pub free_pitch: bool,
    /// Linearise on the exact periodic hover orbit instead: the beat-to-beat map x_{k+1} = Phi x_k +
    /// Gamma u_k, the beat means C_mean x_k + D_mean u_k, and its Floquet multipliers (the model the
    /// beat-map servo is designed on, and the one to use for Model 2; the gRPC `LinearizeBeatMap`).
    #[arg(long)]
    pub periodic: bool,
    /// RK4 steps per wing beat of the orbit (with --periodic).
    #[arg(long, default_value_t = 100)]
    pub steps_per_beat: usize,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth linearize`.
pub fn run(Args { model, averaging, speed, free_pitch, periodic, steps_per_beat, json }: Args) -> Result<()> {
    if periodic {
        if !averaging.is_default() || speed != 0.0 || free_pitch {
            return Err(CliError::Input(hawkmoth::Error::Setting {
                name: "periodic",
                expected:
                    "the beat map is about the exact hover: no --order, --gauge, --averaging, --speed or --free-pitch",
            }));
        }
        return beat_map(&model, steps_per_beat, json);
    }
    check_speed(speed)?;
    let avg = averaged(&model, &averaging)?;
    let t = trim_with(&avg, speed, unknowns(free_pitch))?;
    let ss = linearize(&avg, &t);
    let svd = dc_svd(&ss).ok();
    let jac = stroke_jacobian(&Averaged::first(avg.plant().clone()), &t)?;
    let out = output::LinearOut::new(&avg, &ss, svd, jac)?;
    if json {
        print_json(&out)
    } else {
        emit(&out.text())
    }
}

/// `linearize --periodic`: the beat map about the exact hover orbit.
fn beat_map(model: &ModelArgs, steps_per_beat: usize, json: bool) -> Result<()> {
    let plant = crate::support::plant(model)?;
    let h = hawkmoth::analysis::beatmap::hover(&plant, steps_per_beat)?;
    let map = &h.map;
    let multipliers = map.multipliers()?;
    let exponents = map.exponents()?;
    if json {
        return print_json(&serde_json::json!({
            "model": plant.model().name(),
            "beat_map": map,
            "floquet_multipliers": multipliers,
            "floquet_exponents": exponents,
            "state_names": hawkmoth::model::dynamics::STATE_NAMES,
            "input_names": hawkmoth::model::params::CONTROL_NAMES,
        }));
    }
    fn rows<const C: usize>(m: &[[f64; C]]) -> String {
        m.iter().map(|r| r.iter().map(|v| format!("{v:>12.5e}")).collect::<Vec<_>>().join(" ") + "\n").collect()
    }
    let (phi, gamma) = (hawkmoth::analysis::numeric::rows(&map.phi), hawkmoth::analysis::numeric::rows(&map.gamma));
    let mut t = format!(
        "beat map of {} about its exact hover ({} steps per beat, period {:.6} s), state [u, w, theta, q], inputs [phi_0, alpha_m, alpha_0] (rad):\n",
        plant.model().name(),
        steps_per_beat,
        map.period
    );
    t += &format!("Phi =\n{}Gamma =\n{}", rows(&phi), rows(&gamma));
    t += "Floquet multipliers:";
    for (re, im) in &multipliers {
        t += &format!(" {re:+.5}{im:+.5}j");
    }
    t += "\nFloquet exponents (1/s):";
    for p in &exponents {
        t += &format!(" {:+.4}{:+.4}j", p.re, p.im);
    }
    emit(&t)
}
