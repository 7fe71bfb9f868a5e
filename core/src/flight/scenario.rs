//! Closed-loop scenarios (section 5.1, Figs. 5.10–5.31), described and their results: the settings, the
//! command limits, the continuous LQ servo's command and integrator rate, the samples, saturation and the
//! final mean. The runner is [`crate::flight::run`].
//!
//! The wing stroke is the controller's trim plus the servo correction. Commands are clamped to
//! [`ControlLimits`]; while integrating would push a clamped command further the integrators stop
//! (anti-windup), and the run reports when and for how long each command was limited. A run that leaves
//! the model's domain (the limits of [`crate::model::limits::LIMITS`], or a pitch more than 90° from trim)
//! stops and reports when and where.

use crate::control::ServoDesign;
use crate::error::{Error, Result};
use crate::model::dynamics::State;
use crate::model::params::Controls;
use crate::{flight::fidelity::Fidelity, model::limits::MAX_STEPS};
use serde::Serialize;

/// Where the stroke commands are clamped (rad).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ControlLimits {
    /// Lower limits of `[φ₀, α_m, α₀]`.
    pub lower: Controls,
    /// Upper limits.
    pub upper: Controls,
}

impl ControlLimits {
    /// `u* + du` clamped to these limits, and whether any component was clamped.
    #[inline]
    pub fn apply(&self, u_star: &Controls, du: &[f64; 3]) -> (Controls, bool) {
        let mut clamped = false;
        let u = std::array::from_fn(|i| {
            let v = u_star[i] + du[i];
            let c = v.clamp(self.lower[i], self.upper[i]);
            clamped |= c != v;
            c
        });
        (u, clamped)
    }

    /// The tighter of these limits and `other`, component by component.
    pub fn within(&self, other: &ControlLimits) -> ControlLimits {
        ControlLimits {
            lower: std::array::from_fn(|i| self.lower[i].max(other.lower[i])),
            upper: std::array::from_fn(|i| self.upper[i].min(other.upper[i])),
        }
    }
}

impl Default for ControlLimits {
    /// [`crate::model::limits::COMMAND_LIMITS_DEG`]: inside the stroke parametrisation's domain.
    fn default() -> Self {
        let (lo, hi) = crate::model::limits::COMMAND_LIMITS_DEG;
        ControlLimits { lower: lo.map(f64::to_radians), upper: hi.map(f64::to_radians) }
    }
}

/// One closed-loop run's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// Step commands at `t = 0` in `[u (m/s), w (m/s), θ (rad)]`, deviations from the operating point.
    pub references: [f64; 3],
    /// Simulated time (s).
    pub duration: f64,
    /// RK4 steps per wing beat.
    pub steps_per_beat: usize,
    /// Keep every `decimate`-th step.
    pub decimate: usize,
    /// Command limits.
    pub limits: ControlLimits,
    /// When the servo output is recomputed.
    pub update: ControlUpdate,
    /// Where the time-periodic model starts; `None`: on the averaged orbit through the operating point
    /// ([`crate::analysis::averaging::Averaged::periodic_start`]). The exact hover's orbit start makes a run begin in hover.
    pub start: Option<State>,
}

/// When the servo output is recomputed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum ControlUpdate {
    /// At every RK4 stage: a continuous-time controller, the integrators integrated with the plant.
    #[default]
    Stage,
    /// Once per integration step, held over it, integrators advanced by forward Euler from the step's
    /// start: a sampled controller, exactly what a co-simulation of plant and controller does when it
    /// communicates at every step (the FMUs).
    Step,
}

/// The servo's command for state `x` and integrator state `z`: the operating point's controls plus
/// `−K_x δx − K_z z`, clamped to `limits`; also whether any command was clamped.
#[inline]
pub fn servo_command(controller: &ServoDesign, limits: &ControlLimits, x: &State, z: &[f64; 3]) -> (Controls, bool) {
    let op = &controller.plant.operating_point;
    let dx: [f64; 4] = std::array::from_fn(|i| x[i] - op.state[i]);
    limits.apply(&op.controls, &controller.control(&dx, z))
}

/// `ż = r − C δx`, the integrators' rate, with directional conditional integration (anti-windup): the
/// integrators stop while integrating would drive a command that is beyond its limit further beyond it,
/// and run again as soon as the tracking error turns the other way, so a loop that saturated recovers
/// when its references come back within reach (freezing them whenever anything is clamped could lock the
/// loop on its limit for good).
#[inline]
pub fn integrator_rate(
    controller: &ServoDesign,
    limits: &ControlLimits,
    r: &[f64; 3],
    x: &State,
    z: &[f64; 3],
) -> [f64; 3] {
    let op = &controller.plant.operating_point;
    let e: [f64; 3] = std::array::from_fn(|i| r[i] - (x[i] - op.state[i]));
    let dx: [f64; 4] = std::array::from_fn(|i| x[i] - op.state[i]);
    let du = controller.control(&dx, z);
    // The command's rate from integrating `e`: −K_z e.
    let pushed: [f64; 3] = std::array::from_fn(|i| -(0..3).map(|j| controller.k[(i, 4 + j)] * e[j]).sum::<f64>());
    let outward = (0..3).any(|i| {
        let v = op.controls[i] + du[i];
        (v > limits.upper[i] && pushed[i] > 0.0) || (v < limits.lower[i] && pushed[i] < 0.0)
    });
    if outward {
        [0.0; 3]
    } else {
        e
    }
}

impl Scenario {
    /// A step of `references` for `duration` s at 100 steps per beat, every 10th step kept.
    pub fn step(references: [f64; 3], duration: f64) -> Self {
        Scenario {
            references,
            duration,
            steps_per_beat: 100,
            decimate: 10,
            limits: ControlLimits::default(),
            update: ControlUpdate::Stage,
            start: None,
        }
    }
}

/// One sample: deviations from the controller's operating point (SI, radians).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ClosedLoopSample {
    /// Time (s).
    pub t: f64,
    /// `[u, w, θ, q]` minus the operating state.
    pub x: [f64; 4],
    /// Applied `[φ₀, α_m, α₀]` minus the controller's trim.
    pub u: [f64; 3],
    /// References `[u, w, θ]`.
    pub r: [f64; 3],
    /// Applied flap amplitude minus its hover value, when the servo commands it (the amplitude servo).
    pub d_phi_m: Option<f64>,
}

/// Time spent on a command limit.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Saturation {
    /// First time the command was on a limit (s).
    pub first: Option<f64>,
    /// Total time on a limit (s).
    pub duration: f64,
    /// End of the last step on a limit (s).
    pub last: Option<f64>,
}

impl Saturation {
    /// Counts a step of length `h` from `t` if the command was on a limit over it.
    pub(crate) fn record(&mut self, on_limit: bool, t: f64, h: f64) {
        if on_limit {
            self.first.get_or_insert(t);
            self.duration += h;
            self.last = Some(t + h);
        }
    }
}

impl ControlLimits {
    /// Counts a step of length `h` from `t` with command `u` in the saturation of each control.
    pub(crate) fn record(&self, sat: &mut [Saturation; 3], u: &Controls, t: f64, h: f64) {
        for i in 0..3 {
            sat[i].record(u[i] <= self.lower[i] || u[i] >= self.upper[i], t, h);
        }
    }
}

/// A closed loop's step result, with a tumble — pitch more than 90° from the operating point's `theta` —
/// reported as [`Error::Diverged`] at `time`.
pub(crate) fn upright<const N: usize>(stepped: Result<&[f64; N]>, theta: f64, time: f64) -> Result<[f64; N]> {
    match stepped {
        Ok(next) if (next[2] - theta).abs() <= std::f64::consts::FRAC_PI_2 => Ok(*next),
        Ok(next) => Err(Error::Diverged { time, state: next[..4].to_vec() }),
        Err(e) => Err(e),
    }
}

/// The result of a closed-loop run.
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopRun {
    /// Which plant model integrated.
    pub fidelity: Fidelity,
    /// Samples up to the end, or to the last good state before a divergence.
    pub samples: Vec<ClosedLoopSample>,
    /// `Some(Error::Diverged)` if the run left the model's domain.
    #[serde(skip)]
    pub diverged: Option<Error>,
    /// Saturation of `[φ₀, α_m, α₀]`.
    pub saturation: [Saturation; 3],
    /// Saturation of the flap amplitude, when the servo commands it.
    pub amplitude_saturation: Option<Saturation>,
    /// The command limits the run respected (the scenario's, within the controller's own).
    pub limits: ControlLimits,
    /// The mean state deviation over the run's last whole wing beats spanning at least [`FINAL_WINDOW`]
    /// (`FinalMean`: every grid point, whatever was kept); `None` if the run diverged or is shorter than
    /// a beat.
    #[serde(skip)]
    pub final_mean: Option<[f64; 4]>,
    /// When the final mean's window starts (s): the run's verdict looks at the controls from there on.
    #[serde(skip)]
    pub final_window_start: f64,
}

impl ClosedLoopRun {
    /// Whether a control (the flap amplitude too, when commanded) was on a limit within the final mean's
    /// window ([`ClosedLoopRun::final_window_start`], the last whole beats spanning at least
    /// [`FINAL_WINDOW`]): then the final state is the most the controls can give, not a hold.
    pub fn on_limit_at_end(&self) -> bool {
        // Within a part in 10⁹ of the window's start counts as before it (the step ending there).
        let from = self.final_window_start + 1e-9 * FINAL_WINDOW;
        self.saturation.iter().chain(self.amplitude_saturation.iter()).any(|s| s.last.is_some_and(|t| t > from))
    }
}

/// The least time (s) the final mean of a run covers, in whole wing beats.
pub const FINAL_WINDOW: f64 = 1.0;

/// The mean state deviation over a run's last whole wing beats spanning at least [`FINAL_WINDOW`] (all the
/// beats of a shorter run), accumulated by the runner from every grid point it steps through. The points
/// are equally spaced in phase over whole beats, so the wing-beat ripple cancels, and the mean is the same
/// whatever the run keeps or writes out (its decimation).
#[derive(Debug, Clone)]
pub(crate) struct FinalMean {
    /// The grid points after this one count.
    from: usize,
    points: usize,
    sum: [f64; 4],
    count: usize,
}

impl FinalMean {
    /// For a run of `n` grid steps, `steps_per_beat` per beat of `period` (s).
    pub(crate) fn new(n: usize, steps_per_beat: usize, period: f64) -> Self {
        let beats = (FINAL_WINDOW / period * (1.0 - 1e-12)).ceil().max(1.0) as usize;
        let points = (n / steps_per_beat).min(beats) * steps_per_beat;
        FinalMean { from: n - points, points, sum: [0.0; 4], count: 0 }
    }

    /// Adds grid point `k` (the state after `k` steps) with deviation `dx` from the operating point.
    #[inline]
    pub(crate) fn add(&mut self, k: usize, dx: &[f64]) {
        if k > self.from {
            for i in 0..4 {
                self.sum[i] += dx[i];
            }
            self.count += 1;
        }
    }

    /// The grid point after which the window's points count.
    pub(crate) fn from(&self) -> usize {
        self.from
    }

    /// The mean, once every point of the window was added (`None` for a run that stopped early).
    pub(crate) fn mean(&self) -> Option<[f64; 4]> {
        (self.points > 0 && self.count == self.points).then(|| self.sum.map(|v| v / self.points as f64))
    }
}

impl ClosedLoopRun {
    /// Mean of each state deviation over the kept samples of the last `beats` whole wing beats of period
    /// `period` (samples of equally spaced phases when the decimation divides the beat, so the wing-beat
    /// ripple cancels); `None` if the run is shorter. The verdict's mean is [`ClosedLoopRun::final_mean`],
    /// from every grid point; this one is for tables that average a chosen number of beats.
    pub fn final_beat_mean(&self, period: f64, beats: usize) -> Option<[f64; 4]> {
        let end = self.samples.last()?.t;
        let from = end - beats as f64 * period;
        if from < 0.0 || self.samples.len() < 2 {
            return None;
        }
        let dt = self.samples[1].t - self.samples[0].t;
        let tail: Vec<_> = self.samples.iter().filter(|s| s.t > from + 0.5 * dt).collect();
        Some(std::array::from_fn(|i| tail.iter().map(|s| s.x[i]).sum::<f64>() / tail.len() as f64))
    }
}

/// Checks a scenario's settings; returns its number of RK4 steps.
pub(crate) fn validate(s: &Scenario, period: f64) -> Result<usize> {
    let bad = |name, value, expected| Err(Error::BadSetting { name, value, expected });
    if !(s.duration.is_finite() && s.duration > 0.0) {
        return bad("duration", s.duration, "must be finite and > 0");
    }
    crate::model::limits::check_steps_per_beat(s.steps_per_beat)?;
    if s.decimate == 0 {
        return bad("decimate", 0.0, "must be >= 1");
    }
    for (i, &r) in s.references.iter().enumerate() {
        let lim = if i == 2 { 1.0 } else { 5.0 };
        if !(r.is_finite() && r.abs() <= lim) {
            return bad("command", r, "commands must be finite, |u|, |w| <= 5 m/s, |theta| <= 1 rad");
        }
    }
    let steps = (s.duration / period * s.steps_per_beat as f64).round();
    if steps > MAX_STEPS as f64 {
        return bad("duration", s.duration, "too many steps (limit 5e7)");
    }
    Ok((steps as usize).max(1))
}
