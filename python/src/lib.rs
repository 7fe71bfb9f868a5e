//! `hawkmoth._native`: the hawkmoth core in-process for Python. Each function is a thin wrapper over the
//! same core calls the command line and the gRPC service make, so the numbers are theirs to the bit. The
//! interpreter lock is released while the core computes; bad input raises `ValueError` with core's message
//! (which names the field and echoes the value), a run or search that fails raises `RuntimeError`.

use hawkmoth::analysis::averaging::{Averaged, Coordinates, Gauge, Order};
use hawkmoth::analysis::trim::{trim_with, Trim, Unknowns};
use hawkmoth::control::loops::{input_crossover, output_bandwidth, settling_time};
use hawkmoth::control::Weights;
use hawkmoth::flight::hover::Feedback;
use hawkmoth::flight::scenario::Scenario;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth::vehicle::factory::Start;
use hawkmoth::{
    analysis::linearize::{linearize as core_linearize, StateSpace},
    analysis::numeric::Pole,
};
use hawkmoth::{flight::fidelity::Fidelity, integrate::sampled::SimSettings};
use hawkmoth::{
    flight::summary::{RunSummary, StateDeviation, COMMAND_NAMES, CONTROL_DEVIATION_NAMES},
    vehicle::spec::{run_spec, ClosedLoopSpec},
};
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::exceptions::{PyMemoryError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Core's error as the Python exception a caller expects: `ValueError` for what the caller gave,
/// `MemoryError` for a run whose samples cannot be reserved, `RuntimeError` for what the model could not
/// do with it.
fn err(e: hawkmoth::Error) -> PyErr {
    match e.kind() {
        hawkmoth::ErrorKind::Input => PyValueError::new_err(e.to_string()),
        hawkmoth::ErrorKind::Memory => PyMemoryError::new_err(e.to_string()),
        _ => PyRuntimeError::new_err(e.to_string()),
    }
}

/// How often a waiting call checks for signals (Ctrl-C) while the core computes.
const SIGNAL_POLL: std::time::Duration = std::time::Duration::from_millis(50);

/// Runs core work `f` on a worker thread with the interpreter lock released, as one cancellable scope
/// (core's `cancel`): the calling thread waits for it and checks Python's signals every [`SIGNAL_POLL`].
/// When a signal handler raises (Ctrl-C: `KeyboardInterrupt`), the work is cancelled, stops at its next
/// poll (a fraction of a second), and the exception propagates; nothing of the run is returned.
fn interruptible<T: Send>(py: Python<'_>, f: impl FnOnce() -> hawkmoth::Result<T> + Send) -> R<T> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let (tx, rx) = std::sync::mpsc::sync_channel(1);
    let rx = std::sync::Mutex::new(rx);
    std::thread::scope(|scope| {
        let flags = [stop.clone()];
        scope.spawn(move || {
            let _ = tx.send(hawkmoth::cancel::cancellable(&flags, f));
        });
        loop {
            // (The receiver is not `Sync`; the mutex lends it to the lock-free wait.)
            match py.detach(|| rx.lock().unwrap_or_else(|e| e.into_inner()).recv_timeout(SIGNAL_POLL)) {
                Ok(r) => return r.map_err(err),
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(PyRuntimeError::new_err("the computation's worker thread failed"))
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if let Err(e) = py.check_signals() {
                        stop.store(true, Ordering::Relaxed);
                        // The scope joins the worker, which stops at its next poll of the flag.
                        return Err(e);
                    }
                }
            }
        }
    })
}

type R<T> = Result<T, PyErr>;

fn parse<T: std::str::FromStr<Err = hawkmoth::Error>>(s: &str) -> R<T> {
    s.parse().map_err(err)
}

/// The parameters: the defaults with `params` (a mapping of names `hawkmoth params` lists to values in
/// their public units, degrees for `_deg` names) applied.
/// The parameters of a `params` dict, with `wind = (horizontal, vertical)` (m/s) as the steady wind
/// parameters `wind_horizontal`, `wind_vertical` (not both ways).
fn params(p: Option<&Bound<'_, PyDict>>, wind: Option<(f64, f64)>) -> R<Params> {
    let mut out = Params::default();
    if let Some((h, v)) = wind {
        if p.is_some_and(|p| {
            p.contains("wind_horizontal").unwrap_or(false) || p.contains("wind_vertical").unwrap_or(false)
        }) {
            return Err(PyValueError::new_err(
                "give the steady wind as `wind=(horizontal, vertical)` or as the parameters wind_horizontal, wind_vertical, not both",
            ));
        }
        out.set("wind_horizontal", h).map_err(err)?;
        out.set("wind_vertical", v).map_err(err)?;
    }
    if let Some(p) = p {
        for (k, v) in p.iter() {
            let name: String = k.extract()?;
            let value: f64 = v.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "parameter `{name}` must be a number, got {}",
                    v.repr().map_or("?".into(), |r| r.to_string())
                ))
            })?;
            out.set(&name, value).map_err(err)?;
        }
    }
    Ok(out)
}

fn body_model(model: &str) -> R<Model> {
    parse(model)
}

fn gauge(g: &str) -> R<Gauge> {
    match g {
        "stroboscopic" => Ok(Gauge::Stroboscopic),
        "mean" => Ok(Gauge::Mean),
        _ => Err(err(hawkmoth::Error::UnknownName {
            kind: "gauge",
            got: hawkmoth::echo(g),
            expected: "stroboscopic, mean".into(),
        })),
    }
}

fn arr1<'py>(py: Python<'py>, v: impl IntoIterator<Item = f64>) -> Bound<'py, PyArray1<f64>> {
    v.into_iter().collect::<Vec<f64>>().into_pyarray(py)
}

fn arr2<'py, const ROWS: usize, const COLS: usize>(
    py: Python<'py>,
    m: &hawkmoth::nalgebra::SMatrix<f64, ROWS, COLS>,
) -> R<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = hawkmoth::analysis::numeric::rows(m).iter().map(|r| r.to_vec()).collect();
    Ok(PyArray2::from_vec2(py, &rows)?)
}

fn poles<'py>(py: Python<'py>, p: &[Pole]) -> Bound<'py, PyArray1<numpy::Complex64>> {
    p.iter().map(|p| numpy::Complex64::new(p.re, p.im)).collect::<Vec<_>>().into_pyarray(py)
}

fn trim_dict<'py>(py: Python<'py>, t: &Trim) -> R<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("state", arr1(py, t.state))?;
    d.set_item("controls", arr1(py, t.controls))?;
    d.set_item("residual", t.residual)?;
    d.set_item("iterations", t.iterations)?;
    Ok(d)
}

/// Every parameter: a list of dicts with `name`, `unit`, `default` (in that unit) and `description`.
#[pyfunction]
fn parameters(py: Python<'_>) -> R<Bound<'_, PyList>> {
    let defaults = Params::default();
    let list = PyList::empty(py);
    for s in hawkmoth::model::params::all_parameters() {
        let d = PyDict::new(py);
        d.set_item("name", s.name)?;
        d.set_item("unit", s.unit)?;
        d.set_item("default", s.get(&defaults))?;
        d.set_item("description", s.description)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The hover trim (or at forward speed `speed`, m/s) of the averaged model (`kind="averaged"`, the thesis;
/// `order` 1 or 2, `gauge` "stroboscopic" or "mean" for second order), or hover on the exact periodic orbit
/// (`kind="periodic"`: `state` is then the beat mean, with `orbit_start`, `q_ripple` and the Floquet
/// exponents). Controls `[phi_0, alpha_m, alpha_0]` in radians. As `hawkmoth trim [--periodic] --json`.
#[pyfunction]
#[pyo3(signature = (model="m1", order=1, gauge="stroboscopic", speed=0.0, kind="averaged", steps_per_beat=100, params=None, wind=None, averaging="velocity"))]
#[allow(clippy::too_many_arguments)]
fn trim<'py>(
    py: Python<'py>,
    model: &str,
    order: u32,
    gauge: &str,
    speed: f64,
    kind: &str,
    steps_per_beat: usize,
    params: Option<&Bound<'py, PyDict>>,
    wind: Option<(f64, f64)>,
    averaging: &str,
) -> R<Bound<'py, PyDict>> {
    let (m, p, o, g) =
        (body_model(model)?, self::params(params, wind)?, Order::from_number(order).map_err(err)?, self::gauge(gauge)?);
    let a = parse::<Coordinates>(averaging)?;
    hawkmoth::analysis::trim::check_speed(speed).map_err(err)?;
    match kind {
        "averaged" => {
            let t = interruptible(py, || {
                let avg = Averaged::with_default_nodes(Plant::new(p, m)?, o).with_gauge(g).with_coordinates(a)?;
                trim_with(&avg, speed, Unknowns::Controls)
            })?;
            trim_dict(py, &t)
        }
        "periodic" => {
            if order != 1 || speed != 0.0 || a != Coordinates::Velocity {
                return Err(err(hawkmoth::Error::BadSetting {
                    name: "kind",
                    value: 1.0,
                    expected: "a periodic trim is hover on the exact orbit: no order, no speed, no averaging",
                }));
            }
            let h = interruptible(py, || hawkmoth::analysis::beatmap::hover(&Plant::new(p, m)?, steps_per_beat))?;
            let d = trim_dict(py, &hawkmoth::analysis::beatmap::hover_trim(&h))?;
            d.set_item("orbit_start", arr1(py, h.map.start))?;
            d.set_item("q_ripple", h.q_ripple)?;
            d.set_item("floquet_exponents", poles(py, &h.map.exponents().map_err(err)?))?;
            Ok(d)
        }
        _ => Err(err(hawkmoth::Error::UnknownName {
            kind: "kind",
            got: hawkmoth::echo(kind),
            expected: "averaged, periodic".into(),
        })),
    }
}

fn state_space<'py>(py: Python<'py>, ss: &StateSpace) -> R<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("A", arr2(py, &ss.a)?)?;
    d.set_item("B", arr2(py, &ss.b)?)?;
    d.set_item("C", arr2(py, &ss.c)?)?;
    d.set_item("D", arr2(py, &ss.d)?)?;
    d.set_item("B_wind", arr2(py, &ss.b_wind)?)?;
    d.set_item("poles", poles(py, &ss.poles().map_err(err)?))?;
    d.set_item("state_names", ss.states.to_vec())?;
    d.set_item("state_units", ss.state_units.to_vec())?;
    d.set_item("input_names", ss.inputs.to_vec())?;
    d.set_item("output_names", ss.outputs.to_vec())?;
    d.set_item("operating_point", trim_dict(py, &ss.operating_point)?)?;
    Ok(d)
}

/// The averaged linear model about the hover trim (or at `speed`): `A, B, C, D` as arrays, the poles
/// (complex), the signal names and the operating point. As `hawkmoth linearize --json`.
#[pyfunction]
#[pyo3(signature = (model="m1", order=1, speed=0.0, params=None, wind=None, averaging="velocity"))]
fn linearize<'py>(
    py: Python<'py>,
    model: &str,
    order: u32,
    speed: f64,
    params: Option<&Bound<'py, PyDict>>,
    wind: Option<(f64, f64)>,
    averaging: &str,
) -> R<Bound<'py, PyDict>> {
    let (m, p, o) = (body_model(model)?, self::params(params, wind)?, Order::from_number(order).map_err(err)?);
    let a = parse::<Coordinates>(averaging)?;
    hawkmoth::analysis::trim::check_speed(speed).map_err(err)?;
    let ss = interruptible(py, || {
        let avg = Averaged::with_default_nodes(Plant::new(p, m)?, o).with_coordinates(a)?;
        let t = trim_with(&avg, speed, Unknowns::Controls)?;
        Ok(core_linearize(&avg, &t))
    })?;
    state_space(py, &ss)
}

/// Gusts (`{"horizontal" or "vertical": A, "start": T, "duration": D}`) and turbulence (`{"intensity",
/// "scale", "speed", "seed"}`) as core's wind for a run of `duration` s; `None` when neither is given.
fn wind_of(
    gusts: Option<Vec<std::collections::HashMap<String, f64>>>,
    turbulence: Option<std::collections::HashMap<String, f64>>,
    duration: f64,
) -> R<Option<std::sync::Arc<hawkmoth::model::wind::Wind>>> {
    use hawkmoth::model::wind::{Axis, Dryden, Gust, WindSpec};
    let bad = |expected: &'static str| err(hawkmoth::Error::Setting { name: "wind", expected });
    let gusts = gusts.unwrap_or_default();
    if gusts.is_empty() && turbulence.is_none() {
        return Ok(None);
    }
    let mut spec = WindSpec::still();
    for g in &gusts {
        let keys_ok = g.keys().all(|k| ["horizontal", "vertical", "start", "duration"].contains(&k.as_str()));
        let (axis, amplitude) = match (g.get("horizontal"), g.get("vertical")) {
            (Some(&a), None) => (Axis::Horizontal, a),
            (None, Some(&a)) => (Axis::Vertical, a),
            _ => return Err(bad("a gust is one axis's amplitude (horizontal or vertical) with start and duration")),
        };
        let (Some(&start), Some(&duration), true) = (g.get("start"), g.get("duration"), keys_ok) else {
            return Err(bad("a gust is one axis's amplitude (horizontal or vertical) with start and duration"));
        };
        spec.gusts.push(Gust { axis, amplitude, start, duration });
    }
    if let Some(t) = turbulence {
        let get = |k: &str| t.get(k).copied();
        if !t.keys().all(|k| ["intensity", "scale", "speed", "seed"].contains(&k.as_str())) {
            return Err(bad("turbulence takes intensity, scale, speed and seed"));
        }
        let (Some(intensity), Some(scale), Some(speed)) = (get("intensity"), get("scale"), get("speed")) else {
            return Err(bad("turbulence takes intensity, scale, speed and seed"));
        };
        let seed = get("seed").unwrap_or(0.0);
        if !(seed >= 0.0 && seed.fract() == 0.0 && seed <= 2f64.powi(53)) {
            return Err(bad("the turbulence seed is a whole number from 0 to 2^53"));
        }
        spec.turbulence = Some(Dryden { intensity, scale, speed, seed: seed as u64 });
    }
    let d = if duration.is_finite() {
        (duration + 1.0).clamp(0.0, hawkmoth::model::wind::MAX_TURBULENCE_SECONDS)
    } else {
        0.0
    };
    Ok(Some(std::sync::Arc::new(spec.build(d).map_err(err)?)))
}

fn weights(q: Option<Vec<f64>>, r: Option<Vec<f64>>) -> R<Weights> {
    let d = Weights::default();
    Weights::from_slices(&q.unwrap_or(d.q.to_vec()), &r.unwrap_or(d.r.to_vec())).map_err(err)
}

/// The LQ servo with integrators on `u, w, theta` designed on the averaged hover model (section 5.1): the
/// gain `K` (3x7), the closed-loop poles, the input crossover, output bandwidth and settling time. `q` (7)
/// and `r` (3) are the diagonal weights (default: the project's). As `hawkmoth lqr --json`.
#[pyfunction]
#[pyo3(signature = (model="m1", q=None, r=None, params=None, wind=None, averaging="velocity"))]
fn design_lqr<'py>(
    py: Python<'py>,
    model: &str,
    q: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
    params: Option<&Bound<'py, PyDict>>,
    wind: Option<(f64, f64)>,
    averaging: &str,
) -> R<Bound<'py, PyDict>> {
    let (m, p, w) = (body_model(model)?, self::params(params, wind)?, weights(q, r)?);
    let averaging = parse::<Coordinates>(averaging)?;
    use hawkmoth::vehicle::spec::{design_controller, ControllerSpec};
    let spec = ControllerSpec { averaging, ..ControllerSpec::averaged(p, m, w) };
    let d = interruptible(py, || design_controller(&spec)?.into_averaged())?;
    let out = PyDict::new(py);
    out.set_item("K", arr2(py, &d.k)?)?;
    out.set_item("closed_loop_poles", poles(py, &d.closed_loop_poles))?;
    out.set_item("input_crossover", input_crossover(&d))?;
    out.set_item("output_bandwidth", output_bandwidth(&d))?;
    out.set_item("settling_time", settling_time(&d))?;
    out.set_item("riccati_residual", d.riccati_residual)?;
    out.set_item("q", d.weights.q.to_vec())?;
    out.set_item("r", d.weights.r.to_vec())?;
    out.set_item("plant", state_space(py, &d.plant)?)?;
    Ok(out)
}

/// An open-loop run from the trim with its controls held, as `hawkmoth simulate`: the periodic model from
/// the exact periodic hover orbit (`start="periodic"`; "exact" is read too) or the averaged trim (`"averaged"`), or the averaged or linear
/// model; `perturbation` is added to the start state; `gusts` and `turbulence` (as `scenario`'s) reach the
/// periodic model, held over each grid step. Returns `time, u, w, theta, q` (absolute states) as
/// arrays, the held `controls`, and `diverged` (None, or why the run stopped early).
#[pyfunction]
#[pyo3(signature = (model="m1", fidelity="periodic", start="periodic", duration=1.0, steps_per_beat=100, decimate=1, perturbation=None, params=None, wind=None, gusts=None, turbulence=None))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    model: &str,
    fidelity: &str,
    start: &str,
    duration: f64,
    steps_per_beat: usize,
    decimate: usize,
    perturbation: Option<[f64; 4]>,
    params: Option<&Bound<'py, PyDict>>,
    wind: Option<(f64, f64)>,
    gusts: Option<Vec<std::collections::HashMap<String, f64>>>,
    turbulence: Option<std::collections::HashMap<String, f64>>,
) -> R<Bound<'py, PyDict>> {
    let (m, p, fid) = (body_model(model)?, self::params(params, wind)?, parse::<Fidelity>(fidelity)?);
    let start = start_of(start)?;
    let settings = SimSettings { duration, steps_per_beat, decimate };
    let dx = perturbation.unwrap_or([0.0; 4]);
    let air = wind_of(gusts, turbulence, duration)?;
    let (tr, t) = interruptible(py, || {
        let plant = Plant::new(p, m)?;
        let avg = Averaged::first(match air {
            Some(w) => plant.with_wind(w),
            None => plant,
        });
        hawkmoth::vehicle::factory::open_loop_run(&avg, fid, start, 0.0, &dx, &settings)
    })?;
    let d = trajectory_dict(py, &tr)?;
    d.set_item("controls", arr1(py, t.controls))?;
    d.set_item("fidelity", fid.name())?;
    d.set_item("period", p.stroke.period())?;
    Ok(d)
}

/// An open-loop trajectory as `time, u, w, theta, q` arrays (absolute) and `diverged` (None, or why it stopped early).
fn trajectory_dict<'py>(py: Python<'py>, tr: &hawkmoth::integrate::sampled::Trajectory) -> R<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time", arr1(py, tr.samples.iter().map(|s| s.t)))?;
    for (i, n) in ["u", "w", "theta", "q"].iter().enumerate() {
        d.set_item(*n, arr1(py, tr.samples.iter().map(|s| s.x[i])))?;
    }
    d.set_item("diverged", tr.diverged.as_ref().map(|e| e.to_string()))?;
    Ok(d)
}

/// Many vehicles flown open loop at once (core's `batch`): `params` is one dict of parameter overrides
/// per vehicle, `controls` their held stroke controls `[phi_0, alpha_m, alpha_0]` (rad) and `starts` their
/// states `[u, w, theta, q]` at `t = 0`, one row per vehicle. Every vehicle must flap at the same frequency,
/// so the samples line up. Runs on `threads` threads (default: the machine's cores) with the GIL released;
/// returns one dict per vehicle, as [`simulate`] does, each equal to flying that vehicle alone.
#[pyfunction]
#[pyo3(signature = (params, controls, starts, model="m1", duration=1.0, steps_per_beat=100, decimate=1, threads=None))]
#[allow(clippy::too_many_arguments)]
fn simulate_batch<'py>(
    py: Python<'py>,
    params: Vec<Bound<'py, PyDict>>,
    controls: Vec<[f64; 3]>,
    starts: Vec<[f64; 4]>,
    model: &str,
    duration: f64,
    steps_per_beat: usize,
    decimate: usize,
    threads: Option<usize>,
) -> R<Vec<Bound<'py, PyDict>>> {
    let m = body_model(model)?;
    if controls.len() != params.len() || starts.len() != params.len() {
        return Err(PyValueError::new_err(format!(
            "give one row of controls and one start per vehicle: {} params, {} controls, {} starts",
            params.len(),
            controls.len(),
            starts.len()
        )));
    }
    let mut vehicles = Vec::with_capacity(params.len());
    for (i, ((p, c), x)) in params.iter().zip(&controls).zip(&starts).enumerate() {
        let plant = Plant::new(self::params(Some(p), None)?, m)
            .map_err(|e| PyValueError::new_err(format!("vehicle {i}: {e}")))?;
        vehicles.push(hawkmoth::integrate::batch::Vehicle { plant, controls: *c, start: *x });
    }
    let settings = SimSettings { duration, steps_per_beat, decimate };
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let runs = interruptible(py, || hawkmoth::integrate::batch::fly(&vehicles, &settings, threads))?;
    runs.iter()
        .zip(&vehicles)
        .map(|(tr, v)| {
            let d = trajectory_dict(py, tr)?;
            d.set_item("fidelity", "periodic")?;
            d.set_item("period", v.plant.period())?;
            Ok(d)
        })
        .collect()
}

fn start_of(s: &str) -> R<Start> {
    parse(s)
}

fn summary_dict<'py>(py: Python<'py>, s: &RunSummary) -> R<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("fidelity", s.fidelity)?;
    d.set_item("followed", s.followed)?;
    d.set_item("criterion", &s.criterion)?;
    let mean = match s.final_mean_deviation {
        Some(m) => {
            let e = PyDict::new(py);
            for (n, v) in StateDeviation::NAMES.iter().zip(m.to_array()) {
                e.set_item(*n, v)?;
            }
            Some(e)
        }
        None => None,
    };
    d.set_item("final_mean_deviation", mean)?;
    let limits = PyList::empty(py);
    for l in &s.limits {
        let e = PyDict::new(py);
        e.set_item("control", l.control)?;
        e.set_item("first", l.first)?;
        e.set_item("duration", l.duration)?;
        limits.append(e)?;
    }
    d.set_item("limits", limits)?;
    d.set_item("diverged", s.diverged.clone())?;
    d.set_item("diverged_time", s.diverged_time)?;
    Ok(d)
}

/// A closed-loop step scenario (Figs. 5.10–5.31), the run the gRPC `RunScenario` makes: commands `u_ref`,
/// `w_ref` (climb and horizontal speed, m/s) and `theta_ref` (rad), deviations from hover, as steps at
/// t = 0, flown on `fidelity` from the exact periodic hover (`trim="periodic"`; "exact" is read too) with `feedback` ("beat-map", "beat-mean", "continuous", "beat-map-amplitude") or about the averaged
/// trim (`"averaged"`, the thesis's continuous servo). With `design_params` the servo is designed on those
/// parameters and flown on `params` (a robustness run: the nominal design on a perturbed vehicle, which
/// starts on its own exact hover orbit; a vehicle without one raises `RuntimeError`). Returns `summary`
/// (followed, the last second's mean deviation, the controls that sat on a limit and when, divergence) and, with `samples=True`, the deviations from trim
/// `time, d_u, d_w, d_theta, d_q, d_phi_0, d_alpha_m, d_alpha_0` as arrays (the CLI's scenario CSV columns,
/// with `d_phi_m` for the amplitude servo), every `decimate`-th step; `fidelity` and the wing beat's `period`
/// (s). `hawkmoth.scenario` gives it as a `TimeResponse` (signals as attributes, `.plot()`, `.to_pandas()`).
#[pyfunction]
#[pyo3(signature = (u_ref=0.0, w_ref=0.0, theta_ref=0.0, model="m1", controller_model=None, fidelity="periodic", trim="periodic", feedback="beat-map", duration=5.0, steps_per_beat=100, decimate=10, q=None, r=None, params=None, wind=None, design_params=None, samples=true, averaging="velocity", gusts=None, turbulence=None))]
#[allow(clippy::too_many_arguments)]
fn scenario<'py>(
    py: Python<'py>,
    u_ref: f64,
    w_ref: f64,
    theta_ref: f64,
    model: &str,
    controller_model: Option<&str>,
    fidelity: &str,
    trim: &str,
    feedback: &str,
    duration: f64,
    steps_per_beat: usize,
    decimate: usize,
    q: Option<Vec<f64>>,
    r: Option<Vec<f64>>,
    params: Option<&Bound<'py, PyDict>>,
    wind: Option<(f64, f64)>,
    design_params: Option<&Bound<'py, PyDict>>,
    samples: bool,
    averaging: &str,
    gusts: Option<Vec<std::collections::HashMap<String, f64>>>,
    turbulence: Option<std::collections::HashMap<String, f64>>,
) -> R<Bound<'py, PyDict>> {
    // Model 3: Model 2's body with its flap driven by the default resonant drive under the inner loop.
    let is_m3 = model.eq_ignore_ascii_case("m3") || model == "3";
    let m = if is_m3 { Model::M2 } else { body_model(model)? };
    let refs = [u_ref, w_ref, theta_ref];
    if let Some((name, value)) = COMMAND_NAMES.into_iter().zip(refs).find(|(_, v)| !v.is_finite()) {
        return Err(err(hawkmoth::Error::BadInput { name, value, expected: "must be finite" }));
    }
    let sp = ClosedLoopSpec {
        model: m,
        params: self::params(params, wind)?,
        controller_model: controller_model.map_or(Ok(m), body_model)?,
        weights: weights(q, r)?,
        fidelity: parse(fidelity)?,
        scenario: Scenario { steps_per_beat, decimate, ..Scenario::step(refs, duration) },
        exact: if start_of(trim)? == Start::Exact { Some(parse::<Feedback>(feedback)?) } else { None },
        model3: is_m3.then_some([
            hawkmoth::model::model3::Actuator::DEFAULT_ROTOR_RATIO,
            hawkmoth::model::model3::Actuator::DEFAULT_QUALITY,
            hawkmoth::control::flap_loop::FlapLoop::DEFAULT_BANDWIDTH_RATIO,
        ]),
        design_params: design_params.map(|d| self::params(Some(d), None)).transpose()?,
        averaging: parse(averaging)?,
        wind: wind_of(gusts, turbulence, duration)?,
    };
    if !(duration.is_finite() && duration > 0.0) {
        return Err(err(hawkmoth::Error::BadSetting {
            name: "duration",
            value: duration,
            expected: "must be finite and > 0",
        }));
    }
    hawkmoth::model::limits::check_steps_per_beat(steps_per_beat).map_err(err)?;
    let (run, op) = interruptible(py, || run_spec(&sp))?;
    let d = PyDict::new(py);
    d.set_item("summary", summary_dict(py, &RunSummary::of(&run, &refs))?)?;
    d.set_item("operating_point", trim_dict(py, &op)?)?;
    if samples {
        let s = &run.samples;
        d.set_item("time", arr1(py, s.iter().map(|x| x.t)))?;
        for (i, n) in StateDeviation::NAMES.iter().enumerate() {
            d.set_item(*n, arr1(py, s.iter().map(|x| x.x[i])))?;
        }
        for (i, n) in CONTROL_DEVIATION_NAMES.iter().enumerate() {
            d.set_item(*n, arr1(py, s.iter().map(|x| x.u[i])))?;
        }
        // The amplitude servo's fourth control, as the CLI's CSV has it.
        if s.iter().any(|x| x.d_phi_m.is_some()) {
            d.set_item("d_phi_m", arr1(py, s.iter().map(|x| x.d_phi_m.unwrap_or(0.0))))?;
        }
    }
    d.set_item("fidelity", run.fidelity.name())?;
    d.set_item("period", sp.params.stroke.period())?;
    Ok(d)
}

/// The exact hover orbit and its Floquet multipliers and exponents (as `hawkmoth floquet`'s exact hover):
/// `controls`, `orbit_start`, beat `mean`, `multipliers` and `exponents` (complex), `q_ripple`.
#[pyfunction]
#[pyo3(signature = (model="m1", steps_per_beat=100, params=None, wind=None))]
fn floquet<'py>(
    py: Python<'py>,
    model: &str,
    steps_per_beat: usize,
    params: Option<&Bound<'py, PyDict>>,
    wind: Option<(f64, f64)>,
) -> R<Bound<'py, PyDict>> {
    let (m, p) = (body_model(model)?, self::params(params, wind)?);
    let h = interruptible(py, || hawkmoth::analysis::beatmap::hover(&Plant::new(p, m)?, steps_per_beat))?;
    let d = PyDict::new(py);
    d.set_item("controls", arr1(py, h.controls))?;
    d.set_item("orbit_start", arr1(py, h.map.start))?;
    d.set_item("mean", arr1(py, h.map.mean))?;
    let mu: Vec<Pole> = h.map.multipliers().map_err(err)?.iter().map(|&(re, im)| Pole::new(re, im)).collect();
    d.set_item("multipliers", poles(py, &mu))?;
    d.set_item("exponents", poles(py, &h.map.exponents().map_err(err)?))?;
    d.set_item("q_ripple", h.q_ripple)?;
    Ok(d)
}

/// The extension module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(parameters, m)?)?;
    m.add_function(wrap_pyfunction!(trim, m)?)?;
    m.add_function(wrap_pyfunction!(linearize, m)?)?;
    m.add_function(wrap_pyfunction!(design_lqr, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(scenario, m)?)?;
    m.add_function(wrap_pyfunction!(floquet, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
