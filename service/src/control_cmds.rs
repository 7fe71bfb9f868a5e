//! The control subcommands: `lqr`, `scenario`, `study`.

use crate::plot::{write_svg, Panel, Series, Style};
use crate::support::{emit, plant, print_json, CliError, ModelArgs, Result};
use clap::{Args, ValueEnum};
use hawkmoth::analysis::averaging::Coordinates;
use hawkmoth::analysis::numeric::Pole;
use hawkmoth::analysis::trim::Trim;
use hawkmoth::control::loops::{
    closed_loop_bandwidth, input_crossover, log_grid, loop_maps, output_bandwidth, output_crossover, settling_time,
    LoopMaps,
};
use hawkmoth::control::{ServoDesign, Weights};
use hawkmoth::flight::fidelity::Fidelity;
use hawkmoth::flight::hover::Feedback;
use hawkmoth::flight::scenario::{ClosedLoopRun, ClosedLoopSample, ControlLimits, ControlUpdate, Scenario};
use hawkmoth::flight::summary::{RunSummary, StateDeviation, AMPLITUDE_DEVIATION_NAME, CONTROL_DEVIATION_NAMES};
use hawkmoth::model::dynamics::Model;
use hawkmoth::studies::robustness::{
    bandwidth_study, exact_speed_study, exact_wing_mass_study, floquet_bandwidth, speed_study, wing_mass_study,
};
use hawkmoth::vehicle::spec::{design_controller, run_spec, ClosedLoopSpec, ControllerSpec};
use serde::Serialize;
use std::io::{IsTerminal, Write};
use std::path::Path;

/// `--q`, `--r`.
#[derive(Debug, Args, Clone)]
pub struct WeightArgs {
    /// Diagonal of Q: 7 comma-separated weights on u, w, theta, q and the integrals of the u, w, theta
    /// errors (default: the project's hover design, docs/model.md).
    #[arg(long, value_name = "D1,...,D7")]
    q: Option<String>,
    /// Diagonal of R: 3 comma-separated weights on phi_0, alpha_m, alpha_0.
    #[arg(long, value_name = "D1,D2,D3")]
    r: Option<String>,
}

fn parse_list(name: &'static str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .map(|v| {
            v.trim().parse::<f64>().map_err(|_| {
                CliError::Input(hawkmoth::Error::Parse {
                    name: name.into(),
                    input: hawkmoth::echo(v),
                    expected: "a comma-separated list of numbers",
                })
            })
        })
        .collect()
}

impl WeightArgs {
    /// The weights, defaults where not given.
    pub fn weights(&self) -> Result<Weights> {
        let d = Weights::default();
        let q = match &self.q {
            Some(s) => parse_list("Q", s)?,
            None => d.q.to_vec(),
        };
        let r = match &self.r {
            Some(s) => parse_list("R", s)?,
            None => d.r.to_vec(),
        };
        Ok(Weights::from_slices(&q, &r)?)
    }
}

/// `hawkmoth lqr --json`.
#[derive(Debug, Serialize)]
struct LqrOut {
    model: &'static str,
    #[serde(rename = "Q")]
    q: [f64; 7],
    #[serde(rename = "R")]
    r: [f64; 3],
    #[serde(rename = "A_aug", serialize_with = "hawkmoth::analysis::numeric::serialize_rows")]
    a_aug: nalgebra::SMatrix<f64, 7, 7>,
    #[serde(rename = "B_aug", serialize_with = "hawkmoth::analysis::numeric::serialize_rows")]
    b_aug: nalgebra::SMatrix<f64, 7, 3>,
    #[serde(rename = "K", serialize_with = "hawkmoth::analysis::numeric::serialize_rows")]
    k: nalgebra::SMatrix<f64, 3, 7>,
    closed_loop_poles: Vec<Pole>,
    min_damping: f64,
    settling_time_s: Option<f64>,
    input_crossover_rad_s: Option<f64>,
    output_crossover_rad_s: Option<f64>,
    output_bandwidth_rad_s: Option<f64>,
    reference_bandwidth_rad_s: Option<f64>,
    riccati_residual: f64,
}

fn lqr_out(model: Model, d: &ServoDesign) -> LqrOut {
    LqrOut {
        model: model.name(),
        q: d.weights.q,
        r: d.weights.r,
        a_aug: d.a_aug,
        b_aug: d.b_aug,
        k: d.k,
        closed_loop_poles: d.closed_loop_poles.clone(),
        min_damping: d.min_damping(),
        settling_time_s: settling_time(d),
        input_crossover_rad_s: input_crossover(d),
        output_crossover_rad_s: output_crossover(d),
        output_bandwidth_rad_s: output_bandwidth(d),
        reference_bandwidth_rad_s: closed_loop_bandwidth(d),
        riccati_residual: d.riccati_residual,
    }
}

fn write_loops(path: &Path, maps: &LoopMaps) -> Result<()> {
    let text = match path.extension().and_then(|e| e.to_str()) {
        Some("json") => serde_json::to_string_pretty(maps).map_err(|e| CliError::Other(e.to_string()))?,
        Some("csv") => {
            let mut s = String::from("frequency_rad_s");
            for m in &maps.maps {
                s += &format!(",{0}_sigma_max,{0}_sigma_min", m.name);
            }
            s.push('\n');
            for (k, w) in maps.frequencies.iter().enumerate() {
                s += &format!("{w}");
                for m in &maps.maps {
                    s += &format!(",{},{}", m.sigma_max[k], m.sigma_min[k]);
                }
                s.push('\n');
            }
            s
        }
        _ => {
            return Err(CliError::Input(hawkmoth::Error::Setting {
                name: "loops",
                expected: "give a path ending in .json or .csv",
            }))
        }
    };
    std::fs::write(path, text)?;
    Ok(())
}

/// Input crossovers of the design family `lqr --plot` draws behind the chosen design (rad/s), spanning the
/// thesis's Table 5.1.
const FAMILY_CROSSOVERS: [f64; 6] = [10.0, 20.0, 30.0, 48.0, 75.0, 120.0];

fn db(v: f64) -> f64 {
    20.0 * v.log10()
}

/// The largest closed-loop Floquet multiplier of each feedback kind against the design's input crossover
/// (a crossover with no closed-loop orbit is a gap in its line), with the stability limit: the figure of
/// `hawkmoth study floquet` and of the reproduction report.
pub fn floquet_panel(title: String, points: &[hawkmoth::studies::robustness::FloquetPoint]) -> Panel {
    let line = |k: usize, fb: &Feedback| Series {
        colour: None,
        style: Style::Line,
        label: fb.name().into(),
        points: points.iter().map(|q| (q.input_crossover, q.spectral_radius[k].unwrap_or(f64::NAN))).collect(),
    };
    let ends = [points.first(), points.last()].into_iter().flatten();
    let limit = Series {
        colour: None,
        style: Style::Guide,
        label: "stability limit, |mu| = 1".into(),
        points: ends.map(|q| (q.input_crossover, 1.0)).collect(),
    };
    Panel {
        title,
        x_label: "input crossover of the averaged design (rad/s)".into(),
        y_label: "largest multiplier modulus".into(),
        log_x: true,
        series: Feedback::ALL.iter().enumerate().map(|(k, fb)| line(k, fb)).chain([limit]).collect(),
    }
}

/// `hawkmoth lqr`.
pub fn lqr(
    m: &ModelArgs,
    w: &WeightArgs,
    crossover: Option<f64>,
    averaging: Coordinates,
    loops: Option<&Path>,
    plot: Option<&Path>,
    json: bool,
) -> Result<()> {
    crate::support::check_output_paths([loops])?;
    crate::plot::check_plot_path(plot)?;
    let weights = w.weights()?;
    let spec =
        ControllerSpec { crossover, averaging, ..ControllerSpec::averaged(*plant(m)?.params(), m.model, weights) };
    let d = design_controller(&spec)?.into_averaged()?;
    let maps = loop_maps(&d, &log_grid(1e-2, 1e4, 301));
    if let Some(p) = loops {
        write_loops(p, &maps)?;
    }
    if let Some(p) = plot {
        // The design among its family, as the thesis's Figs. 5.2–5.9 show it: the same weights matched to a
        // range of input crossovers, drawn thin behind the chosen design.
        let family: Vec<_> = FAMILY_CROSSOVERS
            .iter()
            .filter_map(|&wc| hawkmoth::control::design::match_crossover(&d.plant, &weights, wc).ok())
            .map(|d| loop_maps(&d, &maps.frequencies))
            .collect();
        let sv = |v: &[f64]| -> Vec<(f64, f64)> { maps.frequencies.iter().zip(v).map(|(w, s)| (*w, db(*s))).collect() };
        let chosen = input_crossover(&d).map_or(String::new(), |w| format!(", input crossover {w:.1} rad/s"));
        let panels: Vec<Panel> = maps
            .maps
            .iter()
            .enumerate()
            .map(|(k, mp)| {
                let mut series: Vec<Series> = family
                    .iter()
                    .enumerate()
                    .map(|(j, fm)| Series {
                        colour: Some(0),
                        style: Style::Trace,
                        label: if j == 0 {
                            format!(
                                "family: crossover {:.0}–{:.0} rad/s",
                                FAMILY_CROSSOVERS[0],
                                FAMILY_CROSSOVERS[FAMILY_CROSSOVERS.len() - 1]
                            )
                        } else {
                            String::new()
                        },
                        points: sv(&fm.maps[k].sigma_max),
                    })
                    .collect();
                series.push(Series {
                    colour: Some(3),
                    style: Style::Line,
                    label: format!("this design, max{chosen}"),
                    points: sv(&mp.sigma_max),
                });
                series.push(Series {
                    colour: Some(4),
                    style: Style::Line,
                    label: "this design, min".into(),
                    points: sv(&mp.sigma_min),
                });
                Panel {
                    title: format!("{}: {}", mp.name, mp.description),
                    x_label: "frequency (rad/s)".into(),
                    y_label: "singular value (dB)".into(),
                    log_x: true,
                    series,
                }
            })
            .collect();
        let title = format!("LQ servo on {}: singular values of the loops", m.model.title());
        write_svg(p, &title, &panels)?;
    }
    let out = lqr_out(m.model, &d);
    if json {
        return print_json(&out);
    }
    let mut s = format!("LQ servo on model {}: Q = {:?}, R = {:?}\nclosed-loop poles:\n", out.model, out.q, out.r);
    for p in &out.closed_loop_poles {
        s += &format!("  {:>9.3} {:+9.3}j   damping {:.3}   wn {:.2} rad/s\n", p.re, p.im, p.damping, p.wn);
    }
    let opt = |v: Option<f64>| v.map_or("none".to_string(), |x| format!("{x:.3}"));
    s += &format!(
        "min damping {:.3}, settling time {} s, input crossover {} rad/s, output crossover {} rad/s, T_o bandwidth {} rad/s, Riccati residual {:.1e}",
        out.min_damping,
        opt(out.settling_time_s),
        opt(out.input_crossover_rad_s),
        opt(out.output_crossover_rad_s),
        opt(out.output_bandwidth_rad_s),
        out.riccati_residual
    );
    emit(&s)
}

/// Arguments of `hawkmoth scenario`.
pub struct ScenarioArgs<'a> {
    /// Flown model and parameters.
    pub model: &'a ModelArgs,
    /// Weights of the controller.
    pub weights: &'a WeightArgs,
    /// `NAME=VALUE` commands.
    pub commands: &'a [String],
    /// When a run counts as followed.
    pub tolerance: hawkmoth::flight::summary::Tolerance,
    /// Which fidelities.
    pub fidelity: FidelityChoice,
    /// Seconds.
    pub duration: f64,
    /// Model the controller is designed on.
    pub controller_model: Option<Model>,
    /// Periodic RK4 steps per beat.
    pub steps_per_beat: usize,
    /// Keep every N-th step.
    pub decimate: usize,
    /// When the continuous servo's output is recomputed.
    pub control_update: ControlUpdate,
    /// Operating point of the periodic run.
    pub trim: hawkmoth::vehicle::factory::Start,
    /// Feedback of the periodic run about the exact hover.
    pub feedback: hawkmoth::flight::hover::Feedback,
    /// Coordinates of the averaged model.
    pub averaging: Coordinates,
    /// Gusts and turbulence the flown vehicle meets.
    pub wind: Option<std::sync::Arc<hawkmoth::model::wind::Wind>>,
    /// CSV path or `-` (standard output); `None`: no samples written.
    pub csv: Option<&'a str>,
    /// Print the summary as JSON.
    pub json: bool,
    /// SVG plot.
    pub plot: Option<&'a Path>,
    /// The plot's signals by CSV column name (`None`: all).
    pub signals: Option<&'a [String]>,
}

/// The step commands `[u, w, θ]` of `--command NAME=VALUE` items: `u_ref`, `w_ref` (m/s) and
/// `theta_ref_deg`, as the service and Python name them (the older `u`, `w`, `theta_deg` are read too, with
/// a note); a command given twice is refused rather than silently taking the last value.
pub(crate) fn parse_commands(items: &[String]) -> Result<[f64; 3]> {
    let mut r = [0.0; 3];
    let mut given: [Option<&str>; 3] = [None; 3];
    for item in items {
        let (name, v) = hawkmoth::model::params::parse_assignment("command", item)?;
        let (i, value, old) = match name {
            "u_ref" => (0, v, false),
            "w_ref" => (1, v, false),
            "theta_ref_deg" => (2, v.to_radians(), false),
            "u" => (0, v, true),
            "w" => (1, v, true),
            "theta_deg" => (2, v.to_radians(), true),
            _ => {
                return Err(CliError::Input(hawkmoth::Error::UnknownName {
                    kind: "command",
                    got: hawkmoth::echo(name),
                    expected: "u_ref, w_ref, theta_ref_deg".into(),
                }))
            }
        };
        let new = ["u_ref", "w_ref", "theta_ref_deg"][i];
        if old {
            eprintln!("hawkmoth: note: --command {name}=... is read as {new}=... (the name every interface uses)");
        }
        if let Some(first) = given[i] {
            return Err(CliError::Input(hawkmoth::Error::Parse {
                name: "command".into(),
                input: hawkmoth::echo(item),
                expected: if first == name {
                    "each command at most once (it was given before)"
                } else {
                    "each command at most once (it was given before under its other name)"
                },
            }));
        }
        given[i] = Some(name);
        r[i] = value;
    }
    Ok(r)
}

/// Creates an output file; the error names the path (exit 2: the path given cannot be written).
pub fn create(path: &str) -> Result<std::fs::File> {
    std::fs::File::create(path).map_err(|e| CliError::File { path: hawkmoth::echo(path), error: e.to_string() })
}

/// `--json` and `--csv -` would both write to standard output.
pub fn refuse_json_with_csv_on_stdout(json: bool, csv: Option<&str>) -> Result<()> {
    if json && csv == Some("-") {
        return Err(CliError::Input(hawkmoth::Error::Setting {
            name: "json",
            expected: "the JSON summary and CSV samples cannot both go to standard output: give --csv a file",
        }));
    }
    Ok(())
}

/// Where a `--csv` goes: the file, or standard output for `-`.
pub fn sink(path: &str) -> Result<Box<dyn Write>> {
    Ok(if path == "-" {
        Box::new(std::io::BufWriter::new(std::io::stdout().lock()))
    } else {
        Box::new(std::io::BufWriter::new(create(path)?))
    })
}

/// `--fidelity`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum FidelityChoice {
    /// The linearised averaged model.
    Linear,
    /// The first-order averaged model.
    Averaged,
    /// The time-periodic model.
    Periodic,
    /// All three, one after the other.
    All,
}

impl FidelityChoice {
    fn fidelities(self) -> Vec<Fidelity> {
        match self {
            FidelityChoice::Linear => vec![Fidelity::Linear],
            FidelityChoice::Averaged => vec![Fidelity::Averaged],
            FidelityChoice::Periodic => vec![Fidelity::Periodic],
            FidelityChoice::All => vec![Fidelity::Linear, Fidelity::Averaged, Fidelity::Periodic],
        }
    }
}

/// `hawkmoth scenario`.
pub fn scenario(a: ScenarioArgs<'_>) -> Result<()> {
    crate::support::check_output_paths([a.csv.map(Path::new)])?;
    crate::plot::check_plot_path(a.plot)?;
    refuse_json_with_csv_on_stdout(a.json, a.csv)?;
    let refs = parse_commands(a.commands)?;
    let signals = plot_signals(a.signals)?;
    let weights = a.weights.weights()?;
    let fids = a.fidelity.fidelities();
    let params = *plant(a.model)?.params();
    let flown_model: Model = a.model.model;
    let ctrl_model = a.controller_model.unwrap_or(flown_model);
    let update = a.control_update;
    let s = Scenario {
        references: refs,
        duration: a.duration,
        steps_per_beat: a.steps_per_beat,
        decimate: a.decimate,
        update,
        ..Scenario::step(refs, a.duration)
    };
    // Each fidelity is core's scenario (as the service and Python fly it): the exact-hover design for the
    // periodic model from the exact hover, the thesis's averaged design otherwise.
    let exact = a.trim == hawkmoth::vehicle::factory::Start::Exact;
    let flights: Vec<(ClosedLoopRun, Trim)> = fids
        .iter()
        .map(|&fidelity| {
            run_spec(&ClosedLoopSpec {
                model: flown_model,
                params,
                controller_model: ctrl_model,
                weights,
                fidelity,
                scenario: s,
                exact: exact.then_some(a.feedback),
                model3: None,
                design_params: None,
                averaging: a.averaging,
                wind: a.wind.clone(),
            })
        })
        .collect::<std::result::Result<_, _>>()?;
    // The plot's limits and operating point are the periodic run's when there is one (its controller's own
    // limits, the lift peak capping α_m, within the scenario's).
    let (op, limits) = flights
        .iter()
        .find(|(r, _)| r.fidelity == Fidelity::Periodic)
        .or(flights.first())
        .map_or((None, s.limits), |(r, op)| (Some(op.controls), r.limits));
    let runs: Vec<ClosedLoopRun> = flights.into_iter().map(|(r, _)| r).collect();
    if let Some(csv) = a.csv {
        write_scenario_csv(csv, &runs)?;
    }
    let summaries: Vec<RunSummary> = runs.iter().map(|r| RunSummary::judged(r, &refs, &a.tolerance)).collect();
    if a.json {
        print_json(&serde_json::json!({ "command": crate::output::command_json(&refs), "runs": summaries }))?;
    } else {
        // The summary is the answer; it goes to stdout unless the samples do.
        let mut text: String = summaries.iter().map(|s| s.line() + "\n").collect();
        text += &format!("(followed: {})\n", a.tolerance);
        if a.csv == Some("-") {
            eprint!("{text}");
        } else {
            print!("{text}");
        }
    }
    if let Some(p) = a.plot {
        let title = format!(
            "{}, controller designed on {}, command u_ref {} m/s, w_ref {} m/s, theta_ref {}°: deviation from trim",
            flown_model.title(),
            ctrl_model.title(),
            refs[0],
            refs[1],
            refs[2].to_degrees()
        );
        let per_beat = |r: &ClosedLoopRun| match r.samples.as_slice() {
            [a, b, ..] => ((params.stroke.period() / (b.t - a.t)).round() as usize).max(1),
            _ => 1,
        };
        let panels = scenario_panels(&runs, &signals, &refs, &limits, op.unwrap_or_default(), a.duration, per_beat);
        write_svg(p, &title, &panels)?;
    }
    verdict(&runs, &summaries)
}

/// The quantities a scenario's plot can show, by the CSV's column names: label with unit, and the value of
/// a sample (`None`: the run has no such quantity).
type Signal = (&'static str, &'static str, fn(&ClosedLoopSample) -> Option<f64>);
const SIGNALS: [Signal; 8] = [
    (StateDeviation::NAMES[0], "u (m/s)", |s| Some(s.x[0])),
    (StateDeviation::NAMES[1], "w (m/s)", |s| Some(s.x[1])),
    (StateDeviation::NAMES[2], "θ (rad)", |s| Some(s.x[2])),
    (StateDeviation::NAMES[3], "q (rad/s)", |s| Some(s.x[3])),
    (CONTROL_DEVIATION_NAMES[0], "φ₀ (rad)", |s| Some(s.u[0])),
    (CONTROL_DEVIATION_NAMES[1], "α_m (rad)", |s| Some(s.u[1])),
    (CONTROL_DEVIATION_NAMES[2], "α₀ (rad)", |s| Some(s.u[2])),
    (AMPLITUDE_DEVIATION_NAME, "φ_m (rad)", |s| s.d_phi_m),
];

/// The plot's signals by name (`None`: every one the runs have), refused before any run if one is unknown.
fn plot_signals(names: Option<&[String]>) -> Result<Vec<usize>> {
    let Some(names) = names else { return Ok((0..SIGNALS.len()).collect()) };
    names
        .iter()
        .map(|n| {
            SIGNALS.iter().position(|s| s.0 == n.trim()).ok_or_else(|| {
                CliError::Input(hawkmoth::Error::UnknownName {
                    kind: "signal",
                    got: hawkmoth::echo(n),
                    expected: SIGNALS.map(|s| s.0).join(", "),
                })
            })
        })
        .collect()
}

/// One panel per signal: each run in its fidelity's colour (a periodic run's in-beat trace pale, its beat
/// mean over it), the command or the controls' limits dashed.
fn scenario_panels(
    runs: &[ClosedLoopRun],
    signals: &[usize],
    refs: &[f64; 3],
    limits: &ControlLimits,
    op: hawkmoth::model::params::Controls,
    end: f64,
    per_beat: impl Fn(&ClosedLoopRun) -> usize,
) -> Vec<Panel> {
    let colour = |f: Fidelity| match f {
        Fidelity::Linear => 0,
        Fidelity::Averaged => 2,
        Fidelity::Periodic => 1,
    };
    signals
        .iter()
        .filter(|&&i| runs.iter().any(|r| r.samples.iter().any(|s| (SIGNALS[i].2)(s).is_some())))
        .map(|&i| {
            let (_, label, value) = SIGNALS[i];
            let mut series = Vec::new();
            for r in runs {
                let pts: Vec<(f64, f64)> = r.samples.iter().filter_map(|s| value(s).map(|v| (s.t, v))).collect();
                let c = Some(colour(r.fidelity));
                if r.fidelity == Fidelity::Periodic {
                    let mean = crate::plot::beat_mean_line(&pts, per_beat(r));
                    series.push(Series {
                        colour: c,
                        style: Style::Trace,
                        label: "periodic, in the beat".into(),
                        points: pts,
                    });
                    series.push(Series {
                        colour: c,
                        style: Style::Line,
                        label: "periodic, beat mean".into(),
                        points: mean,
                    });
                } else {
                    series.push(Series { colour: c, style: Style::Line, label: r.fidelity.name().into(), points: pts });
                }
            }
            let guide = |label: &str, y: f64| Series {
                colour: None,
                style: Style::Guide,
                label: label.into(),
                points: vec![(0.0, y), (end, y)],
            };
            if i < 3 {
                series.push(guide("command", refs[i]));
            } else if (4..7).contains(&i) {
                series.push(guide("lower limit", limits.lower[i - 4] - op[i - 4]));
                series.push(guide("upper limit", limits.upper[i - 4] - op[i - 4]));
            }
            Panel { title: String::new(), x_label: "time (s)".into(), y_label: label.into(), log_x: false, series }
        })
        .collect()
}

/// The exit of a closed-loop command: diverged (exit 3), not followed (exit 4), or success.
pub(crate) fn verdict(runs: &[ClosedLoopRun], summaries: &[RunSummary]) -> Result<()> {
    if let Some(e) = runs.iter().find_map(|r| r.diverged.clone()) {
        return Err(CliError::Diverged(e));
    }
    if let Some(s) = summaries.iter().find(|s| !s.followed) {
        return Err(CliError::NotFollowed(format!(
            "the {} run did not follow the command ({})",
            s.fidelity, s.criterion
        )));
    }
    Ok(())
}

fn write_scenario_csv(csv: &str, runs: &[ClosedLoopRun]) -> Result<()> {
    let mut sink = sink(csv)?;
    let many = runs.len() > 1;
    let amplitude = runs.iter().any(|r| r.samples.iter().any(|s| s.d_phi_m.is_some()));
    use hawkmoth::flight::summary::{StateDeviation, COMMAND_NAMES, CONTROL_DEVIATION_NAMES};
    let names = [&StateDeviation::NAMES[..], &CONTROL_DEVIATION_NAMES, &COMMAND_NAMES].concat().join(",");
    writeln!(
        sink,
        "{}time,{names}{}",
        if many { "fidelity," } else { "" },
        if amplitude { format!(",{AMPLITUDE_DEVIATION_NAME}") } else { String::new() }
    )?;
    for run in runs {
        for smp in &run.samples {
            let tag = if many { format!("{},", run.fidelity.name()) } else { String::new() };
            let mut values = [&smp.x[..], &smp.u, &smp.r].concat();
            if amplitude {
                values.push(smp.d_phi_m.unwrap_or(0.0));
            }
            crate::output::csv_row(&mut sink, &tag, smp.t, &values)?;
        }
    }
    sink.flush()?;
    Ok(())
}

/// A scenario summary's one-line human form.
pub(crate) trait SummaryLine {
    fn line(&self) -> String;
}

impl SummaryLine for RunSummary {
    fn line(&self) -> String {
        let verdict = if self.followed { "followed" } else { "NOT followed" };
        let end = match (&self.diverged, self.final_mean_deviation) {
            (Some(e), _) => format!("diverged: {e}"),
            (None, Some(m)) => format!(
                "final-second mean deviation u {:+.4} m/s, w {:+.4} m/s, theta {:+.3} deg",
                m.d_u,
                m.d_w,
                m.d_theta.to_degrees()
            ),
            (None, None) => "too short for a final mean (less than a beat)".into(),
        };
        let lim = if self.limits.is_empty() {
            "no control on its limit".to_string()
        } else {
            self.limits
                .iter()
                .map(|l| format!("{} on its limit from t = {:.2} s ({:.2} s in all)", l.control, l.first, l.duration))
                .collect::<Vec<_>>()
                .join(", ")
        };
        format!("{:<9} {verdict}: {end}; {lim}", self.fidelity)
    }
}

/// Studies of `hawkmoth study`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StudyArg {
    /// Largest u and w steps the hover controller follows on the periodic model (thesis: 0.6 / 0.4 m/s).
    Speed,
    /// Wing mass beyond which the Model 1 controller fails on Model 2 (thesis: about 6 %).
    WingMass,
    /// Closed-loop bandwidth beyond which the periodic model is lost (thesis: about 30 rad/s).
    Bandwidth,
    /// Closed-loop Floquet multipliers at the exact hover against the design's crossover, per feedback
    /// kind: the exact answer to "how high may the bandwidth be for averaging to stay valid".
    Floquet,
    /// Fastest steady climb, descent and level horizontal speed on exact periodic orbits, and the lift
    /// peak, for both models.
    Envelope,
    /// Each feedback kind about Model 2's exact hover through a 0.2 m/s, 0.5 s `1 − cos` gust on each
    /// axis (peak deviation, recovery, saturated controls), the largest such gust it holds, and the largest
    /// steady wind it holds in each direction.
    Gust,
}

/// Flap amplitudes of the envelope study's amplitude table (deg).
pub const AMPLITUDES_DEG: [f64; 5] = [45.0, 50.0, 55.0, 60.0, 70.0];

pub use hawkmoth::studies::robustness::floquet_crossovers;

/// Progress on stderr (a spinner naming the current step, on a terminal only); it clears itself when the
/// returned closure is dropped.
fn progress() -> impl FnMut(&str) {
    struct Clear(indicatif::ProgressBar);
    impl Drop for Clear {
        fn drop(&mut self) {
            self.0.finish_and_clear();
        }
    }
    let bar = Clear(crate::progress::spinner("study"));
    move |msg: &str| bar.0.set_message(msg.to_string())
}

/// The crossovers of the bandwidth study (rad/s).
pub const BANDWIDTH_CROSSOVERS: [f64; 12] =
    [30.0, 40.0, 48.0, 60.0, 75.0, 90.0, 110.0, 130.0, 150.0, 200.0, 300.0, 500.0];

/// `hawkmoth study`.
pub fn study(m: &ModelArgs, which: StudyArg, averaging: Coordinates, plot: Option<&Path>, json: bool) -> Result<()> {
    crate::plot::check_plot_path(plot)?;
    if averaging != Coordinates::Velocity && !matches!(which, StudyArg::Floquet | StudyArg::Bandwidth) {
        return Err(CliError::Input(hawkmoth::Error::Setting {
            name: "averaging",
            expected: "only the bandwidth and floquet studies design on an averaged model of a choice of coordinates",
        }));
    }
    if plot.is_some() && !matches!(which, StudyArg::Floquet | StudyArg::Bandwidth | StudyArg::Gust) {
        return Err(CliError::Input(hawkmoth::Error::Setting {
            name: "plot",
            expected:
                "only the floquet, bandwidth and gust studies draw a plot (the others print a table: use --json for the data)",
        }));
    }
    let params = *plant(m)?.params();
    let model: Model = m.model;
    let mut pr = progress();
    let controller =
        design_controller(&ControllerSpec::averaged(params, Model::M1, Weights::default()))?.into_averaged()?;
    let value = match which {
        StudyArg::Speed => {
            let a = speed_study(params, &controller, Model::M1, &mut pr)?;
            let b = speed_study(params, &controller, Model::M2, &mut pr)?;
            let m2 = hawkmoth::model::dynamics::Plant::new(params, Model::M2)?;
            let env = hawkmoth::analysis::envelope::envelope(&m2, &hawkmoth::analysis::beatmap::hover(&m2, 100)?)?;
            let exact: Vec<_> = [Feedback::BeatMap, Feedback::BeatMean]
                .iter()
                .map(|&fb| exact_speed_study(params, Model::M2, fb, &env, &mut pr))
                .collect::<std::result::Result<_, _>>()?;
            serde_json::json!({
                "study": "speed",
                "averaged_trim": {"controller_model": "m1", "feedback": "continuous", "runs": [a, b]},
                "exact_hover_m2": exact,
                "thesis": {"m1": 0.6, "m2": 0.4},
            })
        }
        StudyArg::WingMass => {
            let r = wing_mass_study(params, &controller, &mut pr)?;
            let exact = exact_wing_mass_study(params, &mut pr)?;
            serde_json::json!({
                "study": "wing-mass",
                "exact_hover": exact,
                "averaged_trim": {"controller_model": "m1", "feedback": "continuous", "result": r},
                "thesis_percent": 6.0,
            })
        }
        StudyArg::Gust => {
            use hawkmoth::studies::gust::{axis_name, gust_study};
            let r = gust_study(params, 0.2, &mut pr)?;
            if let Some(p) = plot {
                // Per axis, the deviation the gust drives (w for a horizontal gust, u for a vertical one).
                let panel = |axis: hawkmoth::model::wind::Axis, i: usize, name: &str| Panel {
                    title: format!(
                        "{} gust of {} m/s from {} s for {} s",
                        axis_name(axis),
                        r.amplitude,
                        r.start,
                        r.duration
                    ),
                    x_label: "time (s)".into(),
                    y_label: format!("{name} deviation, once per beat (m/s)"),
                    log_x: false,
                    series: r
                        .responses
                        .iter()
                        .filter(|q| q.axis == axis)
                        .map(|q| Series {
                            colour: None,
                            style: Style::Line,
                            label: q.feedback.name().into(),
                            points: q.samples.iter().map(|(t, d)| (*t, d[i])).collect(),
                        })
                        .collect(),
                };
                write_svg(
                    p,
                    "Model 2 about its exact hover through a 1 - cos gust, per feedback kind",
                    &[
                        panel(hawkmoth::model::wind::Axis::Horizontal, 1, "w"),
                        panel(hawkmoth::model::wind::Axis::Vertical, 0, "u"),
                    ],
                )?;
            }
            serde_json::json!({"study": "gust", "result": r})
        }
        StudyArg::Floquet => {
            let r = floquet_bandwidth(params, model, &floquet_crossovers(), 100, averaging, &mut pr)?;
            if let Some(p) = plot {
                write_svg(
                    p,
                    &format!(
                        "Largest closed-loop Floquet multiplier at the exact hover, model {} (a gap: no closed-loop orbit)",
                        model.name()
                    ),
                    &[floquet_panel(String::new(), &r.points)],
                )?;
            }
            serde_json::json!({"study": "floquet", "result": r, "thesis_rad_s": 30.0})
        }
        StudyArg::Envelope => {
            let mut rows = Vec::new();
            for m in [Model::M1, Model::M2] {
                pr(&format!("envelope of {}", m.name()));
                let p = hawkmoth::model::dynamics::Plant::new(params, m)?;
                let h = hawkmoth::analysis::beatmap::hover(&p, 100)?;
                let peak = hawkmoth::analysis::envelope::lift_peak(&p, &h)?;
                let e = hawkmoth::analysis::envelope::envelope(&p, &h)?;
                rows.push(serde_json::json!({
                    "model": m.name(),
                    "hover_alpha_m_deg": h.controls[1].to_degrees(),
                    "lift_peak_alpha_m_deg": peak.alpha_m.to_degrees(),
                    "lift_peak_climb_speed": peak.climb_speed,
                    "envelope": e,
                }));
            }
            let amplitude = hawkmoth::studies::robustness::amplitude_study(params, &AMPLITUDES_DEG, &mut pr)?;
            serde_json::json!({"study": "envelope", "models": rows, "flap_amplitude_m2": amplitude})
        }
        StudyArg::Bandwidth => {
            let r = bandwidth_study(params, model, &BANDWIDTH_CROSSOVERS, averaging, &mut pr)?;
            if let Some(p) = plot {
                // Every design thin; each model's line runs up to the last design it still flies (a lost
                // design ends the line instead of pulling it to zero).
                let all: Vec<(f64, f64)> =
                    r.points.iter().filter_map(|q| q.output_bandwidth.map(|b| (q.input_crossover, b))).collect();
                let flown = |f: fn(&hawkmoth::studies::robustness::BandwidthPoint) -> bool| {
                    r.points
                        .iter()
                        .take_while(|q| f(q))
                        .filter_map(|q| q.output_bandwidth.map(|b| (q.input_crossover, b)))
                        .collect()
                };
                write_svg(
                    p,
                    "T_o bandwidth of the designs, and up to where each model flies them",
                    &[Panel {
                        title: String::new(),
                        x_label: "input crossover (rad/s)".into(),
                        y_label: "T_o bandwidth (rad/s)".into(),
                        log_x: true,
                        series: vec![
                            Series { colour: None, style: Style::Trace, label: "every design".into(), points: all },
                            Series {
                                colour: None,
                                style: Style::Line,
                                label: "flown on the averaged model".into(),
                                points: flown(|q| q.averaged_ok),
                            },
                            Series {
                                colour: None,
                                style: Style::Line,
                                label: "flown on the periodic model".into(),
                                points: flown(|q| q.periodic_ok),
                            },
                            // The answer: the design with the largest bandwidth the periodic model still flies.
                            Series {
                                colour: Some(3),
                                style: Style::Mark,
                                label: r
                                    .max_periodic_bandwidth
                                    .map_or(String::new(), |b| format!("answer: T_o bandwidth {b:.1} rad/s")),
                                points: r
                                    .points
                                    .iter()
                                    .filter(|q| {
                                        q.output_bandwidth.is_some() && q.output_bandwidth == r.max_periodic_bandwidth
                                    })
                                    .map(|q| (q.input_crossover, 0.0))
                                    .take(1)
                                    .collect(),
                            },
                        ],
                    }],
                )?;
            }
            serde_json::json!({"study": "bandwidth", "result": r, "thesis_rad_s": 30.0})
        }
    };
    if std::io::stderr().is_terminal() {
        eprintln!();
    }
    if json {
        print_json(&value)
    } else {
        emit(&study_text(&value))
    }
}

/// The human answer of a study, from its JSON (the same numbers `--json` gives).
fn study_text(v: &serde_json::Value) -> String {
    let num = |x: &serde_json::Value, unit: &str, digits: usize| match x.as_f64() {
        Some(f) => format!("{f:.digits$} {unit}").trim_end().to_string(),
        None => "none".to_string(),
    };
    let mut s = String::new();
    match v["study"].as_str().unwrap_or("") {
        "speed" => {
            s += "largest step followed on the periodic model (thesis: 0.6 m/s on Model 1, 0.4 m/s on Model 2)\n";
            s += "  averaged trim, Model 1's continuous servo:\n";
            for r in v["averaged_trim"]["runs"].as_array().into_iter().flatten() {
                s += &format!(
                    "    flown on {}: u {}, w {}\n",
                    r["plant_model"].as_str().unwrap_or("?"),
                    num(&r["max_u_step"], "m/s", 2),
                    num(&r["max_w_step"], "m/s", 2)
                );
            }
            s += "  exact hover, Model 2's beat-synchronous servos:\n";
            for r in v["exact_hover_m2"].as_array().into_iter().flatten() {
                s += &format!(
                    "    {}: climb {}, descent {}, horizontal {}\n",
                    r["feedback"].as_str().unwrap_or("?"),
                    num(&r["climb"], "m/s", 2),
                    num(&r["descent"], "m/s", 2),
                    num(&r["horizontal"], "m/s", 2)
                );
            }
        }
        "wing-mass" => {
            let e = &v["exact_hover"];
            s += &format!(
                "heaviest wings flown (thesis: about 6 % of the body mass per wing); nominal {} ({} %), a hover orbit exists up to {} ({} %)\n",
                num(&e["nominal_mg"], "mg", 1),
                num(&e["nominal_percent"], "", 2),
                num(&e["hover_exists_mg"], "mg", 1),
                num(&e["hover_exists_percent"], "", 2)
            );
            for r in e["rows"].as_array().into_iter().flatten() {
                s += &format!(
                    "  {} servo designed on {}: up to {} ({} %)\n",
                    r["feedback"].as_str().unwrap_or("?"),
                    r["controller_model"].as_str().unwrap_or("?"),
                    num(&r["max_wing_mass_mg"], "mg", 1),
                    num(&r["max_wing_mass_percent"], "", 2)
                );
            }
            let a = &v["averaged_trim"]["result"];
            s += &format!(
                "  the thesis's way (averaged trim, Model 1's continuous servo, u step {}): up to {} %\n",
                num(&a["u_step"], "m/s", 2),
                num(&a["max_wing_mass_percent"], "", 2)
            );
        }
        "floquet" => {
            let r = &v["result"];
            s += &format!(
                "largest closed-loop bandwidth that keeps the periodic loop stable (closed-loop Floquet), model {}, flapping at {} (thesis: about 30 rad/s)\n",
                r["model"].as_str().unwrap_or("?"),
                num(&r["flapping_frequency"], "rad/s", 1)
            );
            for (k, fb) in Feedback::ALL.iter().enumerate() {
                s += &format!(
                    "  {}: input crossover {}, T_o bandwidth {}\n",
                    fb.name(),
                    num(&r["max_stable_crossover"][k], "rad/s", 1),
                    num(&r["max_stable_bandwidth"][k], "rad/s", 1)
                );
            }
            // The continuous servo's orbit at its largest stable design: the analysis applies no command
            // limits, so say where its commands sit against the limit a flight has.
            let best = r["points"].as_array().into_iter().flatten().find(|p| {
                p["input_crossover"].as_f64().is_some() && p["input_crossover"] == r["max_stable_crossover"][0]
            });
            if let Some(o) = best.map(|p| &p["continuous_orbit"]).filter(|o| !o.is_null()) {
                let deg = |x: &serde_json::Value| x.as_f64().map_or(f64::NAN, f64::to_degrees);
                s += &format!(
                    "  its closed-loop orbit (no command limits): mean alpha_m {:.2} deg (lift peak, a flight's limit: {:.2} deg), phi_0 swinging +-{:.2} deg, alpha_0 +-{:.2} deg\n",
                    deg(&o["mean"][1]),
                    deg(&r["lift_peak_alpha_m"]),
                    deg(&o["swing"][0]),
                    deg(&o["swing"][2])
                );
            }
        }
        "gust" => {
            let r = &v["result"];
            s += &format!(
                "Model 2 about its exact hover (designed in still air) through a {} m/s 1 - cos gust from {} s for {} s, once per beat:\n",
                num(&r["amplitude"], "", 2),
                num(&r["start"], "", 1),
                num(&r["duration"], "", 1)
            );
            for q in r["responses"].as_array().into_iter().flatten() {
                let p = &q["peak_deviation"];
                let sat: Vec<&str> =
                    q["saturated"].as_array().into_iter().flatten().filter_map(|v| v.as_str()).collect();
                s += &format!(
                    "  {:<11} {:<10} peak u {}, w {}, theta {:.2} deg; back within 0.01 m/s, 0.5 deg {} after the gust; {}; on a limit: {}\n",
                    q["feedback"].as_str().unwrap_or("?"),
                    q["axis"].as_str().unwrap_or("?"),
                    num(&p[0], "m/s", 3),
                    num(&p[1], "m/s", 3),
                    p[2].as_f64().map_or(f64::NAN, f64::to_degrees),
                    num(&q["recovery_time"], "s", 2),
                    if q["held"].as_bool() == Some(true) { "held" } else { "NOT held" },
                    if sat.is_empty() { "none".to_string() } else { sat.join(", ") }
                );
            }
            s += "largest gust held, recovered by the end / without a control on a limit (searched to 10 m/s, to 0.01; 10.00: at least):\n";
            for l in r["largest"].as_array().into_iter().flatten() {
                s += &format!(
                    "  {:<11} {:<10} {} / {}\n",
                    l["feedback"].as_str().unwrap_or("?"),
                    l["axis"].as_str().unwrap_or("?"),
                    num(&l["held"], "m/s", 2),
                    num(&l["unsaturated"], "m/s", 2)
                );
            }
            s += "largest steady wind held from its own hover orbit in it, along / against the axis (+w at hover, up; searched to 2 m/s, to 0.01; none beyond the envelope):\n";
            let steady: Vec<&serde_json::Value> = r["steady"].as_array().into_iter().flatten().collect();
            for pair in steady.chunks(2) {
                s += &format!(
                    "  {:<11} {:<10} {} / {}\n",
                    pair[0]["feedback"].as_str().unwrap_or("?"),
                    pair[0]["axis"].as_str().unwrap_or("?"),
                    num(&pair[0]["held"], "m/s", 2),
                    pair.get(1).map_or("?".into(), |l| num(&l["held"], "m/s", 2))
                );
            }
        }
        "bandwidth" => {
            let r = &v["result"];
            s += &format!(
                "largest T_o bandwidth still flown on the periodic model {}: {} (flapping at {}; thesis: about 30 rad/s)\n",
                r["model"].as_str().unwrap_or("?"),
                num(&r["max_periodic_bandwidth"], "rad/s", 1),
                num(&r["flapping_frequency"], "rad/s", 1)
            );
        }
        "envelope" => {
            for r in v["models"].as_array().into_iter().flatten() {
                s += &format!(
                    "model {}: hover alpha_m {}, lift peak at alpha_m {} with a steady climb of {}\n",
                    r["model"].as_str().unwrap_or("?"),
                    num(&r["hover_alpha_m_deg"], "deg", 2),
                    num(&r["lift_peak_alpha_m_deg"], "deg", 2),
                    num(&r["lift_peak_climb_speed"], "m/s", 3)
                );
            }
            s += "Model 2 against the flap amplitude:\n";
            for r in v["flap_amplitude_m2"].as_array().into_iter().flatten() {
                s += &format!(
                    "  phi_m {}: hover alpha_m {}, climb {}, heaviest wings {}\n",
                    num(&r["phi_m_deg"], "deg", 0),
                    num(&r["hover_alpha_m_deg"], "deg", 2),
                    num(&r["climb_speed"], "m/s", 3),
                    num(&r["max_wing_mass_mg"], "mg", 1)
                );
            }
        }
        _ => s += &serde_json::to_string_pretty(v).unwrap_or_default(),
    }
    s += "(--json for every number)";
    s
}
