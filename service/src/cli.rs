//! Argument parsing and dispatch of the subcommands.

use crate::output;
use clap::{Args, Parser, Subcommand, ValueEnum};
use hawkmoth::averaging::{Averaged, Order};
use hawkmoth::dynamics::{Model, Plant, State};
use hawkmoth::linearize::{dc_svd, linearize, stroke_jacobian};
use hawkmoth::params::Params;
use hawkmoth::sim::{simulate, Fidelity, SimSettings};
use hawkmoth::studies;
use hawkmoth::trim::{trim, trim_with, Unknowns};
use std::io::Write;
use std::path::PathBuf;

/// Errors of the command line, each with its exit code.
#[derive(Debug)]
pub enum CliError {
    /// Bad parameters, settings or states (exit 2).
    Input(hawkmoth::Error),
    /// A simulation left the model's domain (exit 3).
    Diverged(hawkmoth::Error),
    /// A file named on the command line cannot be written or read (exit 2).
    File {
        /// The path given.
        path: String,
        /// What the system said.
        error: String,
    },
    /// Anything else: trim failure, I/O (exit 1).
    Other(String),
    /// Standard output was closed by the reader (`| head`): stop quietly (exit 0).
    Closed,
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Input(e) | CliError::Diverged(e) => write!(f, "{e}"),
            CliError::File { path, error } => write!(f, "cannot write `{path}`: {error}"),
            CliError::Other(s) => f.write_str(s),
            CliError::Closed => f.write_str("output closed"),
        }
    }
}

impl CliError {
    /// Process exit code.
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) | CliError::File { .. } => 2,
            CliError::Diverged(_) => 3,
            CliError::Other(_) => 1,
            CliError::Closed => 0,
        }
    }
}

impl From<hawkmoth::Error> for CliError {
    fn from(e: hawkmoth::Error) -> Self {
        use hawkmoth::Error as E;
        match e {
            E::Diverged { .. } => CliError::Diverged(e),
            E::TrimNotConverged { .. } | E::Numerical(_) => CliError::Other(e.to_string()),
            _ => CliError::Input(e),
        }
    }
}

impl From<std::io::Error> for CliError {
    fn from(e: std::io::Error) -> Self {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            return CliError::Closed;
        }
        CliError::Other(format!("I/O error: {e}"))
    }
}

/// Result of a command.
pub type Result<T> = std::result::Result<T, CliError>;

/// Modelling and control of a hovering flapping-wing micro air vehicle (hawkmoth).
#[derive(Debug, Parser)]
#[command(name = "hawkmoth", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// Options every model command takes.
#[derive(Debug, Args, Clone)]
pub struct ModelArgs {
    /// Equations of motion: m1 (body only) or m2 (body with wing inertia).
    #[arg(long, value_enum, default_value = "m1")]
    pub model: ModelArg,
    /// Override a parameter, NAME=VALUE in SI units (degrees for names ending in _deg). Repeatable.
    /// Names: hinge_offset, body_inertia_y, wing_mass, body_mass, air_density, frequency_hz,
    /// flap_amplitude_deg, stroke_plane_deg, wing_span, wing_chord, r2_hat, body_forces, ...
    /// (`hawkmoth params` lists them all).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
}

/// `--model` values.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum ModelArg {
    /// Model 1.
    M1,
    /// Model 2.
    M2,
}

impl From<ModelArg> for Model {
    fn from(m: ModelArg) -> Model {
        match m {
            ModelArg::M1 => Model::M1,
            ModelArg::M2 => Model::M2,
        }
    }
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum FidelityArg {
    Periodic,
    Averaged,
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

#[derive(Debug, Clone, Copy, ValueEnum)]
enum Study {
    HingeOffset,
    BodyInertia,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Equilibrium of the averaged model at hover or a forward speed (Tables 4.1, 4.3).
    Trim {
        #[command(flatten)]
        model: ModelArgs,
        /// Forward speed (m/s); the body stays vertical.
        #[arg(long, default_value_t = 0.0)]
        speed: f64,
        /// Averaging order, 1 or 2.
        #[arg(long, default_value_t = 1)]
        order: u32,
        /// In forward flight, solve for body pitch, phi_0 and alpha_m (alpha_0 held) instead of keeping
        /// the body vertical and solving for the three controls.
        #[arg(long)]
        free_pitch: bool,
        /// Trim on the exact periodic orbit of the time-periodic model instead of the averaged model: the
        /// controls whose orbit has beat-mean u = 0, w = --speed and the body upright (beyond the thesis;
        /// Model 2 needs 11 deg more alpha_m than its averaged trim).
        #[arg(long)]
        periodic: bool,
        /// RK4 steps per wing beat of the periodic trim.
        #[arg(long, default_value_t = 100)]
        steps_per_beat: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Averaged linear model about the trim: A, B, C, D, poles, DC SVD, stroke Jacobian (eqs. 4.7–4.15).
    Linearize {
        #[command(flatten)]
        model: ModelArgs,
        /// Averaging order, 1 or 2.
        #[arg(long, default_value_t = 1)]
        order: u32,
        /// Forward speed of the operating point (m/s).
        #[arg(long, default_value_t = 0.0)]
        speed: f64,
        /// Trim with free body pitch in forward flight (see `trim --help`).
        #[arg(long)]
        free_pitch: bool,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Open-loop simulation from the trim (optionally perturbed); writes CSV.
    /// Exits 3 if the run diverges (the samples before it are written).
    Simulate {
        #[command(flatten)]
        model: ModelArgs,
        /// periodic (time-periodic model), averaged (first order) or linear.
        #[arg(long, value_enum, default_value = "periodic")]
        fidelity: FidelityArg,
        /// Simulated time (s).
        #[arg(long, default_value_t = 1.0)]
        duration: f64,
        /// RK4 steps per wing beat.
        #[arg(long, default_value_t = 100)]
        steps_per_beat: usize,
        /// Write every N-th step.
        #[arg(long, default_value_t = 1)]
        decimate: usize,
        /// Forward speed of the trim (m/s).
        #[arg(long, default_value_t = 0.0)]
        speed: f64,
        /// Initial perturbation from the trim, NAME=VALUE with NAME in u, w, theta_deg, q. Repeatable.
        #[arg(long, value_name = "NAME=VALUE")]
        perturb: Vec<String>,
        /// Start of the periodic run: exact (on the exact hover orbit, at its controls: the vehicle
        /// hovers) or averaged (at the averaged trim's state and controls, as the thesis). The averaged and
        /// linear fidelities always start at the averaged trim.
        #[arg(long, value_enum, default_value = "exact")]
        trim: crate::hover_cmds::TrimArg,
        /// CSV output file, or - for standard output.
        #[arg(long, default_value = "-")]
        csv: String,
    },
    /// Trade studies of section 4.3 (Tables 4.6, 4.7).
    Sweep {
        #[command(flatten)]
        model: ModelArgs,
        /// hinge-offset (l1 from 1 to 0 of nominal) or body-inertia (1e-7 … 1e-4 kg m²).
        #[arg(value_enum)]
        study: Study,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// LQ-servo design on the averaged hover model (section 5.1): gains, closed-loop poles, crossovers.
    Lqr {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        weights: crate::control_cmds::WeightArgs,
        /// Search the pitch and integrator weights for this input crossover (rad/s) instead of using
        /// the weights as given (Table 5.1's design families).
        #[arg(long)]
        crossover: Option<f64>,
        /// Write the singular values of every loop map (Figs. 5.2–5.9) to this .json or .csv file.
        #[arg(long)]
        loops: Option<PathBuf>,
        /// Plot those singular values to this .svg file.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Closed-loop step commands on the linear, averaged and/or time-periodic model (Figs. 5.10–5.31).
    /// Exits 3 if a run diverges (its samples up to then are written).
    Scenario {
        #[command(flatten)]
        model: ModelArgs,
        #[command(flatten)]
        weights: crate::control_cmds::WeightArgs,
        /// Step command NAME=VALUE with NAME in u, w (m/s), theta_deg. Repeatable.
        #[arg(long = "command", value_name = "NAME=VALUE")]
        commands: Vec<String>,
        /// linear, averaged, periodic or all.
        #[arg(long, value_enum, default_value = "all")]
        fidelity: crate::control_cmds::FidelityChoice,
        /// Simulated time (s).
        #[arg(long, default_value_t = 5.0)]
        duration: f64,
        /// Model the controller is designed on (default: the flown model).
        #[arg(long, value_enum)]
        controller_model: Option<ModelArg>,
        /// RK4 steps per wing beat (periodic model; the others take a tenth).
        #[arg(long, default_value_t = 100)]
        steps_per_beat: usize,
        /// Write every N-th step.
        #[arg(long, default_value_t = 10)]
        decimate: usize,
        /// When the continuous servo's output is recomputed: stage (every RK4 stage) or step (once per
        /// step, held: what a plant + controller co-simulation at the step does).
        #[arg(long, value_enum, default_value = "stage")]
        control_update: crate::control_cmds::UpdateArg,
        /// Operating point of the periodic run: exact (hover on the exact periodic orbit, the run
        /// starts there) or averaged (the thesis's first-order averaged trim).
        #[arg(long, value_enum, default_value = "exact")]
        trim: crate::hover_cmds::TrimArg,
        /// Feedback on the periodic model about the exact hover: beat-map (discrete LQ servo on the
        /// beat-to-beat map), beat-map-amplitude (the same with the flap amplitude as a fourth control;
        /// the CSV gains a d_phi_m column), beat-mean (the continuous design fed the beat mean) or
        /// continuous (the thesis's servo fed the instantaneous state). The averaged trim always uses
        /// continuous.
        #[arg(long, value_enum, default_value = "beat-map")]
        feedback: crate::hover_cmds::FeedbackArg,
        /// CSV output file, or - for standard output.
        #[arg(long, default_value = "-")]
        csv: String,
        /// Plot the runs to this .svg file.
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Closed-loop studies: speed (largest step followed), wing-mass (the heaviest wings each controller
    /// flies, beside the heaviest that can hover at all), bandwidth (where averaging stops being valid, in
    /// the time domain), floquet (the same from closed-loop Floquet multipliers), envelope (fastest steady
    /// climb, descent and horizontal flight on exact periodic orbits).
    Study {
        #[command(flatten)]
        model: ModelArgs,
        /// speed, wing-mass, bandwidth, floquet or envelope.
        #[arg(value_enum)]
        study: crate::control_cmds::StudyArg,
        /// Plot to this .svg file (bandwidth and floquet studies).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Periodic orbits and Floquet exponents beside the averaged poles (beyond the thesis): the orbit at
    /// the averaged trim controls, the exact hover with its beat-to-beat map, the lift peak, and the
    /// closed-loop Floquet multipliers of the three feedback kinds.
    Floquet {
        #[command(flatten)]
        model: ModelArgs,
        /// RK4 steps per wing beat.
        #[arg(long, default_value_t = 200)]
        steps_per_beat: usize,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Start the gRPC service (the main job): hawkmoth.v1 Simulation/Analysis/Control services, health,
    /// reflection. Loopback only unless --addr says otherwise.
    Serve {
        /// Listen address (use 0.0.0.0:50051 inside a container).
        #[arg(long, default_value = "127.0.0.1:50051")]
        addr: std::net::SocketAddr,
        /// File holding a bearer token the hawkmoth services then require (health and reflection stay open).
        #[arg(long)]
        token_file: Option<PathBuf>,
        /// Most sessions at once.
        #[arg(long, default_value_t = 1024)]
        max_sessions: usize,
        /// Seconds after which an untouched session is dropped.
        #[arg(long, default_value_t = 900)]
        idle_timeout: u64,
        /// Seconds in-flight calls may run after SIGINT/SIGTERM.
        #[arg(long, default_value_t = 4)]
        drain: u64,
    },
    /// Ask a running server for its health (exit 0 if SERVING): for container HEALTHCHECKs.
    Health {
        /// Server address.
        #[arg(long, default_value = "127.0.0.1:50051")]
        addr: std::net::SocketAddr,
    },
    /// List every parameter with its unit, default and description.
    Params {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Regenerate docs/reproduction.md: the thesis's tables beside our numbers.
    Reproduce {
        /// Where to write the report.
        #[arg(long, default_value = "docs/reproduction.md")]
        output: PathBuf,
        /// Do not write; exit 1 if the file differs from what would be written.
        #[arg(long)]
        check: bool,
    },
}

/// Builds the plant of the model arguments.
pub fn plant(m: &ModelArgs) -> Result<Plant> {
    let p = Params::with_overrides(&m.params)?;
    Ok(Plant::new(p, m.model.into())?)
}

fn averaged(m: &ModelArgs, order: u32) -> Result<Averaged> {
    Ok(Averaged::with_default_nodes(plant(m)?, Order::from_number(order)?))
}

fn check_speed(speed: f64) -> Result<()> {
    hawkmoth::trim::check_speed(speed)?;
    Ok(())
}

/// Pretty JSON on standard output.
pub fn print_json(v: &impl serde::Serialize) -> Result<()> {
    let s = serde_json::to_string_pretty(v).map_err(|e| CliError::Other(e.to_string()))?;
    emit(&s)
}

/// Writes a line to standard output; a closed pipe (`| head`) becomes [`CliError::Closed`].
pub fn emit(s: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    Ok(writeln!(out, "{s}").and_then(|_| out.flush())?)
}

fn parse_perturbation(items: &[String]) -> Result<State> {
    let mut dx = [0.0; 4];
    for item in items {
        let (name, v) = hawkmoth::params::parse_assignment("perturb", item)?;
        if !v.is_finite() {
            return Err(CliError::Input(hawkmoth::Error::Parse {
                name: "perturb".into(),
                input: hawkmoth::echo(item),
                expected: "the value must be finite",
            }));
        }
        match name {
            "u" => dx[0] = v,
            "w" => dx[1] = v,
            "theta_deg" => dx[2] = v.to_radians(),
            "q" => dx[3] = v,
            _ => {
                return Err(CliError::Input(hawkmoth::Error::UnknownName {
                    kind: "perturbation",
                    got: hawkmoth::echo(name),
                    expected: "u, w, theta_deg, q".into(),
                }))
            }
        }
    }
    Ok(dx)
}

/// Runs one parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Trim { model, speed, order, free_pitch, periodic, steps_per_beat, json } => {
            check_speed(speed)?;
            if periodic {
                if free_pitch || order != 1 {
                    return Err(CliError::Input(hawkmoth::Error::BadSetting {
                        name: "periodic",
                        value: 1.0,
                        expected: "--periodic trims the time-periodic model: it takes neither --order nor --free-pitch",
                    }));
                }
                return crate::hover_cmds::exact_trim_cmd(&model, speed, steps_per_beat, json);
            }
            let avg = averaged(&model, order)?;
            let t = trim_with(&avg, speed, unknowns(free_pitch))?;
            let out = output::TrimOut::new(avg.plant().model(), order, &t);
            if json {
                print_json(&out)
            } else {
                emit(&out.text())
            }
        }
        Command::Linearize { model, order, speed, free_pitch, json } => {
            check_speed(speed)?;
            let avg = averaged(&model, order)?;
            let t = trim_with(&avg, speed, unknowns(free_pitch))?;
            let ss = linearize(&avg, &t);
            let svd = dc_svd(&ss).ok();
            let jac = stroke_jacobian(&Averaged::first(avg.plant().clone()), &t)?;
            let out = output::LinearOut::new(avg.plant().model(), order, &ss, svd, jac);
            if json {
                print_json(&out)
            } else {
                emit(&out.text())
            }
        }
        Command::Simulate { model, fidelity, duration, steps_per_beat, decimate, speed, perturb, trim: start, csv } => {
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
        Command::Sweep { model, study, json } => {
            let p = plant(&model)?;
            let nodes = hawkmoth::averaging::DEFAULT_NODES;
            let points = match study {
                Study::HingeOffset => studies::hinge_offset_sweep(*p.params(), p.model(), nodes)?,
                Study::BodyInertia => studies::body_inertia_sweep(*p.params(), p.model(), nodes)?,
            };
            if json {
                print_json(&output::SweepOut::new(p.model(), study_name(study), &points))
            } else {
                emit(&output::SweepOut::new(p.model(), study_name(study), &points).text())
            }
        }
        Command::Lqr { model, weights, crossover, loops, plot, json } => {
            crate::control_cmds::lqr(&model, &weights, crossover, loops.as_deref(), plot.as_deref(), json)
        }
        Command::Scenario {
            model,
            weights,
            commands,
            fidelity,
            duration,
            controller_model,
            steps_per_beat,
            decimate,
            control_update,
            trim,
            feedback,
            csv,
            plot,
        } => crate::control_cmds::scenario(crate::control_cmds::ScenarioArgs {
            control_update,
            trim,
            feedback: feedback.into(),
            model: &model,
            weights: &weights,
            commands: &commands,
            fidelity,
            duration,
            controller_model: controller_model.map(Into::into),
            steps_per_beat,
            decimate,
            csv: &csv,
            plot: plot.as_deref(),
        }),
        Command::Study { model, study, plot, json } => crate::control_cmds::study(&model, study, plot.as_deref(), json),
        Command::Floquet { model, steps_per_beat, json } => crate::hover_cmds::floquet(&model, steps_per_beat, json),
        Command::Serve { addr, token_file, max_sessions, idle_timeout, drain } => {
            let token = match token_file {
                Some(p) => {
                    let t = std::fs::read_to_string(&p)?.trim().to_string();
                    if t.is_empty() {
                        return Err(CliError::Other(format!("{}: empty token", p.display())));
                    }
                    Some(t)
                }
                None => None,
            };
            if !addr.ip().is_loopback() && token.is_none() {
                eprintln!(
                    "hawkmoth: warning: serving on {addr} without --token-file: anyone who can reach it can use it"
                );
            }
            let opts = crate::grpc::server::Options {
                addr,
                token,
                limits: crate::grpc::sessions::Limits {
                    max_sessions,
                    idle_timeout: std::time::Duration::from_secs(idle_timeout),
                    ..Default::default()
                },
                drain: std::time::Duration::from_secs(drain),
            };
            let rt = tokio::runtime::Builder::new_multi_thread().enable_all().build()?;
            rt.block_on(crate::grpc::server::serve(opts)).map_err(|e| CliError::Other(format!("server: {e}")))
        }
        Command::Health { addr } => {
            let rt = tokio::runtime::Builder::new_current_thread().enable_all().build()?;
            rt.block_on(async {
                let ch = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))
                    .map_err(|e| CliError::Other(e.to_string()))?
                    .connect_timeout(std::time::Duration::from_secs(2))
                    .timeout(std::time::Duration::from_secs(2))
                    .connect()
                    .await
                    .map_err(|e| CliError::Other(format!("cannot reach {addr}: {e}")))?;
                let mut c = tonic_health::pb::health_client::HealthClient::new(ch);
                let r = c
                    .check(tonic_health::pb::HealthCheckRequest { service: String::new() })
                    .await
                    .map_err(|e| CliError::Other(format!("health check failed: {e}")))?;
                if r.into_inner().status == tonic_health::pb::health_check_response::ServingStatus::Serving as i32 {
                    emit("SERVING")
                } else {
                    Err(CliError::Other("not serving".into()))
                }
            })
        }
        Command::Params { json } => {
            let rows = output::param_rows();
            if json {
                print_json(&rows)
            } else {
                for r in rows {
                    emit(&format!("{:<24} {:>12} {:<8} {}", r.name, r.default, r.unit, r.description))?;
                }
                Ok(())
            }
        }
        Command::Reproduce { output, check } => {
            let (text, figures) = crate::reproduce::report()?;
            let dir = output.parent().unwrap_or(std::path::Path::new(".")).join("figures");
            let files: Vec<(PathBuf, String)> = std::iter::once((output.clone(), text))
                .chain(figures.into_iter().map(|(name, svg)| (dir.join(name), svg)))
                .collect();
            if check {
                for (path, content) in &files {
                    if std::fs::read_to_string(path).unwrap_or_default() != *content {
                        return Err(CliError::Other(format!(
                            "{} is stale: run `hawkmoth reproduce` (or `cargo xtask reproduce`) and commit it",
                            path.display()
                        )));
                    }
                }
                eprintln!("{} and its figures are current", output.display());
                Ok(())
            } else {
                std::fs::create_dir_all(&dir).map_err(|e| CliError::Other(format!("{}: {e}", dir.display())))?;
                for (path, content) in &files {
                    std::fs::write(path, content).map_err(|e| CliError::Other(format!("{}: {e}", path.display())))?;
                    eprintln!("wrote {}", path.display());
                }
                Ok(())
            }
        }
    }
}

fn unknowns(free_pitch: bool) -> Unknowns {
    if free_pitch {
        Unknowns::PitchAndStroke
    } else {
        Unknowns::Controls
    }
}

fn study_name(s: Study) -> &'static str {
    match s {
        Study::HingeOffset => "hinge-offset",
        Study::BodyInertia => "body-inertia",
    }
}
