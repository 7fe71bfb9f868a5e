//! The controllers of hover flight about the exact hover: which feedback ([`Feedback`]), the designed
//! servos and their limits ([`HoverController`], [`design_hover`]).
//!
//! Three kinds of feedback, each about the controller model's exact hover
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

use crate::analysis::averaging::{Averaged, Coordinates};
use crate::analysis::beatmap::{self, ExactHover};
use crate::analysis::envelope::LiftPeak;
use crate::analysis::linearize::{linearize, StateSpace};
use crate::analysis::trim::Trim;
use crate::control::{design_beat_servo, design_servo, BeatServo, ServoDesign, Weights};
use crate::error::Result;
use crate::flight::scenario::ControlLimits;
use crate::model::dynamics::{Model, Plant, State};
use crate::model::params::Params;
use serde::{Deserialize, Serialize};

/// How the measured state reaches the servo.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Feedback {
    /// The instantaneous state, at every RK4 stage (the thesis's servo).
    Continuous,
    /// The mean over the last wing beat, delay-compensated, sampled 10 times per beat (`M`, the largest
    /// divisor of the steps per beat up to 10).
    BeatMean,
    /// The discrete LQ servo on the beat-to-beat map, once per beat.
    #[default]
    BeatMap,
    /// The same with the flap amplitude `φ_m` as a fourth control, within 30° to 70° (`AMPLITUDE_LIMITS`).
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

/// A designed controller.
#[derive(Debug, Clone)]
pub enum Controller {
    /// About the exact hover: the continuous, beat-mean and beat-map servos and the limits; its feedback
    /// says which flies.
    Hover(Box<HoverController>),
    /// The thesis's continuous LQ servo on the averaged linearisation about the averaged trim.
    Averaged(Box<ServoDesign>),
}

impl Controller {
    /// The averaged design, or why not.
    pub fn into_averaged(self) -> Result<ServoDesign> {
        match self {
            Controller::Averaged(d) => Ok(*d),
            Controller::Hover(_) => Err(crate::Error::Setting { name: "feedback", expected: "the averaged design" }),
        }
    }

    /// The design about the exact hover, or why not.
    pub fn into_hover(self) -> Result<HoverController> {
        match self {
            Controller::Hover(c) => Ok(*c),
            Controller::Averaged(_) => {
                Err(crate::Error::Setting { name: "feedback", expected: "a design about the exact hover" })
            }
        }
    }
}

/// Designs all three servos for `plant` with `w`: the exact hover at `steps_per_beat`, the averaged
/// linearisation (first order, about the averaged trim) moved to that operating point, and the beat-map
/// servo.
pub fn design_hover(plant: &Plant, w: &Weights, feedback: Feedback, steps_per_beat: usize) -> Result<HoverController> {
    design_hover_in(plant, w, feedback, steps_per_beat, Coordinates::Velocity)
}

/// [`design_hover`] with the continuous servo designed on the averaged linearisation in `averaging`.
pub fn design_hover_in(
    plant: &Plant,
    w: &Weights,
    feedback: Feedback,
    steps_per_beat: usize,
    averaging: Coordinates,
) -> Result<HoverController> {
    let avg = Averaged::first(plant.clone()).with_coordinates(averaging)?;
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
