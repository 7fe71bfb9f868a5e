//! The periodic orbit of the time-periodic model at fixed controls, found by shooting, and its Floquet
//! multipliers (beyond the thesis). Averaging predicts that near a hyperbolic averaged equilibrium such an
//! orbit exists (Theorem 3.1.2) and that its Floquet exponents `ln μ / T` approach the averaged model's poles
//! as `1/ω → 0`; this module measures how close they are for this vehicle.

use crate::analysis::numeric::Pole;
use crate::error::Result;
use crate::model::dynamics::{Plant, State};
use crate::model::params::Controls;
use serde::Serialize;

/// A periodic orbit and its stability.
#[derive(Debug, Clone, Serialize)]
pub struct PeriodicOrbit {
    /// State at `t = 0` (mid-downstroke) on the orbit.
    pub start: State,
    /// Mean of the state over one beat of the orbit.
    pub beat_mean: State,
    /// Peak-to-peak pitch rate over one beat of the orbit (rad/s): the wing-beat rocking.
    pub q_ripple: f64,
    /// Floquet multipliers (eigenvalues of the monodromy matrix), as `(re, im)`.
    pub multipliers: Vec<(f64, f64)>,
    /// Floquet exponents `ln μ / T`, sorted by real part, as poles.
    pub exponents: Vec<Pole>,
    /// `‖x(T) − x(0)‖` at the solution.
    pub residual: f64,
}

/// Shoots for `x(T) = x(0)` from `guess` ([`crate::analysis::beatmap::orbit`], RK4 at `steps_per_beat` steps per
/// beat) and reports the orbit with its Floquet multipliers.
pub fn periodic_orbit(plant: &Plant, c: &Controls, guess: &State, steps_per_beat: usize) -> Result<PeriodicOrbit> {
    let map = crate::analysis::beatmap::orbit(plant, c, guess, steps_per_beat)?;
    let (mut q_lo, mut q_hi) = (map.start[3], map.start[3]);
    let (end, _) = crate::analysis::beatmap::beat_with(plant, c, &map.start, steps_per_beat, |y| {
        q_lo = q_lo.min(y[3]);
        q_hi = q_hi.max(y[3]);
    })?;
    let residual = (0..4).map(|i| (end[i] - map.start[i]).powi(2)).sum::<f64>().sqrt();
    Ok(PeriodicOrbit {
        start: map.start,
        beat_mean: map.mean,
        q_ripple: q_hi - q_lo,
        multipliers: map.multipliers()?,
        exponents: map.exponents()?,
        residual,
    })
}
