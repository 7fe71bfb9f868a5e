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
    pub model: crate::support::AnyModelArgs,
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
    /// Start of the periodic run: periodic (on the exact periodic hover orbit, at its controls: the vehicle
    /// hovers) or averaged (on the averaged orbit through the averaged trim, at its controls, as the
    /// thesis). The averaged and linear fidelities always start at the averaged trim.
    #[arg(long, value_enum, default_value = "periodic")]
    pub trim: hawkmoth::vehicle::factory::Start,
    /// CSV output file, or - for standard output.
    #[arg(long, default_value = "-")]
    pub csv: String,
    /// Model 3 only: the motor torque per wing beyond the hover feedforward, held (N m).
    #[arg(long, allow_negative_numbers = true, default_value_t = 0.0)]
    pub hinge_torque: f64,
    /// Model 3 only: rotor inertia of the drive as a multiple of the wing's flap inertia (J / I_w).
    #[arg(long, allow_negative_numbers = true, default_value_t = hawkmoth::model::model3::Actuator::DEFAULT_ROTOR_RATIO)]
    pub rotor_ratio: f64,
    /// Model 3 only: mechanical quality factor of the drive without air.
    #[arg(long, allow_negative_numbers = true, default_value_t = hawkmoth::model::model3::Actuator::DEFAULT_QUALITY)]
    pub quality: f64,
    #[command(flatten)]
    pub air: crate::support::GustArgs,
}

/// Runs `hawkmoth simulate`.
pub fn run(a: Args) -> Result<()> {
    let Some(model) = a.model.body() else {
        return run_model3(a);
    };
    let Args { fidelity, duration, steps_per_beat, decimate, speed, perturb, trim: start, csv, .. } = a;
    crate::support::check_output_paths([Some(std::path::Path::new(&csv))])?;
    check_speed(speed)?;
    let dx = parse_perturbation(&perturb)?;
    let wind = a.air.build(duration + 1.0)?;
    let avg = crate::support::averaged_in(&model, &AveragingArgs::default(), wind)?;
    let fid: Fidelity = fidelity.into();
    let settings = SimSettings { duration, steps_per_beat, decimate };
    let (tr, t) = hawkmoth::vehicle::factory::open_loop_run(&avg, fid, start, speed, &dx, &settings)?;
    let mut sink = crate::control_cmds::sink(&csv)?;
    output::write_csv(&mut sink, avg.plant(), fid, &tr, &t.controls)?;
    sink.flush()?;
    match tr.diverged {
        Some(e) => Err(CliError::Diverged(e)),
        None => Ok(()),
    }
}

/// `simulate --model m3`: Model 3 open loop, its flap driven by the hover feedforward torque plus
/// `--hinge-torque`, from Model 2's exact hover orbit (perturbed), at the hover pitch controls.
fn run_model3(a: Args) -> Result<()> {
    use hawkmoth::analysis::driven::DrivenPlant;
    use hawkmoth::model::model3::Actuator;
    crate::support::check_output_paths([Some(std::path::Path::new(&a.csv))])?;
    let refuse = |name: &'static str, value: f64, expected: &'static str| {
        Err(CliError::Input(hawkmoth::Error::BadSetting { name, value, expected }))
    };
    if !matches!(a.fidelity, FidelityArg::Periodic) || a.trim != hawkmoth::vehicle::factory::Start::Exact {
        return Err(CliError::Input(hawkmoth::Error::Setting {
            name: "model",
            expected: "Model 3 (m3) runs on its time-periodic model from the exact hover only (--fidelity periodic --trim periodic)",
        }));
    }
    if a.speed != 0.0 {
        return refuse("speed", a.speed, "Model 3 runs about hover only (0)");
    }
    let dx = parse_perturbation(&a.perturb)?;
    let params = hawkmoth::model::params::Params::with_overrides(&a.model.overrides())?;
    let act = Actuator::resonant(&params, a.rotor_ratio, a.quality)?;
    let settings = SimSettings { duration: a.duration, steps_per_beat: a.steps_per_beat, decimate: a.decimate };
    settings.validate(params.stroke.period())?;
    let body = hawkmoth::model::dynamics::Plant::new(params, hawkmoth::model::dynamics::Model::M2)?;
    let h = hawkmoth::analysis::beatmap::hover(&body, a.steps_per_beat)?;
    let dp = match a.air.build(a.duration + 1.0)? {
        Some(w) => DrivenPlant::new(&params, &act, &h)?.with_wind(w),
        None => DrivenPlant::new(&params, &act, &h)?,
    };
    let s = dp.start();
    let x0 = [s[0] + dx[0], s[1] + dx[1], s[2] + dx[2], s[3] + dx[3], s[4], s[5]];
    let input = hawkmoth::analysis::driven::DriveInput { torque: a.hinge_torque, ..dp.hover_input() };
    let (samples, diverged) = dp.simulate(&x0, &input, &settings)?;
    let mut sink = crate::control_cmds::sink(&a.csv)?;
    output::write_driven_csv(&mut sink, dp.plant().body(), dp.controls(), &samples)?;
    sink.flush()?;
    match diverged {
        Some(e) => Err(CliError::Diverged(e)),
        None => Ok(()),
    }
}
