//! The steady flight envelope on exact periodic orbits (beyond the thesis): the fastest beat-mean climb,
//! descent and horizontal speed for which a periodic orbit with the body upright exists, found by
//! continuation from hover on [`crate::analysis::beatmap::exact_trim`] and bisection at the edge.
//!
//! At the climb edge `α_m` sits at the lift peak of the quasi-steady model: beyond it more `α_m` gives
//! less lift. A controller that commands more `α_m` than this loses lift exactly when it asks for more, so
//! the hover controllers clamp `α_m` there ([`crate::flight::hover::HoverController::limits`]).

use crate::analysis::beatmap::{exact_trim, orbit_mean, ExactHover};
use crate::error::{Error, Result};
use crate::model::dynamics::Plant;
use serde::Serialize;

/// One edge of the envelope.
#[derive(Debug, Clone, Serialize)]
pub struct Edge {
    /// The largest beat-mean speed (m/s) along the edge's direction with a periodic orbit (to
    /// [`RESOLUTION`]).
    pub speed: f64,
    /// Controls `[φ₀, α_m, α₀]` (deg) of the last orbit found.
    pub controls_deg: [f64; 3],
    /// Why the next speed has no orbit (the solver's message), or that the search stopped at
    /// [`SEARCH_LIMIT`].
    pub limit: String,
}

/// The envelope of one vehicle.
#[derive(Debug, Clone, Serialize)]
pub struct Envelope {
    /// Mass of one wing (kg).
    pub wing_mass: f64,
    /// Fastest climb (`ū > 0`, `x_b` up at hover).
    pub climb: Edge,
    /// Fastest descent, as a positive speed.
    pub descent: Edge,
    /// Fastest level horizontal flight (`w̄ > 0`), body upright.
    pub horizontal: Edge,
}

/// Speed resolution of the edges (m/s).
pub const RESOLUTION: f64 = 2e-3;
/// Largest speed the edge search tries (m/s): a search bound, not a limit of the model.
pub const SEARCH_LIMIT: f64 = 3.0;

/// The edge along beat-mean `u` (`axis = 0`) or `w` (`axis = 1`), in the direction of `sign`.
pub fn edge(plant: &Plant, hover: &ExactHover, axis: usize, sign: f64) -> Result<Edge> {
    if axis > 1 || sign.abs() != 1.0 {
        return Err(Error::BadSetting { name: "axis", value: axis as f64, expected: "axis 0 (u) or 1 (w), sign ±1" });
    }
    let n = hover.map.steps_per_beat;
    let theta = hover.map.mean[2];
    let at = |v: f64, from: &ExactHover| {
        let mut target = [0.0, 0.0, theta];
        target[axis] = sign * v;
        exact_trim(plant, &from.controls, &from.map.start, target, n)
    };
    let (mut ok_v, mut ok) = (0.0, hover.clone());
    let mut dv = 0.05;
    let mut failure: Option<Error> = None;
    while ok_v < SEARCH_LIMIT {
        let v = (ok_v + dv).min(SEARCH_LIMIT);
        match at(v, &ok) {
            Ok(h) => {
                (ok_v, ok) = (v, h);
                dv = (2.0 * dv).min(0.4);
            }
            Err(e) => {
                failure = Some(e);
                let mut bad = v;
                while bad - ok_v > RESOLUTION {
                    let mid = 0.5 * (ok_v + bad);
                    match at(mid, &ok) {
                        Ok(h) => (ok_v, ok) = (mid, h),
                        Err(e) => {
                            bad = mid;
                            failure = Some(e);
                        }
                    }
                }
                break;
            }
        }
    }
    Ok(Edge {
        speed: ok_v,
        controls_deg: ok.controls.map(f64::to_degrees),
        limit: failure.map_or_else(|| format!("search stopped at {SEARCH_LIMIT} m/s"), |e| e.to_string()),
    })
}

/// The climb, descent and horizontal edges of `plant` from its exact hover.
pub fn envelope(plant: &Plant, hover: &ExactHover) -> Result<Envelope> {
    Ok(Envelope {
        wing_mass: plant.params().vehicle.wing_mass,
        climb: edge(plant, hover, 0, 1.0)?,
        descent: edge(plant, hover, 0, -1.0)?,
        horizontal: edge(plant, hover, 1, 1.0)?,
    })
}

/// The lift peak: the pitch amplitude `α_m` that maximises the beat-mean climb speed of the periodic
/// orbit at symmetric strokes (`φ₀ = α₀ = 0`, which keep `w̄ = 0` and the body upright by symmetry), and
/// that speed. Continuation from the hover `α_m*` in 1° steps, then safeguarded parabolic steps, to 0.001°.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct LiftPeak {
    /// `α_m` at the peak (rad).
    pub alpha_m: f64,
    /// Beat-mean climb speed of the orbit there (m/s): the fastest steady climb.
    pub climb_speed: f64,
}

/// See [`LiftPeak`].
pub fn lift_peak(plant: &Plant, hover: &ExactHover) -> Result<LiftPeak> {
    let n = hover.map.steps_per_beat;
    let mut guess = hover.map.start;
    let mut climb = |a: f64| -> Result<f64> {
        let c = [0.0, a, 0.0];
        let (start, mean) = orbit_mean(plant, &c, &guess, n)?;
        guess = start;
        Ok(mean[0])
    };
    // Continuation upward in 1° steps (each orbit warm-starts the next) until the climb speed falls,
    // then parabolic steps inside the last two steps.
    let step = 1f64.to_radians();
    let mut a0 = hover.controls[1];
    let mut last = [(f64::NAN, f64::NEG_INFINITY), (f64::NAN, f64::NEG_INFINITY), (a0, climb(a0)?)];
    while last[2].1 > last[1].1 {
        if a0 + step > 85f64.to_radians() {
            return Err(Error::Numerical("no lift peak below alpha_m = 85 deg"));
        }
        a0 += step;
        last = [last[1], last[2], (a0, climb(a0)?)];
    }
    if last[0].0.is_nan() {
        // The climb falls at the first step: the peak lies within a step of the hover, below it or above.
        let below = last[1].0 - step;
        last[0] = (below, climb(below)?);
    }
    let (alpha_m, climb_speed) = parabolic_peak(last, 0.001f64.to_radians(), &mut climb)?;
    Ok(LiftPeak { alpha_m, climb_speed })
}

/// The maximum of `f` bracketed by `[(a, f(a)), (b, f(b)), (c, f(c))]` (`a < b < c`, `f(b)` at least both
/// ends), by safeguarded parabolic steps (a golden-section step when the parabola's vertex falls outside
/// the bracket or too close to its best point), until a step moves the best point by less than `tol`.
/// Returns the best point and its value. `f` is smooth near its peak, so two or three parabolic steps
/// usually do what golden section does in a dozen.
fn parabolic_peak(mut p: [(f64, f64); 3], tol: f64, f: &mut dyn FnMut(f64) -> Result<f64>) -> Result<(f64, f64)> {
    let g = 0.5 * (3.0 - 5f64.sqrt());
    for _ in 0..60 {
        let [(a, fa), (b, fb), (c, fc)] = p;
        let (d1, d2) = ((b - a) * (fb - fc), (b - c) * (fb - fa));
        let den = 2.0 * (d1 - d2);
        let vertex = if den != 0.0 { b - ((b - a) * d1 - (b - c) * d2) / den } else { f64::NAN };
        // Keep the trial strictly inside the bracket and at least a tolerance away from the best point.
        let x = if vertex.is_finite() && vertex > a + tol && vertex < c - tol && (vertex - b).abs() >= 0.5 * tol {
            vertex
        } else if c - b > b - a {
            b + g * (c - b)
        } else {
            b - g * (b - a)
        };
        let fx = f(x)?;
        let moved = (x - b).abs();
        p = match (fx > fb, x < b) {
            (true, true) => [(a, fa), (x, fx), (b, fb)],
            (true, false) => [(b, fb), (x, fx), (c, fc)],
            (false, true) => [(x, fx), (b, fb), (c, fc)],
            (false, false) => [(a, fa), (b, fb), (x, fx)],
        };
        if moved < tol || p[2].0 - p[0].0 < 2.0 * tol {
            return Ok(p[1]);
        }
    }
    Err(Error::Numerical("the lift-peak search did not settle"))
}
