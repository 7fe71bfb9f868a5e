//! Equilibrium of the averaged model (Tables 4.1, 4.3), at hover and in forward flight.
//!
//! Hover trim is not unique: `ω`, `β`, `φ_m` are held at the stroke's values and the
//! three averaged equilibrium equations (`u̇ = ẇ = q̇ = 0`, i.e. `X = M g`, `Z = 0`, `M = 0` at hover)
//! are solved for the controls `(φ₀, α_m, α₀)` by Newton's method with a finite-difference Jacobian and
//! a backtracking line search. Forward flight at speed `V` keeps the body vertical (`θ = 90°`) and
//! translates it horizontally, so `w = V` (`z_b` is the inertial forward axis at `θ = 90°`).

use crate::analysis::averaging::Averaged;
use crate::error::{Error, Result};
use crate::model::dynamics::{validate_state, State};
use crate::model::limits::MAX_TRIM_SPEED;
use crate::model::params::{validate_controls, Controls};
use serde::{Deserialize, Serialize};

/// A trimmed operating point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Trim {
    /// Equilibrium state `[u, w, θ, q]`.
    pub state: State,
    /// Trim controls `[φ₀, α_m, α₀]` (rad).
    pub controls: Controls,
    /// Euclidean norm of `[u̇, ẇ, q̇]` of the averaged field at the trim.
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Residual tolerance on `‖[u̇, ẇ, q̇]‖` (m/s², rad/s²) for first-order averaging.
pub const TOLERANCE: f64 = 1e-9;
/// Tolerance for second-order averaging, whose field carries finite-difference Jacobians (noise ~1e-9).
pub const TOLERANCE_SECOND: f64 = 1e-7;
const MAX_ITERATIONS: usize = 50;

/// Checks a requested trim speed: finite, `|speed| ≤` [`MAX_TRIM_SPEED`].
pub fn check_speed(speed: f64) -> Result<f64> {
    if speed.is_finite() && speed.abs() <= MAX_TRIM_SPEED {
        Ok(speed)
    } else {
        Err(Error::BadSetting { name: "speed", value: speed, expected: "must be finite with |speed| <= 10 m/s" })
    }
}

/// The state at hover, or at forward speed `speed` (m/s) with the body vertical.
pub fn operating_state(speed: f64) -> Result<State> {
    let x = [0.0, speed, std::f64::consts::FRAC_PI_2, 0.0];
    validate_state(&x)?;
    Ok(x)
}

/// Which three quantities the trim solves for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Unknowns {
    /// The controls `(φ₀, α_m, α₀)`, with the body vertical (`θ = 90°`) — Tables 4.1, 4.3.
    Controls,
    /// `(θ, φ₀, α_m)` with `α₀` held at its starting value: in forward flight the body tilts and the
    /// stroke tilts with it, which reaches speeds the vertical body cannot (docs/model.md).
    PitchAndStroke,
}

fn residual(avg: &Averaged, x: &State, c: &Controls) -> [f64; 3] {
    let f = avg.rhs(x, c);
    [f[0], f[1], f[3]]
}

fn norm3(r: &[f64; 3]) -> f64 {
    (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt()
}

struct Problem<'a> {
    avg: &'a Averaged,
    unknowns: Unknowns,
    speed: f64,
    fixed: State,
    held: Controls,
}

impl Problem<'_> {
    fn split(&self, z: &[f64; 3]) -> (State, Controls) {
        match self.unknowns {
            Unknowns::Controls => (self.fixed, *z),
            Unknowns::PitchAndStroke => {
                let (st, ct) = z[0].sin_cos();
                ([ct * self.speed, st * self.speed, z[0], 0.0], [z[1], z[2], self.held[2]])
            }
        }
    }

    fn join(&self, x: &State, c: &Controls) -> [f64; 3] {
        match self.unknowns {
            Unknowns::Controls => *c,
            Unknowns::PitchAndStroke => [x[2], c[0], c[1]],
        }
    }

    fn residual(&self, z: &[f64; 3]) -> Option<[f64; 3]> {
        let (x, c) = self.split(z);
        validate_controls(&c).ok()?;
        // Keep a tilted body within ±85° of vertical.
        if self.unknowns == Unknowns::PitchAndStroke && (x[2] - std::f64::consts::FRAC_PI_2).abs() > 1.48 {
            return None;
        }
        Some(residual(self.avg, &x, &c))
    }
}

/// Newton from the given starting controls, with the state held at `x` (any state, e.g. a climb).
pub fn trim_from(avg: &Averaged, x: &State, start: Controls) -> Result<Trim> {
    validate_state(x)?;
    validate_controls(&start)?;
    let pb = Problem { avg, unknowns: Unknowns::Controls, speed: 0.0, fixed: *x, held: start };
    solve(&pb, x, &start)
}

fn solve(pb: &Problem<'_>, x0: &State, c0: &Controls) -> Result<Trim> {
    let tol = match pb.avg.order() {
        crate::analysis::averaging::Order::First => TOLERANCE,
        crate::analysis::averaging::Order::Second => TOLERANCE_SECOND,
    };
    let mut z = pb.join(x0, c0);
    let mut r = pb.residual(&z).ok_or(Error::Numerical("trim start outside the stroke's domain"))?;
    let mut norm = norm3(&r);
    for it in 0..MAX_ITERATIONS {
        // The second-order field's quadrature never steps a stepper: poll here, once per iteration.
        crate::cancel::check()?;
        if norm < tol {
            let (x, c) = pb.split(&z);
            return Ok(Trim { state: x, controls: c, residual: norm, iterations: it });
        }
        let not_converged = Error::TrimNotConverged { iterations: it + 1, residual: norm };
        let residual = |v: &[f64]| {
            pb.residual(&std::array::from_fn(|i| v[i])).map(|r| r.to_vec()).ok_or_else(|| not_converged.clone())
        };
        let d = crate::analysis::numeric::central_jacobian(residual, &z, |_, _| 1e-6)?;
        let jac = nalgebra::Matrix3::from_fn(|i, m| d[(i, m)]);
        let step = jac
            .lu()
            .solve(&nalgebra::Vector3::new(-r[0], -r[1], -r[2]))
            .ok_or(Error::Numerical("singular trim Jacobian"))?;
        let mut lambda = 1.0;
        loop {
            let trial: [f64; 3] = std::array::from_fn(|i| z[i] + lambda * step[i]);
            if let Some(rt) = pb.residual(&trial) {
                let nt = norm3(&rt);
                if nt < norm {
                    z = trial;
                    r = rt;
                    norm = nt;
                    break;
                }
            }
            lambda *= 0.5;
            if lambda < 1e-4 {
                return Err(Error::TrimNotConverged { iterations: it + 1, residual: norm });
            }
        }
    }
    if norm < tol {
        let (x, c) = pb.split(&z);
        return Ok(Trim { state: x, controls: c, residual: norm, iterations: MAX_ITERATIONS });
    }
    Err(Error::TrimNotConverged { iterations: MAX_ITERATIONS, residual: norm })
}

/// Hover (`speed = 0`) or horizontal forward-flight trim, solving for `unknowns`. Forward flight is
/// reached by continuation in speed (steps of at most 0.25 m/s from hover), each trim starting from
/// the previous one. Second order in the stroboscopic gauge with the body vertical ends with the
/// consistent equilibrium ([`stroboscopic_trim`]).
pub fn trim_with(avg: &Averaged, speed: f64, unknowns: Unknowns) -> Result<Trim> {
    operating_state(speed)?;
    let steps = (speed.abs() / 0.25).ceil().max(1.0) as usize;
    let start = avg.plant().params().stroke.controls();
    validate_controls(&start)?;
    let mut xk = operating_state(0.0)?;
    let mut ck = start;
    let mut last = None;
    for k in 1..=steps {
        let v = speed * k as f64 / steps as f64;
        let pb = Problem { avg, unknowns, speed: v, fixed: operating_state(v)?, held: start };
        let guess_x = match unknowns {
            Unknowns::Controls => pb.fixed,
            Unknowns::PitchAndStroke => xk,
        };
        let t = solve(&pb, &guess_x, &ck)?;
        xk = t.state;
        ck = t.controls;
        last = Some(t);
    }
    let t = last.ok_or(Error::Numerical("no continuation step"))?;
    let stroboscopic = avg.order() == crate::analysis::averaging::Order::Second
        && avg.gauge() == crate::analysis::averaging::Gauge::Stroboscopic;
    if stroboscopic && unknowns == Unknowns::Controls {
        return stroboscopic_trim(avg, &t);
    }
    Ok(t)
}

/// Hover (`speed = 0`) or forward-flight trim with the body vertical ([`Unknowns::Controls`]).
pub fn trim(avg: &Averaged, speed: f64) -> Result<Trim> {
    trim_with(avg, speed, Unknowns::Controls)
}

/// The equilibrium of second-order averaging in the stroboscopic gauge whose periodic solution has the
/// beat mean of `start`'s state: the averaged state `y` is the state at mid-downstroke, not the beat
/// mean, so it is free, and all four rows of the averaged field vanish, `g₁(y, c) + g₂(y, c) = 0`, while
/// `y + mean_t u₁(y, t)` ([`Averaged::beat_mean`]) has the target's `u, w, θ`: seven equations in `y`
/// and the three controls, by Newton's method from `start` (the controls solving `u̇ = ẇ = q̇ = 0` with
/// the state held at the target, where the `θ̇` row is not zero). The trim's state is `y`.
pub fn stroboscopic_trim(avg: &Averaged, start: &Trim) -> Result<Trim> {
    let target = start.state;
    let residual = |v: &[f64]| -> Result<Vec<f64>> {
        let y: State = std::array::from_fn(|i| v[i]);
        let c: Controls = std::array::from_fn(|i| v[4 + i]);
        validate_state(&y)?;
        validate_controls(&c)?;
        let (g, m) = (avg.rhs(&y, &c), avg.beat_mean(&y, &c));
        let mut r = g.to_vec();
        r.extend((0..3).map(|i| m[i] - target[i]));
        Ok(r)
    };
    let newton = crate::analysis::shooting::Newton {
        max_iterations: MAX_ITERATIONS,
        tolerance: TOLERANCE_SECOND,
        accept: TOLERANCE_SECOND,
        chord: false,
        jacobian_at_solution: false,
        singular: "singular stroboscopic trim Jacobian",
        not_converged: "the stroboscopic second-order trim did not converge",
    };
    let jacobian = |v: &[f64]| crate::analysis::numeric::central_jacobian(residual, v, |_, _| 1e-6);
    let mut z = start.state.to_vec();
    z.extend_from_slice(&start.controls);
    let sol =
        crate::analysis::shooting::newton(&residual, &jacobian, crate::analysis::shooting::Root::Zero, z, &newton)?;
    Ok(Trim {
        state: std::array::from_fn(|i| sol.z[i]),
        controls: std::array::from_fn(|i| sol.z[4 + i]),
        residual: sol.residual,
        iterations: sol.iterations,
    })
}
