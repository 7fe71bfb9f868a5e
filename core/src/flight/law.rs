//! The control law a closed loop flies, behind one interface: it observes the state at RK4 grid points,
//! updates on its own schedule, and its memory can be saved and restored. The closed-loop runner
//! ([`crate::flight::run`]), the FMUs and the service drive it the same way.
//!
//! Two laws: the continuous LQ servo ([`Continuous`]) and the beat-synchronous sampled controllers
//! ([`Autopilot`]: beat map, beat map with amplitude, beat mean).

use crate::control::ServoDesign;
use crate::error::{Error, Result};
use crate::flight::autopilot::Autopilot;
use crate::flight::controller::{Controller, Feedback};
use crate::flight::scenario::{integrator_rate, servo_command, ControlLimits, ControlUpdate};
use crate::model::dynamics::State;
use crate::model::params::Controls;

/// The continuous LQ servo `u = u* − K_x δx − K_z z`, `ż = r − C δx` (directional anti-windup).
#[derive(Debug, Clone)]
pub struct Continuous {
    /// The design (its operating point: the averaged trim or the exact hover).
    pub design: ServoDesign,
    /// Command limits.
    pub limits: ControlLimits,
    /// Step references `[u, w, θ]`.
    pub references: [f64; 3],
    /// When the command is recomputed. At every stage the integrators are states of the integrated system
    /// (the runner's `PerStage` plant), and `z` here is unused; once a step they are
    /// here, advanced by forward Euler from the step's start.
    pub update: ControlUpdate,
    /// The integrators, for [`ControlUpdate::Step`].
    pub z: [f64; 3],
}

/// A control law on the RK4 grid.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per run or instance; boxing would buy nothing
pub enum Law {
    /// The continuous LQ servo.
    Continuous(Continuous),
    /// A beat-map or beat-mean controller about the exact hover.
    Sampled(Autopilot),
}

impl Law {
    /// The law that flies `controller` within `limits` (intersected with the controller's own) with
    /// references `references`; the continuous servo updates as `update` says.
    pub fn of(
        controller: &Controller,
        limits: &ControlLimits,
        references: [f64; 3],
        update: ControlUpdate,
    ) -> Result<Law> {
        let continuous = |design: &ServoDesign, own: &ControlLimits| {
            Law::Continuous(Continuous {
                design: design.clone(),
                limits: limits.within(own),
                references,
                update,
                z: [0.0; 3],
            })
        };
        Ok(match controller {
            Controller::Hover(c) if c.feedback == Feedback::Continuous => continuous(&c.continuous, &c.limits),
            Controller::Hover(c) => Law::Sampled(Autopilot::new(c, limits, references)?),
            Controller::Averaged(d) => continuous(d, &ControlLimits::default()),
        })
    }

    /// Observes the integrated state `x` at grid point `k` (the body's first, then, for the continuous servo
    /// updated per stage, its integrators) and advances the law over the step of `h` (s) that follows;
    /// returns the command to hold over it and whether any command is on its limit. A sampled law updates
    /// when an update is due (points must come in increasing order); the continuous servo updated once a
    /// step advances its integrators by forward Euler from `x`.
    pub fn update(&mut self, k: u64, x: &[f64], h: f64) -> (Controls, bool) {
        match self {
            Law::Continuous(c) => {
                let out = c.command(x);
                if c.update == ControlUpdate::Step {
                    let r = integrator_rate(&c.design, &c.limits, &c.references, &body(x), &c.z);
                    for i in 0..3 {
                        c.z[i] += h * r[i];
                    }
                }
                out
            }
            Law::Sampled(ap) => ap.observe(k, &body(x)),
        }
    }

    /// What the law outputs at state `x` between updates: the continuous servo's command there, the
    /// sampled law's held command. Changes nothing.
    pub fn output(&self, x: &[f64]) -> (Controls, bool) {
        match self {
            Law::Continuous(c) => c.command(x),
            Law::Sampled(ap) => ap.held(),
        }
    }

    /// What [`Law::update`] would return at grid point `k` with references `references`, without changing
    /// the law (what a read of an FMU's command outputs reports). At a sampled law's update instant a copy
    /// observes.
    pub fn peek(&self, k: u64, x: &[f64], references: [f64; 3]) -> (Controls, bool) {
        match self {
            Law::Continuous(c) => c.command(x),
            Law::Sampled(ap) => ap.held_at(k).unwrap_or_else(|| {
                let mut copy = ap.clone();
                copy.set_references(references);
                copy.observe(k, &body(x))
            }),
        }
    }

    /// The end of a run at grid point `k` with state `x`: a sampled law closes its interval, so that a run
    /// of whole update intervals leaves it at the state its next update starts from.
    pub fn finish(&mut self, k: u64, x: &[f64]) {
        if let Law::Sampled(ap) = self {
            ap.close(k, &body(x));
        }
    }

    /// The flap amplitude the law commands (rad), for the amplitude servo; `None` otherwise.
    pub fn amplitude(&self) -> Option<f64> {
        match self {
            Law::Continuous(_) => None,
            Law::Sampled(ap) => ap.amplitude(),
        }
    }

    /// The command limits in force.
    pub fn limits(&self) -> &ControlLimits {
        match self {
            Law::Continuous(c) => &c.limits,
            Law::Sampled(ap) => ap.limits(),
        }
    }

    /// The step references `[u, w, θ]` (deviations from the operating point).
    pub fn set_references(&mut self, r: [f64; 3]) {
        match self {
            Law::Continuous(c) => c.references = r,
            Law::Sampled(ap) => ap.set_references(r),
        }
    }

    /// The operating point's controls (the trim the commands deviate from).
    pub fn trim_controls(&self) -> Controls {
        match self {
            Law::Continuous(c) => c.design.plant.operating_point.controls,
            Law::Sampled(ap) => ap.trim_controls(),
        }
    }

    /// RK4 grid steps between updates (1 for the continuous servo).
    pub fn every(&self) -> u64 {
        match self {
            Law::Continuous(_) => 1,
            Law::Sampled(ap) => ap.every(),
        }
    }

    /// Whether observing every `m` grid steps keeps the update schedule (always for the continuous servo,
    /// which updates wherever it observes).
    pub fn on_schedule(&self, m: u64) -> bool {
        match self {
            Law::Continuous(_) => true,
            Law::Sampled(ap) => ap.on_schedule(m),
        }
    }

    /// The law's memory, flattened (saved FMU state, the closed-loop beat map).
    pub fn state(&self) -> Vec<f64> {
        match self {
            Law::Continuous(c) => c.z.to_vec(),
            Law::Sampled(ap) => ap.state(),
        }
    }

    /// The memory that determines the future commands at an update point (the integrators; for the
    /// beat-mean law also its window): the controller's part of a closed-loop beat map's state.
    pub fn core_state(&self) -> Vec<f64> {
        match self {
            Law::Continuous(c) => c.z.to_vec(),
            Law::Sampled(ap) => ap.core_state(),
        }
    }

    /// Restores [`Law::state`], every field checked (the integrators finite; the sampled law's memory as
    /// [`Autopilot::set_state`] checks it). On refusal nothing changes.
    pub fn set_state(&mut self, s: &[f64]) -> Result<()> {
        match self {
            Law::Continuous(c) if s.len() == 3 && s.iter().all(|v| v.is_finite()) => {
                c.z.copy_from_slice(s);
                Ok(())
            }
            Law::Continuous(_) => Err(Error::Setting { name: "servo state", expected: "its 3 finite integrators" }),
            Law::Sampled(ap) => ap.set_state(s),
        }
    }
}

impl Continuous {
    /// The command at the integrated state `x` (integrators from `x[4..7]` when updated per stage).
    #[inline]
    fn command(&self, x: &[f64]) -> (Controls, bool) {
        let z = match self.update {
            ControlUpdate::Stage => [x[4], x[5], x[6]],
            ControlUpdate::Step => self.z,
        };
        servo_command(&self.design, &self.limits, &body(x), &z)
    }
}

/// The body state `[u, w, θ, q]`: the first four components.
#[inline]
fn body(x: &[f64]) -> State {
    [x[0], x[1], x[2], x[3]]
}
