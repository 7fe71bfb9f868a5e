//! Closed-loop flight of the time-periodic model about its exact hover, with feedback that keeps the
//! wing-beat ripple out of the loop, and the closed loop's Floquet multipliers (beyond the thesis).
//!
//! Three kinds of feedback ([`Feedback`]), each about the controller model's exact hover
//! ([`crate::analysis::beatmap::exact_hover`]: trim controls `u*`, orbit start `x*(0)`, beat mean `x̄*`):
//!
//! - [`Feedback::Continuous`]: the thesis's LQ servo (designed on the averaged linearisation) fed the
//!   instantaneous state, command recomputed at every RK4 stage. The wing-beat ripple goes straight into
//!   the commands.
//! - [`Feedback::BeatMean`]: the same continuous design fed the mean of the state over the last wing beat,
//!   from `M` samples per beat at equally spaced phases (a digital controller at `M/T`; the mean of `M`
//!   equally spaced samples cancels harmonics 1…M−1 of the ripple exactly, and at hover its output is
//!   constant). Its delay, `(M−1)T/(2M)`, is accounted for by predicting the state that far ahead with the
//!   design model, `x̂ = x̄ + τ (A δx̄ + B δū)` with `ū` the same mean of the applied commands; the state
//!   feedback acts on `x̂`, the integrators on the measured `x̄` (so a model mismatch cannot bias the
//!   tracking). Commands are held between samples; integrators advance by forward Euler.
//! - [`Feedback::BeatMap`]: the discrete LQ servo on the beat-to-beat map ([`BeatServo`]): the state
//!   sampled once per beat at mid-downstroke, the commands updated once per beat and held over it, the
//!   integrators fed the measured beat means.
//!
//! Commands are clamped to [`ControlLimits`]; while one is clamped the integrators are frozen.

use crate::analysis::averaging::Averaged;
use crate::analysis::beatmap::{self, ExactHover};
use crate::analysis::envelope::LiftPeak;
use crate::analysis::trim::Trim;
use crate::control::{design_beat_servo, design_servo, BeatServo, ServoDesign, Weights};
use crate::error::{Error, Result};
use crate::flight::fidelity::Fidelity;
use crate::flight::scenario::{run_closed_loop, ClosedLoopRun, ClosedLoopSample, ControlLimits, Saturation, Scenario};
use crate::integrate::stepper::Stepper;
use crate::model::dynamics::{Model, Plant, State};
use crate::model::params::Controls;
use crate::model::params::Params;
use crate::{
    analysis::linearize::{linearize, StateSpace},
    analysis::numeric::Pole,
};
use serde::{Deserialize, Serialize};

/// How the measured state reaches the servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Feedback {
    /// The instantaneous state, at every RK4 stage (the thesis's servo).
    Continuous,
    /// The mean over the last wing beat, delay-compensated, sampled `M` times per beat.
    BeatMean,
    /// The discrete LQ servo on the beat-to-beat map, once per beat.
    #[default]
    BeatMap,
    /// The same with the flap amplitude `φ_m` as a fourth control, within [`AMPLITUDE_LIMITS`].
    BeatMapAmplitude,
}

/// Limits of the flap amplitude when it is a control (rad): 30°…70° around the nominal 50° of the stroke
/// (a drive that sets its stroke amplitude; beyond 70° the wings of a real insect-scale flapper collide).
pub const AMPLITUDE_LIMITS: (f64, f64) = (std::f64::consts::PI / 6.0, 7.0 * std::f64::consts::PI / 18.0);

impl Feedback {
    /// Every kind, in the order the studies list them.
    pub const ALL: [Feedback; 3] = [Feedback::Continuous, Feedback::BeatMean, Feedback::BeatMap];
}

crate::names::named!(
    Feedback,
    "feedback",
    [Continuous = "continuous", BeatMean = "beat-mean", BeatMap = "beat-map", BeatMapAmplitude = "beat-map-amplitude"]
);

/// Samples per beat of the beat-mean feedback (the largest divisor of the steps per beat up to this).
pub const BEAT_MEAN_SAMPLES: usize = 10;

/// A controller for the time-periodic model, about its design model's exact hover.
#[derive(Debug, Clone)]
pub struct HoverController {
    /// Which feedback.
    pub feedback: Feedback,
    /// The exact hover of the model the controller was designed on.
    pub hover: ExactHover,
    /// The continuous servo (averaged linearisation, moved to the exact hover's operating point); used by
    /// [`Feedback::Continuous`] and [`Feedback::BeatMean`].
    pub continuous: ServoDesign,
    /// The discrete servo on the beat map; used by [`Feedback::BeatMap`].
    pub beat: BeatServo,
    /// The same with the flap amplitude as a fourth input; used by [`Feedback::BeatMapAmplitude`].
    pub beat_amplitude: BeatServo,
    /// The lift peak of the design model ([`crate::analysis::envelope::lift_peak`]).
    pub lift_peak: LiftPeak,
    /// The design orbit's states at the beat-mean feedback's sampling phases over one beat, oldest first
    /// (its memory when the vehicle has hovered forever).
    pub window: Vec<State>,
    /// The parameters and model it was designed on: a run on that same plant starts on [`Self::hover`].
    pub design: (Params, Model),
    /// The command limits this controller respects: [`ControlLimits::default`] with the upper `α_m`
    /// limit at the lift peak, so that a climb command beyond the envelope saturates at the fastest climb
    /// instead of losing lift.
    pub limits: ControlLimits,
}

impl HoverController {
    /// The same exact hover and limits with the servos designed anew with `w`, and `feedback`.
    pub fn redesign(&self, w: &Weights, feedback: Feedback) -> Result<Self> {
        Ok(HoverController {
            feedback,
            continuous: design_servo(&self.continuous.plant, w)?,
            beat: design_beat_servo(&self.hover.map, w)?,
            beat_amplitude: design_beat_servo(&self.beat_amplitude.map, w)?,
            ..self.clone()
        })
    }

    /// The same design with another feedback kind.
    pub fn with_feedback(&self, feedback: Feedback) -> Self {
        HoverController { feedback, ..self.clone() }
    }

    /// The operating point: beat-mean hover state and trim controls.
    pub fn operating_point(&self) -> Trim {
        self.continuous.plant.operating_point
    }
}

/// Designs all three servos for `plant` with `w`: the exact hover at `steps_per_beat`, the averaged
/// linearisation (first order, about the averaged trim) moved to that operating point, and the beat-map
/// servo.
pub fn design_hover(plant: &Plant, w: &Weights, feedback: Feedback, steps_per_beat: usize) -> Result<HoverController> {
    let avg = Averaged::first(plant.clone());
    let t = crate::analysis::trim::trim(&avg, 0.0)?;
    let hover = beatmap::hover_from(plant, &avg, &t, steps_per_beat)?;
    let mut lin: StateSpace = linearize(&avg, &t);
    lin.operating_point = crate::analysis::beatmap::hover_trim(&hover);
    let continuous = design_servo(&lin, w)?;
    let beat = design_beat_servo(&hover.map, w)?;
    let beat_amplitude = design_beat_servo(&hover.map.clone().with_amplitude(plant)?, w)?;
    let lift_peak = crate::analysis::envelope::lift_peak(plant, &hover)?;
    let mut limits = ControlLimits::default();
    limits.upper[1] = limits.upper[1].min(lift_peak.alpha_m);
    let window = orbit_window(plant, &hover, steps_per_beat, beat_mean_samples(steps_per_beat))?;
    let design = (*plant.params(), plant.model());
    Ok(HoverController { feedback, hover, continuous, beat, beat_amplitude, lift_peak, window, design, limits })
}

/// The beat-map servo's memory: the integrators.
#[derive(Debug, Clone)]
struct BeatMapLaw {
    servo: BeatServo,
    z: [f64; 3],
}

impl BeatMapLaw {
    fn absorb(&mut self, r: &[f64; 3], m: &State) {
        let map = &self.servo.map;
        for i in 0..3 {
            self.z[i] += map.period * (r[i] - (m[i] - map.mean[i]));
        }
    }
    /// The held command, the flap amplitude if the servo commands it, and whether anything is clamped.
    fn update(&self, x: &State, limits: &ControlLimits) -> (Controls, Option<f64>, bool) {
        let map = &self.servo.map;
        let dx: State = std::array::from_fn(|i| x[i] - map.start[i]);
        let (u, clamped) = limits.apply(&map.controls, &self.servo.control(&dx, &self.z));
        if self.servo.k_amplitude.is_none() {
            return (u, None, clamped);
        }
        let v = map.flap_amplitude + self.servo.amplitude_control(&dx, &self.z);
        let a = v.clamp(AMPLITUDE_LIMITS.0, AMPLITUDE_LIMITS.1);
        (u, Some(a), clamped || a != v)
    }
}

/// The beat-mean servo's memory: integrators and the last `M` samples of state and command.
#[derive(Debug, Clone)]
struct BeatMeanLaw {
    servo: ServoDesign,
    /// Sampling interval (s).
    dt: f64,
    /// Prediction horizon: the mean delay of the window (s).
    delay: f64,
    /// The window's output on the exact hover orbit.
    hover_mean: State,
    z: [f64; 3],
    /// Last `M` state samples and commands, oldest first.
    xs: Vec<State>,
    us: Vec<Controls>,
}

impl BeatMeanLaw {
    fn new(c: &HoverController) -> Self {
        let m = c.window.len();
        let period = c.hover.map.period;
        let hover_mean: State = std::array::from_fn(|i| c.window.iter().map(|v| v[i]).sum::<f64>() / m as f64);
        BeatMeanLaw {
            servo: c.continuous.clone(),
            dt: period / m as f64,
            delay: (m as f64 - 1.0) * period / (2.0 * m as f64),
            hover_mean,
            z: [0.0; 3],
            xs: c.window.clone(),
            us: vec![c.hover.controls; m],
        }
    }

    fn update(&mut self, x: &State, r: &[f64; 3], integrate: bool, limits: &ControlLimits) -> (Controls, bool) {
        let op = self.servo.plant.operating_point;
        self.xs.rotate_left(1);
        *self.xs.last_mut().expect("M >= 1") = *x;
        let m = self.xs.len() as f64;
        let dx: State = std::array::from_fn(|i| self.xs.iter().map(|v| v[i]).sum::<f64>() / m - self.hover_mean[i]);
        let du: Controls = std::array::from_fn(|i| self.us.iter().map(|v| v[i]).sum::<f64>() / m - op.controls[i]);
        let rate = self.servo.plant.rhs(&dx, &du);
        let xh: State = std::array::from_fn(|i| dx[i] + self.delay * rate[i]);
        // The integrators see the measured mean, not the prediction: with a model mismatch the prediction
        // carries a steady bias, and integrating it would track that bias instead of the command.
        if integrate {
            for i in 0..3 {
                self.z[i] += self.dt * (r[i] - dx[i]);
            }
        }
        let (u, c) = limits.apply(&op.controls, &self.servo.control(&xh, &self.z));
        self.us.rotate_left(1);
        *self.us.last_mut().expect("M >= 1") = u;
        (u, c)
    }
}

#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per controller; boxing would buy nothing
enum Law {
    BeatMap(BeatMapLaw),
    BeatMean(BeatMeanLaw),
}

/// A beat-synchronous controller as a sampled system: it observes the plant state at RK4 grid points and
/// holds its command between updates (every beat for [`Feedback::BeatMap`], `M` times per beat for
/// [`Feedback::BeatMean`]). The one implementation of both laws, used by [`fly`], the closed-loop Floquet
/// analysis, the service and the FMUs.
#[derive(Debug, Clone)]
pub struct Autopilot {
    law: Law,
    every: u64,
    limits: ControlLimits,
    references: [f64; 3],
    /// Trapezoidal sum of the state since the last update, its length in grid steps, and the grid point
    /// last observed.
    sum: State,
    since: u64,
    last: Option<(u64, State)>,
    /// Grid point of the next update.
    next: u64,
    held: Controls,
    /// The held flap amplitude, for the amplitude servo.
    amplitude: Option<f64>,
    clamped: bool,
}

impl Autopilot {
    /// The sampled controller of `c` (which must not be [`Feedback::Continuous`]) with command limits
    /// `limits` (intersected with the controller's own) and step references `references`.
    pub fn new(c: &HoverController, limits: &ControlLimits, references: [f64; 3]) -> Result<Self> {
        let n = c.hover.map.steps_per_beat as u64;
        let (law, every) = match c.feedback {
            Feedback::BeatMap => (Law::BeatMap(BeatMapLaw { servo: c.beat.clone(), z: [0.0; 3] }), n),
            Feedback::BeatMapAmplitude => {
                (Law::BeatMap(BeatMapLaw { servo: c.beat_amplitude.clone(), z: [0.0; 3] }), n)
            }
            Feedback::BeatMean => (Law::BeatMean(BeatMeanLaw::new(c)), n / c.window.len() as u64),
            Feedback::Continuous => {
                return Err(Error::Setting {
                    name: "feedback",
                    expected: "a sampled controller is beat-map, beat-map-amplitude or beat-mean, not continuous",
                })
            }
        };
        let limits = limits.within(&c.limits);
        Ok(Autopilot {
            law,
            every,
            limits,
            references,
            sum: [0.0; 4],
            since: 0,
            last: None,
            next: 0,
            held: c.hover.controls,
            amplitude: (c.feedback == Feedback::BeatMapAmplitude).then_some(c.beat_amplitude.map.flap_amplitude),
            clamped: false,
        })
    }

    /// The flap amplitude the servo holds (rad), for the amplitude servo; `None` otherwise.
    pub fn amplitude(&self) -> Option<f64> {
        self.amplitude
    }

    /// What [`Autopilot::observe`] would return at grid point `k` when no update is due there: the held
    /// command and whether it is clamped, without observing. `None` when an update is due (only observing
    /// computes it).
    pub fn held_at(&self, k: u64) -> Option<(Controls, bool)> {
        (k < self.next).then_some((self.held, self.clamped))
    }

    /// RK4 grid steps between updates.
    pub fn every(&self) -> u64 {
        self.every
    }

    /// Whether observing every `m`-th grid point keeps the update schedule exactly (`m` divides
    /// [`Autopilot::every`]).
    pub fn on_schedule(&self, m: u64) -> bool {
        m > 0 && self.every % m == 0
    }

    /// The step references `[u, w, θ]` (beat-mean deviations from hover).
    pub fn set_references(&mut self, r: [f64; 3]) {
        self.references = r;
    }

    /// The command limits in force.
    pub fn limits(&self) -> &ControlLimits {
        &self.limits
    }

    /// The plant state at grid point `k` (time `k h`); returns the command to hold from there and whether
    /// it is clamped. Points must come in increasing order. At the first point at or after an update
    /// instant (`k` a multiple of [`Autopilot::every`]) the interval since the previous update is closed
    /// (its trapezoidal mean feeds the beat map's integrators) and the command recomputed. Observing every
    /// grid point updates exactly on the beat; a co-simulation whose communication points skip update
    /// instants updates late, at the next point it sees, as a digital controller with a slower clock
    /// would ([`Autopilot::on_schedule`] tells whether a communication step keeps the schedule).
    pub fn observe(&mut self, k: u64, x: &State) -> (Controls, bool) {
        self.close(k, x);
        if k >= self.next {
            let (u, a, c) = match &mut self.law {
                Law::BeatMap(l) => l.update(x, &self.limits),
                Law::BeatMean(l) => {
                    let (u, c) = l.update(x, &self.references, !self.clamped, &self.limits);
                    (u, None, c)
                }
            };
            (self.held, self.amplitude, self.clamped) = (u, a, c);
            self.next = (k / self.every + 1) * self.every;
        }
        (self.held, self.clamped)
    }

    /// Adds grid point `k` to the open interval and, when an update is due, closes it: its trapezoidal
    /// mean advances the beat map's integrators (frozen while the command is clamped). No new command.
    pub fn close(&mut self, k: u64, x: &State) {
        if let Some((k0, x0)) = self.last {
            let w = 0.5 * k.saturating_sub(k0) as f64;
            for i in 0..4 {
                self.sum[i] += w * (x0[i] + x[i]);
            }
            self.since += k.saturating_sub(k0);
        }
        self.last = Some((k, *x));
        if k >= self.next && self.since > 0 {
            let mean = self.sum.map(|v| v / self.since as f64);
            if let (Law::BeatMap(l), false) = (&mut self.law, self.clamped) {
                l.absorb(&self.references, &mean);
            }
            self.sum = [0.0; 4];
            self.since = 0;
        }
    }

    /// The memory that determines the future commands (integrators, filter window, the held command, the
    /// interval sum), flattened; with [`Autopilot::set_state`] for saving and restoring and for the
    /// closed-loop beat map. At an update point after the interval was closed, only the integrators and the
    /// window matter: [`Autopilot::core_state`].
    pub fn state(&self) -> Vec<f64> {
        let mut s = self.core_state();
        s.extend_from_slice(&self.sum);
        s.extend_from_slice(&self.held);
        s.push(f64::from(u8::from(self.clamped)));
        s.push(self.since as f64);
        s.push(self.next as f64);
        s.push(self.amplitude.unwrap_or(f64::NAN));
        match self.last {
            Some((k, x)) => {
                s.push(k as f64);
                s.extend_from_slice(&x);
            }
            None => s.extend_from_slice(&[-1.0, 0.0, 0.0, 0.0, 0.0]),
        }
        s
    }

    /// Restores what [`Autopilot::state`] returned, after checking every field: the length, finite
    /// values, the state window inside the model's domain, the held command within the limits, the flags
    /// 0 or 1, and counters that are whole grid points consistent with the update schedule (the next update
    /// within one interval of the last observation). On refusal nothing changes.
    pub fn set_state(&mut self, s: &[f64]) -> Result<()> {
        let bad = |expected| Err(Error::Setting { name: "autopilot state", expected });
        let n = self.core_len();
        if s.len() != n + 16 {
            return bad("the memory of another controller (its length differs)");
        }
        if !s.iter().enumerate().all(|(i, v)| i == n + 10 || v.is_finite()) {
            return bad("every value finite");
        }
        if self.amplitude.is_some() != s[n + 10].is_finite() {
            return bad("a held flap amplitude exactly when the controller moves it");
        }
        let whole = |v: f64| v >= 0.0 && v.fract() == 0.0 && v < 2f64.powi(53);
        let (since, next, last_k) = (s[n + 8], s[n + 9], s[n + 11]);
        if !(whole(since) && whole(next) && (last_k == -1.0 || whole(last_k))) {
            return bad("grid counters that are whole numbers of steps below 2^53");
        }
        let every = self.every as f64;
        let reach = if last_k >= 0.0 { last_k + every } else { every };
        if next % every != 0.0 || next > reach || since > reach {
            return bad("the next update on the update schedule, within one interval of the last observation");
        }
        if !(s[n + 7] == 0.0 || s[n + 7] == 1.0) {
            return bad("a clamped flag of 0 or 1");
        }
        let (lo, hi) = (self.limits.lower, self.limits.upper);
        if !(0..3).all(|i| (lo[i]..=hi[i]).contains(&s[n + 4 + i])) {
            return bad("a held command within the command limits");
        }
        let window: Vec<State> = match &self.law {
            Law::BeatMap(_) => Vec::new(),
            Law::BeatMean(l) => (0..l.xs.len()).map(|k| std::array::from_fn(|i| s[3 + 4 * k + i])).collect(),
        };
        let last_x: State = std::array::from_fn(|i| s[n + 12 + i]);
        if !window.iter().chain(std::iter::once(&last_x)).all(crate::integrate::stepper::in_domain) {
            return bad("observed states inside the model's domain");
        }
        self.set_core_state(&s[..n]);
        self.sum.copy_from_slice(&s[n..n + 4]);
        self.held.copy_from_slice(&s[n + 4..n + 7]);
        self.clamped = s[n + 7] != 0.0;
        self.since = since as u64;
        self.next = next as u64;
        self.amplitude = s[n + 10].is_finite().then_some(s[n + 10]);
        self.last = (last_k >= 0.0).then_some((last_k as u64, last_x));
        Ok(())
    }

    /// Integrators and, for the beat-mean law, its window of states and commands.
    pub fn core_state(&self) -> Vec<f64> {
        match &self.law {
            Law::BeatMap(l) => l.z.to_vec(),
            Law::BeatMean(l) => {
                let mut s = l.z.to_vec();
                l.xs.iter().for_each(|x| s.extend_from_slice(x));
                l.us.iter().for_each(|u| s.extend_from_slice(u));
                s
            }
        }
    }

    fn core_len(&self) -> usize {
        match &self.law {
            Law::BeatMap(_) => 3,
            Law::BeatMean(l) => 3 + 7 * l.xs.len(),
        }
    }

    pub(crate) fn set_core_state(&mut self, s: &[f64]) {
        match &mut self.law {
            Law::BeatMap(l) => l.z.copy_from_slice(&s[..3]),
            Law::BeatMean(l) => {
                let m = l.xs.len();
                l.z.copy_from_slice(&s[..3]);
                for k in 0..m {
                    l.xs[k].copy_from_slice(&s[3 + 4 * k..7 + 4 * k]);
                    l.us[k].copy_from_slice(&s[3 + 4 * m + 3 * k..6 + 4 * m + 3 * k]);
                }
            }
        }
    }

    /// Forgets the open interval (used when a beat map starts at an update point with the integrators
    /// already advanced).
    pub(crate) fn start_interval(&mut self) {
        self.sum = [0.0; 4];
        self.since = 0;
        self.last = None;
        self.next = 0;
    }
}

/// Samples of the beat-mean window: the largest divisor of `steps_per_beat` up to [`BEAT_MEAN_SAMPLES`].
fn beat_mean_samples(steps_per_beat: usize) -> usize {
    (1..=BEAT_MEAN_SAMPLES).rev().find(|m| steps_per_beat % m == 0).unwrap_or(1)
}

/// The orbit's states at the `m` sampling phases of the last beat before `t = 0`, oldest first (the
/// window's memory when the vehicle has hovered forever).
fn orbit_window(plant: &Plant, h: &ExactHover, steps_per_beat: usize, m: usize) -> Result<Vec<State>> {
    let per = steps_per_beat / m;
    let mut out = Vec::with_capacity(m);
    let mut k = 0;
    // The states at grid points per, 2 per, …, then phase 0 of the next beat, which closes the window (the
    // first update replaces the oldest).
    let end = crate::analysis::beatmap::beat_with(plant, &h.controls, &h.map.start, steps_per_beat, |x| {
        k += 1;
        if k % per == 0 && k < steps_per_beat {
            out.push(*x);
        }
    })?;
    out.push(end.0);
    out.rotate_right(1);
    Ok(out)
}

/// What a sampled closed loop flies: a vector field of `N` states (the body's first) under the held
/// command, and what follows the amplitude servo's commanded flap amplitude.
pub(crate) trait Flown<const N: usize> {
    /// Wing-beat period (s).
    fn period(&self) -> f64;
    /// The commanded flap amplitude `φ_m` (rad) from now on; an error ends the run.
    fn set_amplitude(&mut self, a: f64) -> Result<()>;
    /// `ẋ = f(t, x)` under the held command `u`.
    fn rhs(&self, t: f64, x: &[f64; N], u: &Controls) -> [f64; N];
    /// Called with every kept sample (for outputs beyond the state).
    fn sampled(&mut self, _t: f64, _x: &[f64; N], _u: &Controls) {}
}

/// Model 1 or 2: the amplitude servo changes the stroke's `φ_m`, so the plant flown is rebuilt when it does.
struct Stroked<'a> {
    plant: &'a Plant,
    flown: Option<(f64, Plant)>,
    /// The grid step, and the kinematics per phase of the stroke flown.
    h: f64,
    cache: crate::model::phase::PhaseCache,
}

impl Flown<4> for Stroked<'_> {
    fn period(&self) -> f64 {
        self.plant.period()
    }
    fn set_amplitude(&mut self, a: f64) -> Result<()> {
        if self.flown.as_ref().is_none_or(|(b, _)| *b != a) {
            self.flown = Some((a, self.plant.with_flap_amplitude(a)?));
        }
        Ok(())
    }
    fn rhs(&self, t: f64, x: &State, u: &Controls) -> State {
        self.flown.as_ref().map_or(self.plant, |(_, p)| p).rhs_cached(&self.cache, self.h, t, x, u)
    }
}

/// The run of a sampled controller on the time-periodic `plant` from `x0`, `n` RK4 steps.
fn run_sampled(
    plant: &Plant,
    ap: &mut Autopilot,
    op: &Trim,
    x0: &State,
    s: &Scenario,
    n: usize,
) -> Result<ClosedLoopRun> {
    let (h, cache) = (plant.period() / s.steps_per_beat as f64, crate::model::phase::PhaseCache::new());
    Ok(run_autopilot(&mut Stroked { plant, flown: None, h, cache }, ap, op, x0, s, n)?.0)
}

/// The one sampled closed-loop runner (Models 1–2 and Model 3): the autopilot observes the body state on
/// the grid, its command is held over each step; samples are deviations from `op`. Returns the run and the
/// last state.
pub(crate) fn run_autopilot<const N: usize>(
    plant: &mut impl Flown<N>,
    ap: &mut Autopilot,
    op: &Trim,
    x0: &[f64; N],
    s: &Scenario,
    n: usize,
) -> Result<(ClosedLoopRun, [f64; N])> {
    let grid = crate::integrate::stepper::Grid::new(plant.period(), s.steps_per_beat);
    let h = grid.h();
    let body = |x: &[f64; N]| -> State { std::array::from_fn(|i| x[i]) };
    let mut samples = crate::integrate::sampled::reserve(n / s.decimate + 2)?;
    let mut sat = [Saturation::default(); 3];
    let sample = |t: f64, x: &[f64; N], u: &Controls, d_phi_m: Option<f64>| ClosedLoopSample {
        t,
        x: std::array::from_fn(|i| x[i] - op.state[i]),
        u: std::array::from_fn(|i| u[i] - op.controls[i]),
        r: s.references,
        d_phi_m,
    };
    let limits = *ap.limits();
    let mut diverged = None;
    let mut stepper = Stepper::at(grid, 0, *x0);
    let hover_amplitude = ap.amplitude();
    let mut amp_sat = hover_amplitude.map(|_| Saturation::default());
    let mut tail = crate::flight::scenario::FinalMean::new(n, s.steps_per_beat, plant.period());
    for k in 0..n {
        let x = *stepper.state();
        let (u, _) = ap.observe(k as u64, &body(&x));
        let a = ap.amplitude();
        if let Some(a) = a {
            if let Err(e) = plant.set_amplitude(a) {
                diverged = Some(e);
                break;
            }
            if let Some(s) = amp_sat.as_mut() {
                s.record(a <= AMPLITUDE_LIMITS.0 || a >= AMPLITUDE_LIMITS.1, grid.time(k as u64), h);
            }
        }
        let d_phi_m = a.zip(hover_amplitude).map(|(a, b)| a - b);
        if k == 0 {
            samples.push(sample(0.0, &x, &u, d_phi_m));
            plant.sampled(0.0, &x, &u);
        }
        let t1 = grid.time(k as u64 + 1);
        let stepped = stepper.step(&|t, y| plant.rhs(t, y, &u));
        if let Err(e) = crate::flight::scenario::upright(stepped, op.state[2], t1) {
            diverged = Some(e);
            break;
        }
        limits.record(&mut sat, &u, grid.time(k as u64), h);
        let next = stepper.state();
        tail.add(k + 1, &std::array::from_fn::<f64, 4, _>(|i| next[i] - op.state[i]));
        if (k + 1) % s.decimate == 0 || k + 1 == n {
            let x = *stepper.state();
            samples.push(sample(t1, &x, &u, d_phi_m));
            plant.sampled(t1, &x, &u);
        }
    }
    let end = *stepper.state();
    if diverged.is_none() {
        // Close the last interval, so that a run of whole update intervals leaves the controller at the
        // state its next update starts from.
        ap.close(n as u64, &body(&end));
    }
    let final_mean = if diverged.is_none() { tail.mean() } else { None };
    let run = ClosedLoopRun {
        fidelity: Fidelity::Periodic,
        samples,
        diverged,
        saturation: sat,
        amplitude_saturation: amp_sat,
        limits: *ap.limits(),
        final_mean,
    };
    Ok((run, end))
}

/// Flies `controller` on the time-periodic `plant` (which may be another model than the controller's)
/// with the step `s.references`, from `s.start` or, if `None`, the plant's own exact hover orbit (so a run
/// with no command starts, and stays, in hover; the controller's when it was designed on this plant). Samples are deviations from the controller's operating
/// point. [`Scenario::update`] applies to [`Feedback::Continuous`] only.
pub fn fly(plant: &Plant, controller: &HoverController, s: &Scenario) -> Result<ClosedLoopRun> {
    let n = crate::flight::scenario::validate(s, plant.period())?;
    if controller.hover.map.steps_per_beat != s.steps_per_beat {
        return Err(Error::BadSetting {
            name: "steps_per_beat",
            value: s.steps_per_beat as f64,
            expected: "must equal the steps per beat the controller's exact hover was computed with",
        });
    }
    let start = match s.start {
        Some(x) => {
            crate::model::dynamics::validate_state(&x)?;
            x
        }
        // The controller's own plant: its exact hover is already known.
        None if controller.design == (*plant.params(), plant.model()) => controller.hover.map.start,
        None => beatmap::hover(plant, s.steps_per_beat)?.map.start,
    };
    let start = &start;
    let op = controller.operating_point();
    match controller.feedback {
        Feedback::Continuous => {
            let avg = Averaged::first(plant.clone());
            let s = Scenario { limits: s.limits.within(&controller.limits), start: Some(*start), ..*s };
            run_closed_loop(Fidelity::Periodic, &avg, &controller.continuous.plant, &controller.continuous, &s)
        }
        Feedback::BeatMap | Feedback::BeatMean | Feedback::BeatMapAmplitude => {
            let mut ap = Autopilot::new(controller, &s.limits, s.references)?;
            run_sampled(plant, &mut ap, &op, start, s, n)
        }
    }
}

/// A closed-loop beat map on the stacked state.
pub(crate) type BeatFn<'a> = dyn Fn(&[f64]) -> Result<Vec<f64>> + 'a;

/// The closed loop's Floquet multipliers at hover.
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopFloquet {
    /// Feedback kind.
    pub feedback: Feedback,
    /// Dimension of the closed-loop beat map (plant, integrators, filter memory).
    pub dimension: usize,
    /// Multipliers `(re, im)`, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    /// Largest modulus: below 1 the periodic closed loop is asymptotically stable.
    pub spectral_radius: f64,
    /// The dominant exponents `ln μ / T` (at most 8), sorted as poles.
    pub exponents: Vec<Pole>,
    /// Plant state at mid-downstroke on the closed-loop periodic orbit.
    pub orbit_start: State,
}

/// Floquet multipliers of the periodic closed loop of `controller` flying its own design plant in hover:
/// the eigenvalues of the Jacobian of the closed-loop beat map (plant state at mid-downstroke plus every
/// controller state) at its fixed point, by central differences of one simulated beat with no command
/// limits. Fails when the closed loop has no periodic orbit near the hover.
pub fn closed_loop_floquet(plant: &Plant, controller: &HoverController) -> Result<ClosedLoopFloquet> {
    let n = controller.hover.map.steps_per_beat;
    let period = plant.period();
    let x0 = controller.hover.map.start;
    let wide = ControlLimits { lower: [-10.0; 3], upper: [10.0; 3] };
    let flight = Scenario { steps_per_beat: n, decimate: n, limits: wide, ..Scenario::step([0.0; 3], period) };
    // The beat map on the stacked state [x; controller state].
    let (map, rest): (Box<BeatFn>, Vec<f64>) = match controller.feedback {
        Feedback::Continuous => {
            let avg = Averaged::first(plant.clone());
            let servo = &controller.continuous;
            let f = move |v: &[f64]| {
                let x: [f64; 7] = std::array::from_fn(|i| v[i]);
                crate::flight::scenario::closed_loop_beat(&avg, servo, &wide, &x, n).map(|y| y.to_vec())
            };
            (Box::new(f), vec![0.0; 3])
        }
        Feedback::BeatMap | Feedback::BeatMean | Feedback::BeatMapAmplitude => {
            let template = Autopilot::new(controller, &wide, [0.0; 3])?;
            let rest = template.core_state();
            let f = move |v: &[f64]| {
                let mut ap = template.clone();
                ap.set_core_state(&v[4..]);
                ap.start_interval();
                let x0: State = std::array::from_fn(|i| v[i]);
                let op = Trim { state: [0.0, 0.0, x0[2], 0.0], controls: [0.0; 3], residual: 0.0, iterations: 0 };
                let run = run_sampled(plant, &mut ap, &op, &x0, &flight, n)?;
                if let Some(e) = run.diverged {
                    return Err(e);
                }
                let last = run.samples.last().ok_or(Error::Numerical("empty beat"))?;
                let mut out: Vec<f64> = (0..4).map(|i| last.x[i] + op.state[i]).collect();
                out.extend(ap.core_state());
                Ok(out)
            };
            (Box::new(f), rest)
        }
    };
    let mut v: Vec<f64> = x0.to_vec();
    v.extend_from_slice(&rest);
    let dim = v.len();
    // The closed-loop periodic orbit: for the sampled kinds the open-loop hover orbit with the controller
    // at rest is one (the commands are then the hover controls); the continuous servo feeds the ripple
    // back, so its closed-loop orbit is another, found by Newton on the stacked beat map.
    let (v, multipliers) = fixed_point_multipliers(&map, v)?;
    let spectral_radius = multipliers.first().map_or(0.0, |m| m.0.hypot(m.1));
    let exponents = crate::analysis::numeric::exponents_of(&multipliers[..multipliers.len().min(8)], period);
    Ok(ClosedLoopFloquet {
        feedback: controller.feedback,
        dimension: dim,
        multipliers,
        spectral_radius,
        exponents,
        orbit_start: std::array::from_fn(|i| v[i]),
    })
}

/// A fixed point and the multipliers `(re, im)` there.
pub(crate) type FixedPoint = (Vec<f64>, Vec<(f64, f64)>);

/// The fixed point of a stacked closed-loop beat map near `v` (Newton, the Jacobian by central differences
/// refreshed every iteration) and the eigenvalues of the map's Jacobian there, largest modulus first: the
/// closed-loop Floquet analysis of any plant flown by a sampled or continuous controller.
pub(crate) fn fixed_point_multipliers(map: &BeatFn, v: Vec<f64>) -> Result<FixedPoint> {
    use crate::analysis::shooting::{newton, Newton, Root};
    let jacobian = |v: &[f64]| crate::analysis::numeric::central_jacobian(map, v, |_, x| 1e-6 * (1.0 + x.abs()));
    let o = Newton {
        max_iterations: 12,
        tolerance: 1e-10,
        accept: 1e-8,
        chord: false,
        jacobian_at_solution: true,
        singular: "closed-loop beat map has a multiplier at 1",
        not_converged: "no closed-loop periodic orbit near the hover",
    };
    let sol = newton(map, &jacobian, Root::FixedPoint, v, &o)?;
    let jac = sol.jacobian.ok_or(Error::Numerical("no monodromy at the closed-loop orbit"))?;
    let mut multipliers = crate::analysis::numeric::eigenvalues(&jac)?;
    crate::analysis::numeric::sort_multipliers(&mut multipliers);
    Ok((sol.z, multipliers))
}
