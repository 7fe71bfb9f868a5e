//! Every bound of the model's domain that runs, sessions and FMUs share.

use crate::error::{Error, Result};

/// Bounds outside which the quasi-steady model means nothing; a state beyond them is a divergence.
pub const LIMITS: [f64; 4] = [50.0, 50.0, 1e3, 1e4];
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
