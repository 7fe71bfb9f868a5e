//! Every bound that runs, sessions, FMUs and requests share: the body state's domain, the grid, the time a
//! run may reach, the trim speed, and the command limits a closed loop clamps to. (The stroke controls'
//! own domain, `|φ₀| ≤ 45°`, `0 < α_m < 90°`, `|α₀| ≤ 45°`, is the rule of their parameters in
//! [`crate::model::params`], which names it in its errors.)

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

/// The latest time (s) a run, a session or an FMU may reach: the wing phase is computed from the time,
/// and loses precision beyond.
pub const MAX_TIME: f64 = 1e8;

/// Largest forward speed of a trim request (m/s).
pub const MAX_TRIM_SPEED: f64 = 10.0;

/// The command limits `[φ₀, α_m, α₀]` (degrees) a closed loop clamps to, lower and upper: `|φ₀| ≤ 30°`,
/// `5° ≤ α_m ≤ 70°`, `|α₀| ≤ 30°`, inside the stroke's domain with a margin, so that a winding-up
/// integrator cannot drive the stroke to where its parametrisation inverts (thesis eq. 2.25).
pub const COMMAND_LIMITS_DEG: ([f64; 3], [f64; 3]) = ([-30.0, 5.0, -30.0], [30.0, 70.0, 30.0]);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_command_limits_lie_inside_the_stroke_domain() {
        let (lo, hi) = COMMAND_LIMITS_DEG;
        for i in 0..3 {
            for v in [lo[i], hi[i]] {
                crate::model::params::check_control(i, v.to_radians()).unwrap();
            }
        }
    }
}
