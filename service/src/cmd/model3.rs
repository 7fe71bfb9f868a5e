//! `hawkmoth model3`: Model 3 (thesis section 2.2.4, Fig. 5.32): the flap driven by a resonant drive, the
//! drive's torque and power in hover, Model 3's hover orbit with its inner loop, and a closed-loop run of
//! the hierarchical controller.

use super::prelude::*;
use hawkmoth::control::flap_loop::FlapLoop;
use hawkmoth::control::Weights;
use hawkmoth::flight::hover::Feedback;
use hawkmoth::flight::model3::{closed_loop_floquet3, hover_drive_from, tracking_error};
use hawkmoth::flight::scenario::Scenario;
use hawkmoth::model::model3::Actuator;
use hawkmoth::model::params::Params;
use hawkmoth::vehicle::spec::Model3Flight;

/// The options of `hawkmoth model3`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Override a parameter, NAME=VALUE in SI units (degrees for names ending in _deg). Repeatable
    /// (`hawkmoth params` lists them).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// A steady wind, `horizontal=V,vertical=V` (m/s; horizontal along +w at hover, vertical up): the
    /// parameters wind_horizontal and wind_vertical. `trim --wind horizontal=-V` is the trim of flight at
    /// `--speed V` in still air.
    #[arg(long, value_name = "horizontal=V,vertical=V")]
    pub wind: Option<crate::support::SteadyWind>,
    /// Rotor inertia of the drive as a multiple of the wing's own flap inertia (J / I_w).
    #[arg(long, allow_negative_numbers = true, default_value_t = Actuator::DEFAULT_ROTOR_RATIO)]
    pub rotor_ratio: f64,
    /// Mechanical quality factor of the drive without air (sets its loss B).
    #[arg(long, allow_negative_numbers = true, default_value_t = Actuator::DEFAULT_QUALITY)]
    pub quality: f64,
    /// Bandwidth of the inner flap loop as a multiple of the flapping frequency omega.
    #[arg(long, allow_negative_numbers = true, default_value_t = FlapLoop::DEFAULT_BANDWIDTH_RATIO)]
    pub inner_bandwidth: f64,
    /// The outer loop (designed on Model 2): beat-map, beat-mean or beat-map-amplitude (the flap amplitude
    /// as a fourth control, commanded to the inner loop's reference); not continuous, which Model 3's
    /// sampled outer loop refuses.
    #[arg(long, value_enum, default_value = "beat-map")]
    pub feedback: Feedback,
    /// Step command NAME=VALUE with NAME in u_ref, w_ref (m/s), theta_ref_deg, each at most once.
    /// Repeatable.
    #[arg(long = "command", value_name = "NAME=VALUE")]
    pub commands: Vec<String>,
    /// When the run counts as followed (as `hawkmoth scenario --tolerance`).
    #[arg(long, value_name = "relative=R,absolute=A,zero=Z", default_value = "relative=0.1,absolute=0.01,zero=0.05")]
    pub tolerance: hawkmoth::flight::summary::Tolerance,
    /// Simulated time of the closed-loop run (s).
    #[arg(long, allow_negative_numbers = true, default_value_t = 5.0)]
    pub duration: f64,
    /// RK4 steps per wing beat.
    #[arg(long, default_value_t = 100)]
    pub steps_per_beat: usize,
    /// Write the closed-loop samples (deviations from hover, and the motor torque) to this CSV file.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Plot the closed-loop run (u, w and the motor torque against time) to this .svg or .png file.
    #[arg(long)]
    pub plot: Option<PathBuf>,
    #[command(flatten)]
    pub air: crate::support::GustArgs,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth model3`.
pub fn run(a: Args) -> Result<()> {
    crate::support::check_output_paths([a.csv.as_deref()])?;
    crate::control_cmds::refuse_json_with_csv_on_stdout(a.json, a.csv.as_deref().and_then(|p| p.to_str()))?;
    crate::plot::check_plot_path(a.plot.as_deref())?;
    let p = Params::with_overrides(&crate::support::with_wind(&a.params, a.wind))?;
    let refs = crate::control_cmds::parse_commands(&a.commands)?;
    let feedback = a.feedback;
    let drive_spec = [a.rotor_ratio, a.quality, a.inner_bandwidth];
    let v = Model3Flight::build(p, drive_spec, &Weights::default(), feedback, a.steps_per_beat)?;
    // Gusts and turbulence reach the closed-loop run only; the drive report, the tracking error and the
    // Floquet analysis are of the hover.
    let wind = a.air.build(a.duration + 1.0)?;
    let (m3, lp, hover, act) = (&v.plant, &v.inner_loop, &v.hover, *v.plant.actuator());
    // The outer loop's exact hover (Model 2's) is the stroke the drive report flies.
    let drive = hover_drive_from(&p, &act, &v.outer.hover)?;
    let (amp, phase) = tracking_error(m3, lp, &hover.controls, &hover.start, a.steps_per_beat)?;
    let s = Scenario { steps_per_beat: a.steps_per_beat, ..Scenario::step(refs, a.duration) };
    let (run, torque) = v.fly(&s, wind.as_ref())?;
    let closed = closed_loop_floquet3(m3, lp, &v.outer, hover)?;
    let mean = run.final_beat_mean(m3.period(), 3);
    let summary = hawkmoth::flight::summary::RunSummary::judged(&run, &refs, &a.tolerance);
    if let Some(path) = &a.csv {
        let mut f = crate::control_cmds::sink(&path.to_string_lossy())?;
        use hawkmoth::flight::summary::{StateDeviation, CONTROL_DEVIATION_NAMES};
        writeln!(f, "time,{},{},hinge_torque", StateDeviation::NAMES.join(","), CONTROL_DEVIATION_NAMES.join(","))?;
        for (smp, tau) in run.samples.iter().zip(&torque) {
            crate::output::csv_row(&mut f, "", smp.t, &[&smp.x[..], &smp.u, &[*tau]].concat())?;
        }
        f.flush()?;
    }
    if let Some(path) = &a.plot {
        use crate::plot::{Panel, Series, Style};
        let trace = |label: &str, f: &dyn Fn(usize) -> f64| Series {
            colour: None,
            style: Style::Line,
            label: label.into(),
            points: run.samples.iter().enumerate().map(|(i, smp)| (smp.t, f(i))).collect(),
        };
        // Beat means over the samples of the beat ending at each (10 per beat at the defaults).
        let per_beat = (s.steps_per_beat / s.decimate).max(1);
        let beat_mean = |label: &str, k: usize| Series {
            colour: None,
            style: Style::Line,
            label: label.into(),
            points: crate::plot::beat_mean_line(
                &run.samples.iter().map(|smp| (smp.t, smp.x[k])).collect::<Vec<_>>(),
                per_beat,
            ),
        };
        let panel = |title: &str, y: &str, series: Vec<Series>| Panel {
            title: title.into(),
            x_label: "time (s)".into(),
            y_label: y.into(),
            series,
            log_x: false,
        };
        let panels = [
            panel(
                "velocities, deviation from hover",
                "m/s",
                vec![
                    trace("u", &|i| run.samples[i].x[0]),
                    trace("w", &|i| run.samples[i].x[1]),
                    beat_mean("u, beat mean", 0),
                    beat_mean("w, beat mean", 1),
                ],
            ),
            panel("motor torque per wing", "N m", vec![trace("torque", &|i| torque[i])]),
        ];
        let title = format!("Model 3, hierarchical controller, command [u, w, theta] = {refs:?}");
        crate::plot::write_svg(path, &title, &panels)?;
    }
    let spectral_radius = hover.multipliers.first().map_or(0.0, |m| m.0.hypot(m.1));
    let out = serde_json::json!({
        "actuator": act,
        "inner_loop": lp,
        "hover_drive": drive,
        "hover": {
            "controls": crate::output::ControlsOut::new(&hover.controls),
            "start": crate::output::state_json(&hover.start),
            "floquet_multipliers": crate::output::complex_json(&hover.multipliers),
            "spectral_radius": spectral_radius,
        },
        "closed_loop_floquet": closed,
        "tracking": { "amplitude_error": amp, "phase_error_deg": phase },
        "closed_loop": {
            "feedback": feedback,
            "command": crate::output::command_json(&refs),
            "duration_s": a.duration,
            "final_beat_mean_deviation": mean.map(hawkmoth::flight::summary::StateDeviation::from),
            "summary": summary,
            "diverged": run.diverged.as_ref().map(|e| e.to_string()),
            "peak_torque": torque.iter().map(|t| t.abs()).fold(0.0, f64::max),
        },
    });
    if a.json {
        print_json(&out)?;
        return crate::control_cmds::verdict(std::slice::from_ref(&run), std::slice::from_ref(&summary));
    }
    let d = &drive;
    let mut t = format!(
        "Model 3 drive (per wing): J = {:.3e} kg m2 (wing {:.3e}), B = {:.3e} N m s/rad, K = {:.3e} N m/rad\n",
        act.inertia, d.wing_flap_inertia, act.damping, act.stiffness
    );
    t += &format!(
        "hover stroke: peak torque {:.3e} N m with the spring, {:.3e} without; power of both drives {:.4} W net, \
         {:.4} W positive ({:.4} W without the spring: it saves {:.4} W); both pitch actuators {:.4} W net, \
         {:.4} W positive; net power of all four {:.4} W\n",
        d.with_spring.peak_torque,
        d.without_spring.peak_torque,
        d.with_spring.mean_power,
        d.with_spring.positive_power,
        d.without_spring.positive_power,
        d.spring_saves,
        d.with_spring.pitch_power,
        d.with_spring.pitch_positive_power,
        d.with_spring.net_power
    );
    t += &format!(
        "Model 3 hover (inner loop {:.0} rad/s): controls [phi_0, alpha_m, alpha_0] = [{:.3}, {:.3}, {:.3}] deg, \
         largest Floquet multiplier |mu| = {spectral_radius:.4} (closed loop: {:.4})\n",
        lp.bandwidth,
        hover.controls[0].to_degrees(),
        hover.controls[1].to_degrees(),
        hover.controls[2].to_degrees(),
        closed.spectral_radius
    );
    t += &format!("flap tracking, first harmonic: amplitude {:+.4} %, phase {phase:+.4} deg\n", 100.0 * amp);
    match (&run.diverged, mean) {
        (Some(e), _) => t += &format!("closed loop diverged: {e}"),
        (None, Some(m)) => {
            t += &format!(
                "closed loop, commands [u, w, theta] = {refs:?}: beat mean after {} s [u, w, theta, q] = \
                 [{:.4}, {:.4}, {:.4}, {:.4}]",
                a.duration, m[0], m[1], m[2], m[3]
            )
        }
        (None, None) => t += "closed loop: too short for a three-beat mean",
    }
    use crate::control_cmds::SummaryLine;
    t += &format!("\n{}\n(followed: {})", summary.line(), a.tolerance);
    // The report is the answer; it goes to stdout unless the samples do (`--csv -`).
    if a.csv.as_deref() == Some(std::path::Path::new("-")) {
        eprintln!("{t}");
    } else {
        emit(&t)?;
    }
    crate::control_cmds::verdict(std::slice::from_ref(&run), std::slice::from_ref(&summary))
}
