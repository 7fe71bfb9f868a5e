//! The gust study: each feedback kind about Model 2's exact hover (designed in still air) flown through a
//! `1 − cos` gust on each axis, the largest such gust it holds, and the largest steady wind it holds in each
//! direction.
//!
//! The response is read once per beat at mid-downstroke (the closed loop's stroboscopic samples), so the
//! wing-beat ripple drops out; deviations are from the calm orbit's sample. A gust is held when the run
//! neither diverges nor ends with a control on its limit and its final second's beat mean is back within the
//! scenario's tolerance of hover.
//!
//! A steady wind is held the same way, from the vehicle's own exact hover orbit in that wind (where a
//! robustness run starts: the controller's still-air commands are wrong there, and its integrators must
//! find the trim in the wind); a wind in which no hover orbit exists (beyond the flight envelope: the trim
//! in a wind is the forward-flight or climb trim) is not held.

use crate::error::Result;
use crate::flight::fidelity::Fidelity;
use crate::flight::hover::Feedback;
use crate::flight::scenario::Scenario;
use crate::flight::summary::RunSummary;
use crate::model::dynamics::Model;
use crate::model::params::{Params, CONTROL_NAMES};
use crate::model::wind::{Axis, Gust, WindSpec};
use crate::vehicle::spec::{run_spec, ClosedLoopSpec};
use serde::Serialize;

/// When the study's gust starts (s) and how long it blows (s); each run lasts [`RUN_SECONDS`].
pub const GUST_START: f64 = 1.0;
/// See [`GUST_START`]: about 15 beats, slow against the beat, fast against the hover modes.
pub const GUST_DURATION: f64 = 0.5;
/// Length of each run (s).
pub const RUN_SECONDS: f64 = 5.0;
/// Recovered: the stroboscopic deviations stay within 0.01 m/s and 0.5° from then on.
pub const RECOVERY_BAND: [f64; 3] = [0.01, 0.01, 0.5 * std::f64::consts::PI / 180.0];

/// One feedback kind through one gust.
#[derive(Debug, Clone, Serialize)]
pub struct GustResponse {
    /// The feedback flown.
    pub feedback: Feedback,
    /// The gust's axis.
    pub axis: Axis,
    /// Its peak speed (m/s).
    pub amplitude: f64,
    /// Largest stroboscopic deviation of `u`, `w` (m/s) and `θ` (rad) from the calm orbit.
    pub peak_deviation: [f64; 3],
    /// Time after the gust's end from which the deviations stay within [`RECOVERY_BAND`] (s); `None`: not
    /// within the run.
    pub recovery_time: Option<f64>,
    /// The stroke controls that sat on a limit at some point (`phi_0`, `alpha_m`, `alpha_0`).
    pub saturated: Vec<&'static str>,
    /// Whether the gust is held (see the module).
    pub held: bool,
    /// Why the run stopped early, if it did.
    pub diverged: Option<String>,
    /// Stroboscopic samples `(t, [δu, δw, δθ])`, once per beat, for plots.
    pub samples: Vec<(f64, [f64; 3])>,
}

/// The study.
#[derive(Debug, Clone, Serialize)]
pub struct GustStudy {
    /// The gust every response flies (m/s), on each axis.
    pub amplitude: f64,
    /// Its start and duration (s).
    pub start: f64,
    /// See `start`.
    pub duration: f64,
    /// Per feedback kind and axis.
    pub responses: Vec<GustResponse>,
    /// Per feedback kind and axis, the largest gusts it takes.
    pub largest: Vec<GustLimit>,
    /// Per feedback kind and direction, the largest steady wind it holds.
    pub steady: Vec<SteadyLimit>,
}

/// The largest steady wind one feedback kind holds in one direction (m/s, to 0.01 within
/// 0…[`MAX_STEADY`]; `None`: not even still air).
#[derive(Debug, Clone, Serialize)]
pub struct SteadyLimit {
    /// The feedback flown.
    pub feedback: Feedback,
    /// The wind's axis.
    pub axis: Axis,
    /// `+1`: along the axis (`+w` at hover, or up), `−1`: against it.
    pub sign: f64,
    /// The largest speed held.
    pub held: Option<f64>,
}

/// The top of the steady-wind searches (m/s): four times the hawkmoth's forward-flight envelope.
pub const MAX_STEADY: f64 = 2.0;

/// The largest gusts one feedback kind takes on one axis (m/s, to 0.01 within 0…[`MAX_AMPLITUDE`]; the top
/// means at least that; `None`: not even a calm run).
#[derive(Debug, Clone, Serialize)]
pub struct GustLimit {
    /// The feedback flown.
    pub feedback: Feedback,
    /// The gust's axis.
    pub axis: Axis,
    /// The largest gust held (recovered by the run's end, see the module).
    pub held: Option<f64>,
    /// The largest gust held with no control reaching a limit at any time.
    pub unsaturated: Option<f64>,
}

/// The top of the amplitude searches (m/s).
pub const MAX_AMPLITUDE: f64 = 10.0;

fn spec(params: Params, feedback: Feedback, gust: Option<Gust>) -> Result<ClosedLoopSpec> {
    let steps = 100;
    let wind = match gust {
        Some(g) => {
            Some(std::sync::Arc::new(WindSpec { gusts: vec![g], ..WindSpec::still() }.build(RUN_SECONDS + 1.0)?))
        }
        None => None,
    };
    Ok(ClosedLoopSpec {
        model: Model::M2,
        params,
        controller_model: Model::M2,
        weights: Default::default(),
        fidelity: Fidelity::Periodic,
        scenario: Scenario { steps_per_beat: steps, decimate: steps, ..Scenario::step([0.0; 3], RUN_SECONDS) },
        exact: Some(feedback),
        model3: None,
        design_params: None,
        averaging: Default::default(),
        wind,
    })
}

/// `feedback` through `gust`, against the calm run's samples `calm`.
fn respond(params: Params, feedback: Feedback, gust: Gust, calm: &[[f64; 4]]) -> Result<GustResponse> {
    let (run, _) = run_spec(&spec(params, feedback, Some(gust))?)?;
    let summary = RunSummary::of(&run, &[0.0; 3]);
    let base = calm.first().copied().unwrap_or([0.0; 4]);
    let samples: Vec<(f64, [f64; 3])> =
        run.samples.iter().map(|s| (s.t, std::array::from_fn(|i| s.x[i] - base[i]))).collect();
    let peak = std::array::from_fn(|i| samples.iter().map(|s| s.1[i].abs()).fold(0.0, f64::max));
    let end = gust.start + gust.duration;
    let outside = |d: &[f64; 3]| (0..3).any(|i| d[i].abs() > RECOVERY_BAND[i]);
    let last_out = samples.iter().rev().find(|s| outside(&s.1)).map(|s| s.0);
    let recovery_time = match (run.diverged.is_some(), last_out) {
        (true, _) => None,
        (false, None) => Some(0.0),
        (false, Some(t)) if t < run.samples.last().map_or(0.0, |s| s.t) => Some((t - end).max(0.0)),
        _ => None,
    };
    let saturated =
        CONTROL_NAMES.iter().zip(&run.saturation).filter(|(_, s)| s.first.is_some()).map(|(n, _)| *n).collect();
    Ok(GustResponse {
        feedback,
        axis: gust.axis,
        amplitude: gust.amplitude,
        peak_deviation: peak,
        recovery_time,
        saturated,
        held: summary.followed,
        diverged: summary.diverged.clone(),
        samples,
    })
}

/// Whether `feedback` holds a gust of `amplitude` on `axis`, and whether without a control on a limit.
fn holds(params: Params, feedback: Feedback, axis: Axis, amplitude: f64) -> Result<(bool, bool)> {
    let g = Gust { axis, amplitude, start: GUST_START, duration: GUST_DURATION };
    let (run, _) = run_spec(&spec(params, feedback, Some(g))?)?;
    let held = RunSummary::of(&run, &[0.0; 3]).followed;
    Ok((held, held && run.saturation.iter().all(|s| s.first.is_none())))
}

/// Whether `feedback` holds hover in a steady wind of `speed` (m/s, signed) on `axis`.
fn holds_steady(params: Params, feedback: Feedback, axis: Axis, speed: f64) -> Result<bool> {
    let mut p = params;
    let name = match axis {
        Axis::Horizontal => "wind_horizontal",
        Axis::Vertical => "wind_vertical",
    };
    p.set(name, speed)?;
    match run_spec(&spec(p, feedback, None)?) {
        Ok((run, _)) => Ok(RunSummary::of(&run, &[0.0; 3]).followed),
        // No hover orbit in this wind: beyond the envelope, nothing holds it.
        Err(e) if e.kind() == crate::ErrorKind::NoSolution => Ok(false),
        Err(e) => Err(e),
    }
}

/// The largest value in `0..=top` for which `ok` holds, by bisection to 0.01 m/s (`ok` assumed monotone).
fn largest_of(top: f64, ok: &mut dyn FnMut(f64) -> Result<bool>) -> Result<Option<f64>> {
    if !ok(0.0)? {
        return Ok(None);
    }
    if ok(top)? {
        return Ok(Some(top));
    }
    let (mut lo, mut hi) = (0.0, top);
    while hi - lo > 0.01 {
        let mid = 0.5 * (lo + hi);
        if ok(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Some(lo))
}

/// The study for gusts of `amplitude` (m/s) on each axis, with the largest amplitude each kind holds.
pub fn gust_study(params: Params, amplitude: f64, progress: &mut dyn FnMut(&str)) -> Result<GustStudy> {
    let mut responses = Vec::new();
    let mut limits = Vec::new();
    let mut steady = Vec::new();
    for fb in Feedback::ALL {
        let (calm, _) = run_spec(&spec(params, fb, None)?)?;
        let calm: Vec<[f64; 4]> = calm.samples.iter().map(|s| s.x).collect();
        for axis in [Axis::Horizontal, Axis::Vertical] {
            progress(&format!("{} through a {} gust", fb.name(), axis_name(axis)));
            let g = Gust { axis, amplitude, start: GUST_START, duration: GUST_DURATION };
            responses.push(respond(params, fb, g, &calm)?);
            let held = largest_of(MAX_AMPLITUDE, &mut |a| holds(params, fb, axis, a).map(|h| h.0))?;
            let unsaturated = largest_of(MAX_AMPLITUDE, &mut |a| holds(params, fb, axis, a).map(|h| h.1))?;
            limits.push(GustLimit { feedback: fb, axis, held, unsaturated });
            for sign in [1.0, -1.0] {
                progress(&format!("{} in a steady {} wind", fb.name(), axis_name(axis)));
                let held = largest_of(MAX_STEADY, &mut |v| holds_steady(params, fb, axis, sign * v))?;
                steady.push(SteadyLimit { feedback: fb, axis, sign, held });
            }
        }
    }
    Ok(GustStudy { amplitude, start: GUST_START, duration: GUST_DURATION, responses, largest: limits, steady })
}

/// `"horizontal"` or `"vertical"`.
pub fn axis_name(a: Axis) -> &'static str {
    match a {
        Axis::Horizontal => "horizontal",
        Axis::Vertical => "vertical",
    }
}
