//! `hawkmoth scenario`: closed-loop step commands on the linear, averaged and time-periodic models (Figs. 5.10–5.31).

use super::prelude::*;

/// The options of `hawkmoth scenario`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub weights: crate::control_cmds::WeightArgs,
    /// Step command NAME=VALUE with NAME in u_ref, w_ref (m/s), theta_ref_deg, each at most once.
    /// Repeatable.
    #[arg(long = "command", value_name = "NAME=VALUE")]
    pub commands: Vec<String>,
    /// When a run counts as followed: its final one-second mean (whole beats, every grid point) within
    /// relative × |command| + absolute of each command, zero of a zero one.
    #[arg(long, value_name = "relative=R,absolute=A,zero=Z", default_value = "relative=0.1,absolute=0.01,zero=0.05")]
    pub tolerance: hawkmoth::flight::summary::Tolerance,
    /// linear, averaged, periodic or all.
    #[arg(long, value_enum, default_value = "all")]
    pub fidelity: crate::control_cmds::FidelityChoice,
    /// Simulated time (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
    pub duration: f64,
    /// Model the controller is designed on (default: the flown model).
    #[arg(long, value_enum)]
    pub controller_model: Option<hawkmoth::model::dynamics::Model>,
    /// RK4 steps per wing beat (periodic model; the others take a tenth).
    #[arg(long, default_value_t = 100)]
    pub steps_per_beat: usize,
    /// Write every N-th step.
    #[arg(long, default_value_t = 10)]
    pub decimate: usize,
    /// When the continuous servo's output is recomputed: stage (every RK4 stage) or step (once per
    /// step, held: what a plant + controller co-simulation at the step does).
    #[arg(long, value_enum, default_value = "stage")]
    pub control_update: hawkmoth::flight::scenario::ControlUpdate,
    /// Operating point of the periodic run: periodic (hover on the exact periodic orbit, the run
    /// starts there) or averaged (the thesis's first-order averaged trim).
    #[arg(long, value_enum, default_value = "periodic")]
    pub trim: hawkmoth::vehicle::factory::Start,
    /// Feedback on the periodic model about the exact hover: beat-map (discrete LQ servo on the
    /// beat-to-beat map), beat-map-amplitude (the same with the flap amplitude as a fourth control;
    /// the CSV gains a d_phi_m column), beat-mean (the continuous design fed the beat mean) or
    /// continuous (the thesis's servo fed the instantaneous state). The averaged trim always uses
    /// continuous.
    #[arg(long, value_enum, default_value = "beat-map")]
    pub feedback: hawkmoth::flight::hover::Feedback,
    #[command(flatten)]
    pub air: crate::support::GustArgs,
    /// Which variables the averaged model averages (the continuous servo's design model, the averaged and linear fidelities, the averaged trim): velocity (the thesis's) or momentum (first order; Model
    /// 2's averaged hover within 0.5 deg of the exact orbit's).
    #[arg(long, value_enum, default_value_t = Coordinates::Velocity)]
    pub averaging: Coordinates,
    /// Write the samples (deviations from trim) to this CSV file, or - for standard output (the summary
    /// then goes to standard error). Without it only the summary is printed.
    #[arg(long)]
    pub csv: Option<String>,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
    /// Plot the runs to this .svg or .png file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// The plot's signals, by the CSV's column names: d_u, d_w, d_theta, d_q, d_phi_0, d_alpha_m, d_alpha_0,
    /// d_phi_m (default: all the run has).
    #[arg(long, value_delimiter = ',', value_name = "NAME,...")]
    pub signals: Option<Vec<String>>,
}

/// Runs `hawkmoth scenario`.
pub fn run(a: Args) -> Result<()> {
    crate::control_cmds::scenario(crate::control_cmds::ScenarioArgs {
        control_update: a.control_update,
        trim: a.trim,
        feedback: a.feedback,
        averaging: a.averaging,
        wind: a.air.build(a.duration + 1.0)?,
        model: &a.model,
        weights: &a.weights,
        commands: &a.commands,
        tolerance: a.tolerance,
        fidelity: a.fidelity,
        duration: a.duration,
        controller_model: a.controller_model,
        steps_per_beat: a.steps_per_beat,
        decimate: a.decimate,
        csv: a.csv.as_deref(),
        json: a.json,
        plot: a.plot.as_deref(),
        signals: a.signals.as_deref(),
    })
}
