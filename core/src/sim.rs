//! Integrators and open-loop simulations of the three fidelities.
//!
//! - [`rk4_step`]: classical fixed-step Runge–Kutta. Simulations of the time-periodic model use a whole
//!   number of steps per wing beat, so step boundaries fall on the same wing phases in every beat.
//! - [`dopri5`]: adaptive Dormand–Prince 5(4) with error control, used to check RK4.
//!
//! A simulation whose state turns non-finite or leaves [`LIMITS`] stops with [`Error::Diverged`],
//! carrying the time and state; it never returns NaN samples.

use crate::averaging::Averaged;
use crate::dynamics::{validate_state, Plant, State};
use crate::error::{Error, Result};
use crate::linearize::StateSpace;
use crate::params::Controls;
use crate::trim::Trim;
use serde::{Deserialize, Serialize};

/// One classical RK4 step of `ẋ = f(t, x)`.
#[inline]
pub fn rk4_step<const N: usize>(f: &impl Fn(f64, &[f64; N]) -> [f64; N], t: f64, x: &[f64; N], h: f64) -> [f64; N] {
    let k1 = f(t, x);
    let x2: [f64; N] = std::array::from_fn(|i| x[i] + 0.5 * h * k1[i]);
    let k2 = f(t + 0.5 * h, &x2);
    let x3: [f64; N] = std::array::from_fn(|i| x[i] + 0.5 * h * k2[i]);
    let k3 = f(t + 0.5 * h, &x3);
    let x4: [f64; N] = std::array::from_fn(|i| x[i] + h * k3[i]);
    let k4 = f(t + h, &x4);
    std::array::from_fn(|i| x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// Tolerances and limits of the adaptive integrator.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step (s).
    pub max_step: f64,
    /// Most steps before giving up.
    pub max_steps: usize,
}

/// Adaptive Dormand–Prince 5(4) from `t0` to `t1`; returns the state at `t1` and the steps taken.
pub fn dopri5<const N: usize>(
    f: &impl Fn(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    x0: &[f64; N],
    t1: f64,
    tol: Tolerance,
) -> Result<([f64; N], usize)> {
    const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ];
    const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
    const B4: [f64; 7] =
        [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];
    let mut t = t0;
    let mut x = *x0;
    let mut h = (tol.max_step).min((t1 - t0).abs()).max(1e-12);
    let mut steps = 0;
    let mut k = [[0.0; N]; 7];
    while t < t1 {
        if steps >= tol.max_steps {
            return Err(Error::BadSetting {
                name: "max_steps",
                value: steps as f64,
                expected: "dopri5 needed more steps",
            });
        }
        h = h.min(t1 - t);
        k[0] = f(t, &x);
        for s in 1..7 {
            let xs: [f64; N] = std::array::from_fn(|i| x[i] + h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>());
            k[s] = f(t + C[s] * h, &xs);
        }
        let x5: [f64; N] = std::array::from_fn(|i| x[i] + h * (0..7).map(|j| B5[j] * k[j][i]).sum::<f64>());
        let err = (0..N)
            .map(|i| {
                let e = h * (0..7).map(|j| (B5[j] - B4[j]) * k[j][i]).sum::<f64>();
                let sc = tol.atol + tol.rtol * x[i].abs().max(x5[i].abs());
                (e / sc).powi(2)
            })
            .sum::<f64>()
            / N as f64;
        let err = err.sqrt();
        if !err.is_finite() {
            return Err(Error::Diverged { time: t, state: x.to_vec() });
        }
        if err <= 1.0 {
            t += h;
            x = x5;
            steps += 1;
        }
        let factor = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
        h = (h * factor).min(tol.max_step);
    }
    Ok((x, steps))
}

/// Which model a simulation integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fidelity {
    /// The time-periodic nonlinear model (Model 1 or 2).
    Periodic,
    /// The first-order averaged nonlinear model.
    Averaged,
    /// The linearised averaged model about the trim.
    Linear,
}

impl Fidelity {
    /// `"periodic"`, `"averaged"` or `"linear"`.
    pub fn name(self) -> &'static str {
        match self {
            Fidelity::Periodic => "periodic",
            Fidelity::Averaged => "averaged",
            Fidelity::Linear => "linear",
        }
    }
}

impl std::str::FromStr for Fidelity {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "periodic" => Ok(Fidelity::Periodic),
            "averaged" => Ok(Fidelity::Averaged),
            "linear" => Ok(Fidelity::Linear),
            _ => Err(Error::UnknownName {
                kind: "fidelity",
                got: crate::error::echo(s),
                expected: "periodic, averaged, linear".into(),
            }),
        }
    }
}

/// Bounds outside which the quasi-steady model means nothing; a state beyond them is a divergence.
pub const LIMITS: State = [50.0, 50.0, 1e3, 1e4];
/// The RK4 steps per wing beat any run, session or FMU accepts.
pub const STEPS_PER_BEAT: std::ops::RangeInclusive<usize> = 4..=100_000;

/// Checks a steps-per-beat setting against [`STEPS_PER_BEAT`].
pub fn check_steps_per_beat(n: usize) -> Result<usize> {
    if STEPS_PER_BEAT.contains(&n) {
        Ok(n)
    } else {
        Err(Error::BadSetting { name: "steps_per_beat", value: n as f64, expected: "must be in 4..=100000" })
    }
}

/// Most integration steps one simulation may take.
pub const MAX_STEPS: usize = 50_000_000;

/// Settings of a fixed-step simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSettings {
    /// Simulated time (s).
    pub duration: f64,
    /// RK4 steps per wing beat.
    pub steps_per_beat: usize,
    /// Keep every `decimate`-th step in the output (≥ 1).
    pub decimate: usize,
}

impl SimSettings {
    /// Checks duration and step counts, and the total step budget.
    pub fn validate(&self, period: f64) -> Result<usize> {
        if !(self.duration.is_finite() && self.duration > 0.0) {
            return Err(Error::BadSetting {
                name: "duration",
                value: self.duration,
                expected: "must be finite and > 0",
            });
        }
        check_steps_per_beat(self.steps_per_beat)?;
        if self.decimate == 0 {
            return Err(Error::BadSetting { name: "decimate", value: 0.0, expected: "must be >= 1" });
        }
        let steps = (self.duration / period * self.steps_per_beat as f64).round();
        if steps > MAX_STEPS as f64 {
            return Err(Error::BadSetting {
                name: "duration",
                value: self.duration,
                expected: "too many steps (limit 5e7)",
            });
        }
        Ok((steps as usize).max(1))
    }
}

/// One output sample: time and full state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// `[u, w, θ, q]` (absolute, not deviations).
    pub x: State,
}

/// The result of a simulation: the samples, and the divergence if it stopped early.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Samples up to the end or to the last finite state before divergence.
    pub samples: Vec<Sample>,
    /// `Some` if the run left [`LIMITS`]; the samples stop before it.
    pub diverged: Option<Error>,
}

/// Fixed-step RK4 of any field `ẋ = f(t, x)`, sampled every `decimate` steps; `h = T / steps_per_beat`.
pub fn integrate(f: impl Fn(f64, &State) -> State, x0: &State, period: f64, s: &SimSettings) -> Result<Trajectory> {
    validate_state(x0)?;
    let mut samples = Vec::with_capacity(s.validate(period)? / s.decimate + 2);
    let diverged = integrate_sampled(f, x0, period, s, |t, x| samples.push(Sample { t, x: *x }))?;
    Ok(Trajectory { samples, diverged })
}

/// [`integrate`] for a state of any size, handing each kept sample (the start, every `decimate`-th step
/// and the last) to `keep`; returns the divergence if the run stopped early (its samples stop before it).
pub fn integrate_sampled<const N: usize>(
    f: impl Fn(f64, &[f64; N]) -> [f64; N],
    x0: &[f64; N],
    period: f64,
    s: &SimSettings,
    mut keep: impl FnMut(f64, &[f64; N]),
) -> Result<Option<Error>> {
    let n = s.validate(period)?;
    let mut stepper = crate::stepper::Stepper::new(period, s.steps_per_beat, *x0);
    keep(0.0, x0);
    for k in 0..n {
        match stepper.step(&f) {
            Ok(&x) => {
                if (k + 1) % s.decimate == 0 || k + 1 == n {
                    keep(stepper.time(), &x);
                }
            }
            Err(e) => return Ok(Some(e)),
        }
    }
    Ok(None)
}

/// Open-loop simulation at fixed controls from `x0`. The linear fidelity integrates deviations from
/// the linear model's operating point and reports absolute states.
pub fn simulate(
    fidelity: Fidelity,
    avg: &Averaged,
    linear: &StateSpace,
    x0: &State,
    controls: &Controls,
    s: &SimSettings,
) -> Result<Trajectory> {
    let plant: &Plant = avg.plant();
    let period = plant.period();
    match fidelity {
        Fidelity::Periodic => integrate(plant.held(controls, period / s.steps_per_beat as f64), x0, period, s),
        Fidelity::Averaged => integrate(|_, x| avg.rhs(x, controls), x0, period, s),
        Fidelity::Linear => {
            let op = linear.operating_point;
            let du: Controls = std::array::from_fn(|i| controls[i] - op.controls[i]);
            let dx0: State = std::array::from_fn(|i| x0[i] - op.state[i]);
            let mut tr = integrate(|_, dx| linear.rhs(dx, &du), &dx0, period, s)?;
            for smp in &mut tr.samples {
                smp.x = std::array::from_fn(|i| smp.x[i] + op.state[i]);
            }
            Ok(tr)
        }
    }
}

/// An open-loop run from the trim, as `hawkmoth simulate` does it: the averaged trim at `speed`, or, for the
/// periodic model with `exact`, the exact periodic orbit (its start, and its controls held), perturbed by
/// `dx`. Returns the trajectory and the operating point whose controls were held.
pub fn open_loop_run(
    avg: &Averaged,
    fidelity: Fidelity,
    exact: bool,
    speed: f64,
    dx: &State,
    settings: &SimSettings,
) -> Result<(Trajectory, Trim)> {
    let mut t = crate::trim::trim(avg, speed)?;
    let ss = crate::linearize::linearize(avg, &t);
    let mut from = t.state;
    if fidelity == Fidelity::Periodic && exact {
        let p = avg.plant();
        let n = settings.steps_per_beat;
        let h0 = crate::beatmap::hover(p, n)?;
        let h = if speed == 0.0 {
            h0
        } else {
            crate::beatmap::exact_trim(p, &h0.controls, &h0.map.start, [0.0, speed, h0.map.mean[2]], n)?
        };
        t = crate::flight::hover_trim(&h);
        from = h.map.start;
    }
    let x0: State = std::array::from_fn(|i| from[i] + dx[i]);
    Ok((simulate(fidelity, avg, &ss, &x0, &t.controls, settings)?, t))
}
