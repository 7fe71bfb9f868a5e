//! Fixed-step runs sampled for output: the settings, the samples and the trajectory of a run.
//!
//! A run whose state turns non-finite or leaves [`crate::model::limits::LIMITS`] stops with [`Error::Diverged`],
//! carrying the time and state; it never returns NaN samples.

use crate::error::{Error, Result};
use crate::model::dynamics::{validate_state, State};
use crate::model::grid_field::GridField;
use crate::model::limits::{check_steps_per_beat, MAX_STEPS};
use serde::{Deserialize, Serialize};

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
    /// `Some` if the run left [`crate::model::limits::LIMITS`]; the samples stop before it.
    pub diverged: Option<Error>,
}

/// Room for `n` samples, reserved up front so that a run never reallocates while it flies, and refused
/// with [`Error::OutOfMemory`] (not an abort) when the process cannot have it.
pub fn reserve<T>(n: usize) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| Error::OutOfMemory {
        samples: n,
        mib: n as f64 * std::mem::size_of::<T>() as f64 / (1u64 << 20) as f64,
    })?;
    Ok(v)
}

/// Fixed-step RK4 of any field `ẋ = f(t, x)`, sampled every `decimate` steps; `h = T / steps_per_beat`.
pub fn integrate(f: impl GridField<4>, x0: &State, period: f64, s: &SimSettings) -> Result<Trajectory> {
    validate_state(x0)?;
    let mut samples = reserve(s.validate(period)? / s.decimate + 2)?;
    let diverged = integrate_sampled(f, x0, period, s, |t, x| samples.push(Sample { t, x: *x }))?;
    Ok(Trajectory { samples, diverged })
}

/// [`integrate`] for a state of any size, handing each kept sample (the start, every `decimate`-th step
/// and the last) to `keep`; returns the divergence if the run stopped early (its samples stop before it).
pub fn integrate_sampled<const N: usize>(
    f: impl GridField<N>,
    x0: &[f64; N],
    period: f64,
    s: &SimSettings,
    keep: impl FnMut(f64, &[f64; N]),
) -> Result<Option<Error>> {
    integrate_sampled_stepwise(|_| ByRef(&f), x0, period, s, keep)
}

/// A field borrowed for a step.
struct ByRef<'a, G>(&'a G);

impl<const N: usize, G: GridField<N>> GridField<N> for ByRef<'_, G> {
    #[inline]
    fn at(&self, t: f64, half: Option<usize>, x: &[f64; N]) -> [f64; N] {
        self.0.at(t, half, x)
    }
}

/// [`integrate_sampled`] of a field that holds something over each step (a wind sampled at the step's
/// start): `field_of_step(t_k)` is the field of the step from grid point `t_k`.
pub fn integrate_sampled_stepwise<const N: usize, F: GridField<N>>(
    field_of_step: impl Fn(f64) -> F,
    x0: &[f64; N],
    period: f64,
    s: &SimSettings,
    mut keep: impl FnMut(f64, &[f64; N]),
) -> Result<Option<Error>> {
    let n = s.validate(period)?;
    let mut stepper = crate::integrate::stepper::Stepper::new(period, s.steps_per_beat, *x0);
    keep(0.0, x0);
    for k in 0..n {
        match stepper.step_on(&field_of_step(stepper.time())) {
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
