//! `hawkmoth simulate`: Open-loop simulation from the trim (optionally perturbed); writes CSV.

use super::prelude::*;

/// `--fidelity` of `simulate`.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum FidelityArg {
    /// The time-periodic model.
    Periodic,
    /// The first-order averaged model.
    Averaged,
    /// The linearised averaged model.
    Linear,
}

impl From<FidelityArg> for Fidelity {
    fn from(f: FidelityArg) -> Fidelity {
        match f {
            FidelityArg::Periodic => Fidelity::Periodic,
            FidelityArg::Averaged => Fidelity::Averaged,
            FidelityArg::Linear => Fidelity::Linear,
        }
    }
}

/// The options of `hawkmoth simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    /// periodic (time-periodic model), averaged (first order) or linear.
    #[arg(long, value_enum, default_value = "periodic")]
    pub fidelity: FidelityArg,
    /// Simulated time (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 1.0)]
    pub duration: f64,
    /// RK4 steps per wing beat.
    #[arg(long, default_value_t = 100)]
    pub steps_per_beat: usize,
    /// Write every N-th step.
    #[arg(long, default_value_t = 1)]
    pub decimate: usize,
    /// Forward speed of the trim (m/s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub speed: f64,
    /// Initial perturbation from the trim, NAME=VALUE with NAME in u, w, theta_deg, q. Repeatable.
    #[arg(long, value_name = "NAME=VALUE")]
    pub perturb: Vec<String>,
    /// Start of the periodic run: exact (on the exact hover orbit, at its controls: the vehicle
    /// hovers) or averaged (at the averaged trim's state and controls, as the thesis). The averaged and
    /// linear fidelities always start at the averaged trim.
    #[arg(long, value_enum, default_value = "exact")]
    pub trim: crate::hover_cmds::TrimArg,
    /// CSV output file, or - for standard output.
    #[arg(long, default_value = "-")]
    pub csv: String,
}

/// Runs `hawkmoth simulate`.
pub fn run(
    Args { model, fidelity, duration, steps_per_beat, decimate, speed, perturb, trim: start, csv }: Args,
) -> Result<()> {
    crate::support::check_output_paths([Some(std::path::Path::new(&csv))])?;
    check_speed(speed)?;
    let dx = parse_perturbation(&perturb)?;
    let avg = averaged(&model, 1)?;
    let fid: Fidelity = fidelity.into();
    let mut t = trim(&avg, speed)?;
    let ss = linearize(&avg, &t);
    let mut from = t.state;
    if fid == Fidelity::Periodic && start == crate::hover_cmds::TrimArg::Exact {
        let p = avg.plant();
        let h0 = hawkmoth::beatmap::hover(p, steps_per_beat)?;
        let h = if speed == 0.0 {
            h0
        } else {
            let target = [0.0, speed, h0.map.mean[2]];
            hawkmoth::beatmap::exact_trim(p, &h0.controls, &h0.map.start, target, steps_per_beat)?
        };
        t = hawkmoth::flight::hover_trim(&h);
        from = h.map.start;
    }
    let x0: State = std::array::from_fn(|i| from[i] + dx[i]);
    let settings = SimSettings { duration, steps_per_beat, decimate };
    let tr = simulate(fid, &avg, &ss, &x0, &t.controls, &settings)?;
    let mut sink: Box<dyn Write> = if csv == "-" {
        Box::new(std::io::BufWriter::new(std::io::stdout().lock()))
    } else {
        Box::new(std::io::BufWriter::new(crate::control_cmds::create(&csv)?))
    };
    output::write_csv(&mut sink, avg.plant(), fid, &tr, &t.controls)?;
    sink.flush()?;
    match tr.diverged {
        Some(e) => Err(CliError::Diverged(e)),
        None => Ok(()),
    }
}
