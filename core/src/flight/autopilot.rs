//! The beat-synchronous controllers as sampled systems ([`Autopilot`]): the beat-map and beat-mean laws of
//! [`crate::flight::controller`], observing the plant on the RK4 grid and holding their command between
//! updates.

use crate::control::{BeatServo, ServoDesign};
use crate::error::{Error, Result};
use crate::flight::controller::{Feedback, HoverController, AMPLITUDE_LIMITS};
use crate::flight::scenario::ControlLimits;
use crate::model::dynamics::State;
use crate::model::params::Controls;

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
/// [`Feedback::BeatMean`]). The one implementation of both laws, used by [`crate::flight::hover::fly`], the closed-loop Floquet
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
    /// The design model's hover controls (the trim the commands deviate from).
    trim: Controls,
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
            trim: c.hover.controls,
            amplitude: (c.feedback == Feedback::BeatMapAmplitude).then_some(c.beat_amplitude.map.flap_amplitude),
            clamped: false,
        })
    }

    /// The flap amplitude the servo holds (rad), for the amplitude servo; `None` otherwise.
    pub fn amplitude(&self) -> Option<f64> {
        self.amplitude
    }

    /// The held command and whether it is clamped.
    pub fn held(&self) -> (Controls, bool) {
        (self.held, self.clamped)
    }

    /// The design model's hover controls.
    pub fn trim_controls(&self) -> Controls {
        self.trim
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
