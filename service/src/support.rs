//! What the commands share: the error type and its exit codes, the model options, and output helpers.

use clap::{Args, ValueEnum};
use hawkmoth::analysis::averaging::{Averaged, Coordinates, Gauge, Order};
use hawkmoth::analysis::trim::Unknowns;
use hawkmoth::model::dynamics::{Model, Plant, State};
use hawkmoth::model::params::Params;
use std::io::Write;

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
    /// A closed-loop run did not follow its command (exit 4; its summary was printed).
    NotFollowed(String),
    /// Standard output was closed by the reader (`| head`): stop quietly (exit 0).
    Closed,
}

impl std::fmt::Display for CliError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CliError::Input(e) | CliError::Diverged(e) => write!(f, "{e}"),
            CliError::File { path, error } => write!(f, "cannot write `{path}`: {error}"),
            CliError::Other(s) | CliError::NotFollowed(s) => f.write_str(s),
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
            CliError::NotFollowed(_) => 4,
            CliError::Closed => 0,
        }
    }
}

impl From<hawkmoth::Error> for CliError {
    fn from(e: hawkmoth::Error) -> Self {
        use hawkmoth::Error as E;
        match e {
            E::Diverged { .. } => CliError::Diverged(e),
            E::TrimNotConverged { .. } => CliError::Other(format!(
                "{e}: this averaged model has no trim at these settings (expected for Model 2's second-order \
                 averaging, which has none in the thesis's coordinates: docs/validity.md; the exact hover is \
                 `hawkmoth trim --periodic`)"
            )),
            E::Numerical(_) | E::OutOfMemory { .. } => CliError::Other(e.to_string()),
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

/// Options every model command takes.
#[derive(Debug, Args, Clone)]
pub struct ModelArgs {
    /// Equations of motion: m1 (body only) or m2 (body with wing inertia). Model 3 has no averaged model
    /// of its own: `hawkmoth model3` analyses and flies it, `simulate --model m3` and `floquet --model m3`
    /// run it open loop.
    #[arg(long, value_enum, default_value = "m1")]
    pub model: Model,
    /// Override a parameter, NAME=VALUE in SI units (degrees for names ending in _deg). Repeatable.
    /// Names: hinge_offset, body_inertia_y, wing_mass, body_mass, air_density, frequency_hz,
    /// flap_amplitude_deg, stroke_plane_deg, wing_span, wing_chord, r2_hat, body_forces, ...
    /// (`hawkmoth params` lists them all).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// A steady wind, `horizontal=V,vertical=V` (m/s; horizontal along +w at hover, vertical up): the
    /// parameters wind_horizontal and wind_vertical. `trim --wind horizontal=-V` is the trim of flight at
    /// `--speed V` in still air.
    #[arg(long, value_name = "horizontal=V,vertical=V")]
    pub wind: Option<SteadyWind>,
}

/// A steady wind from the command line: `horizontal=V,vertical=V`, either part optional.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SteadyWind {
    /// Along `x_e`, `+w` at hover (m/s).
    pub horizontal: f64,
    /// Up (m/s).
    pub vertical: f64,
}

impl std::str::FromStr for SteadyWind {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let mut w = SteadyWind::default();
        for (k, v) in key_values(s, &["horizontal", "vertical"])? {
            match k {
                "horizontal" => w.horizontal = v,
                _ => w.vertical = v,
            }
        }
        Ok(w)
    }
}

/// The parameter overrides with a steady wind's appended (they are parameters: `wind_horizontal`,
/// `wind_vertical`), so every command reads the wind where it reads the vehicle.
pub fn with_wind(params: &[String], wind: Option<SteadyWind>) -> Vec<String> {
    let mut out = params.to_vec();
    if let Some(w) = wind {
        out.push(format!("wind_horizontal={}", w.horizontal));
        out.push(format!("wind_vertical={}", w.vertical));
    }
    out
}

/// Reads `key=value,key=value` into pairs, refusing keys not in `known` and values that are not finite.
fn key_values<'a>(s: &'a str, known: &[&str]) -> std::result::Result<Vec<(&'a str, f64)>, String> {
    let mut out = Vec::new();
    for part in s.split(',').filter(|p| !p.trim().is_empty()) {
        let (k, v) = part.split_once('=').ok_or_else(|| format!("`{part}`: expected NAME=VALUE"))?;
        let k = k.trim();
        if !known.contains(&k) {
            return Err(format!("unknown key `{k}` (expected {})", known.join(", ")));
        }
        let v: f64 = v.trim().parse().map_err(|_| format!("`{part}`: the value is not a number"))?;
        if !v.is_finite() {
            return Err(format!("`{part}`: the value must be finite"));
        }
        out.push((k, v));
    }
    Ok(out)
}

/// A `1 − cos` gust from the command line: `horizontal=A,start=T,duration=D` or `vertical=A,...`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GustArg(pub hawkmoth::model::wind::Gust);

impl std::str::FromStr for GustArg {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        use hawkmoth::model::wind::{Axis, Gust};
        let kv = key_values(s, &["horizontal", "vertical", "start", "duration"])?;
        let get = |k: &str| kv.iter().find(|(n, _)| *n == k).map(|(_, v)| *v);
        let (axis, amplitude) = match (get("horizontal"), get("vertical")) {
            (Some(a), None) => (Axis::Horizontal, a),
            (None, Some(a)) => (Axis::Vertical, a),
            _ => return Err("a gust is on one axis: give horizontal=A or vertical=A".into()),
        };
        let start = get("start").ok_or("a gust needs start=T (s)")?;
        let duration = get("duration").ok_or("a gust needs duration=D (s)")?;
        Ok(GustArg(Gust { axis, amplitude, start, duration }))
    }
}

/// Dryden turbulence from the command line: `intensity=S,scale=L,speed=V,seed=N`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurbulenceArg(pub hawkmoth::model::wind::Dryden);

impl std::str::FromStr for TurbulenceArg {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        let kv = key_values(s, &["intensity", "scale", "speed", "seed"])?;
        let get = |k: &str| kv.iter().find(|(n, _)| *n == k).map(|(_, v)| *v);
        let need = |k: &'static str| get(k).ok_or(format!("turbulence needs {k}="));
        let seed = get("seed").unwrap_or(0.0);
        if seed < 0.0 || seed.fract() != 0.0 || seed > 2f64.powi(53) {
            return Err(format!("seed must be a whole number from 0 to 2^53, got {seed}"));
        }
        Ok(TurbulenceArg(hawkmoth::model::wind::Dryden {
            intensity: need("intensity")?,
            scale: need("scale")?,
            speed: need("speed")?,
            seed: seed as u64,
        }))
    }
}

/// The gusts and turbulence a closed-loop run's vehicle meets (`scenario`, `model3`).
#[derive(Debug, Clone, Args)]
pub struct GustArgs {
    /// A `1 − cos` gust the flown vehicle meets, `horizontal=A,start=T,duration=D` or `vertical=A,...` (m/s,
    /// s; horizontal along +w at hover, vertical up). Repeatable. The periodic fidelity only; a controller is
    /// designed without it. The wind is sampled at each RK4 grid point and held over the step, as a
    /// co-simulation holds the plant FMU's wind inputs.
    #[arg(long = "gust", value_name = "horizontal=A,start=T,duration=D")]
    pub gusts: Vec<GustArg>,
    /// Dryden turbulence the flown vehicle meets, `intensity=S,scale=L,speed=V,seed=N` (m/s, m, m/s): RMS
    /// speed per axis, scale length, and the speed that carries the frozen turbulence past the hovering
    /// vehicle. The periodic fidelity only.
    #[arg(long, value_name = "intensity=S,scale=L,speed=V,seed=N")]
    pub turbulence: Option<TurbulenceArg>,
}

impl GustArgs {
    /// The wind of a run of `duration` s ([`gusts_and_turbulence`]).
    pub fn build(&self, duration: f64) -> Result<Option<std::sync::Arc<hawkmoth::model::wind::Wind>>> {
        gusts_and_turbulence(&self.gusts, self.turbulence, duration)
    }
}

/// The gusts and turbulence of a run of `duration` s, built (`None`: neither given).
pub fn gusts_and_turbulence(
    gusts: &[GustArg],
    turbulence: Option<TurbulenceArg>,
    duration: f64,
) -> Result<Option<std::sync::Arc<hawkmoth::model::wind::Wind>>> {
    if gusts.is_empty() && turbulence.is_none() {
        return Ok(None);
    }
    let spec = hawkmoth::model::wind::WindSpec {
        gusts: gusts.iter().map(|g| g.0).collect(),
        turbulence: turbulence.map(|t| t.0),
        ..hawkmoth::model::wind::WindSpec::still()
    };
    let d = if duration.is_finite() { duration.clamp(0.0, hawkmoth::model::wind::MAX_TURBULENCE_SECONDS) } else { 0.0 };
    Ok(Some(std::sync::Arc::new(spec.build(d)?)))
}

/// Options of the commands that also take Model 3 (`simulate`, `floquet`).
#[derive(Debug, Args, Clone)]
pub struct AnyModelArgs {
    /// Equations of motion: m1 (body only), m2 (body with wing inertia) or m3 (Model 2 with the flap
    /// driven by the hinge torque through a resonant drive).
    #[arg(long, value_enum, default_value = "m1")]
    pub model: AnyModelArg,
    /// Override a parameter, NAME=VALUE in SI units (degrees for names ending in _deg). Repeatable
    /// (`hawkmoth params` lists them all).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// A steady wind, `horizontal=V,vertical=V` (m/s; horizontal along +w at hover, vertical up): the
    /// parameters wind_horizontal and wind_vertical. `trim --wind horizontal=-V` is the trim of flight at
    /// `--speed V` in still air.
    #[arg(long, value_name = "horizontal=V,vertical=V")]
    pub wind: Option<SteadyWind>,
}

impl AnyModelArgs {
    /// The parameter overrides, the wind's included.
    pub fn overrides(&self) -> Vec<String> {
        with_wind(&self.params, self.wind)
    }

    /// The body model's arguments, `None` for Model 3.
    pub fn body(&self) -> Option<ModelArgs> {
        let model = match self.model {
            AnyModelArg::M1 => Model::M1,
            AnyModelArg::M2 => Model::M2,
            AnyModelArg::M3 => return None,
        };
        Some(ModelArgs { model, params: self.params.clone(), wind: self.wind })
    }
}

/// `--model` values of `simulate` and `floquet`.
#[derive(Debug, Clone, Copy, ValueEnum, PartialEq, Eq)]
pub enum AnyModelArg {
    /// Model 1.
    M1,
    /// Model 2.
    M2,
    /// Model 3.
    M3,
}

/// Builds the plant of the model arguments.
pub fn plant(m: &ModelArgs) -> Result<Plant> {
    let p = Params::with_overrides(&with_wind(&m.params, m.wind))?;
    Ok(Plant::new(p, m.model)?)
}

/// Which averaged model: order, second order's gauge, coordinates (`trim`, `linearize`).
#[derive(Debug, Clone, Copy, Args)]
pub struct AveragingArgs {
    /// Averaging order, 1 or 2.
    #[arg(long, default_value_t = 1)]
    pub order: u32,
    /// Second order's transformation: stroboscopic (the thesis; the averaged state is the state at
    /// mid-downstroke) or mean (the averaged state is the beat mean, as hover on the exact orbit is defined).
    #[arg(long, value_enum, default_value_t = Gauge::Stroboscopic)]
    pub gauge: Gauge,
    /// Which variables are averaged over a beat: velocity (the thesis's [u, w, theta, q]) or momentum (the
    /// momenta of body and wings; first order only; Model 2's hover within 0.5 deg of the exact orbit's).
    #[arg(long, value_enum, default_value_t = Coordinates::Velocity)]
    pub averaging: Coordinates,
}

impl Default for AveragingArgs {
    fn default() -> Self {
        AveragingArgs { order: 1, gauge: Gauge::Stroboscopic, averaging: Coordinates::Velocity }
    }
}

impl AveragingArgs {
    /// Whether every option is at its default (the periodic trims take none).
    pub fn is_default(&self) -> bool {
        self.order == 1 && self.gauge == Gauge::Stroboscopic && self.averaging == Coordinates::Velocity
    }
}

/// A helper of the command modules: the averaged model `a` describes.
pub(crate) fn averaged(m: &ModelArgs, a: &AveragingArgs) -> Result<Averaged> {
    averaged_in(m, a, None)
}

/// [`averaged`] of the plant flying in `wind` (gusts, turbulence), which its time-domain runs meet.
pub(crate) fn averaged_in(
    m: &ModelArgs,
    a: &AveragingArgs,
    wind: Option<std::sync::Arc<hawkmoth::model::wind::Wind>>,
) -> Result<Averaged> {
    let order = Order::from_number(a.order)?;
    if order == Order::First && a.gauge == Gauge::Mean {
        return Err(CliError::Input(hawkmoth::Error::BadSetting {
            name: "gauge",
            value: 1.0,
            expected: "--gauge chooses second order's transformation: give it with --order 2",
        }));
    }
    let p = match wind {
        Some(w) => plant(m)?.with_wind(w),
        None => plant(m)?,
    };
    Ok(Averaged::with_default_nodes(p, order).with_gauge(a.gauge).with_coordinates(a.averaging)?)
}

/// A helper of the command modules.
pub(crate) fn check_speed(speed: f64) -> Result<()> {
    hawkmoth::analysis::trim::check_speed(speed)?;
    Ok(())
}

/// Refuses, before any work, output paths that cannot be written: a folder that does not exist, or a path
/// that is a folder. `None` and `-` (standard output) pass.
pub fn check_output_paths<'a>(paths: impl IntoIterator<Item = Option<&'a std::path::Path>>) -> Result<()> {
    for p in paths.into_iter().flatten() {
        if p.as_os_str() == "-" {
            continue;
        }
        let error = if p.is_dir() {
            Some("it is a folder")
        } else {
            match p.parent() {
                Some(d) if !d.as_os_str().is_empty() && !d.is_dir() => Some("its folder does not exist"),
                _ => None,
            }
        };
        if let Some(error) = error {
            return Err(CliError::File { path: hawkmoth::echo(&p.to_string_lossy()), error: error.into() });
        }
    }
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

/// A helper of the command modules.
pub(crate) fn parse_perturbation(items: &[String]) -> Result<State> {
    let mut dx = [0.0; 4];
    for item in items {
        let (name, v) = hawkmoth::model::params::parse_assignment("perturb", item)?;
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

/// A helper of the command modules.
pub(crate) fn unknowns(free_pitch: bool) -> Unknowns {
    if free_pitch {
        Unknowns::PitchAndStroke
    } else {
        Unknowns::Controls
    }
}
