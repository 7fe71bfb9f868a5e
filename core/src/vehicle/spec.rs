//! A closed-loop scenario and its controller, described, and the run from that description: the
//! orchestration every adapter (the CLI, the gRPC service, the FMUs, the Python package) runs, so a
//! scenario means the same run everywhere. (The plant itself is built by [`crate::vehicle::factory`].)

use crate::analysis::averaging::{Averaged, Coordinates};
use crate::analysis::linearize::{linearize, StateSpace};
use crate::analysis::trim::{trim, Trim};
use crate::control::design::design_for_crossover;
use crate::control::{design_servo, Weights};
use crate::error::Result;
use crate::flight::fidelity::Fidelity;
use crate::flight::hover::{design_hover, design_hover_in, fly, Feedback, HoverController};
use crate::flight::run::run_closed_loop;
use crate::flight::scenario::{ClosedLoopRun, Scenario};
use crate::model::dynamics::{Model, Plant};
use crate::model::params::Params;
use crate::{control::flap_loop::FlapLoop, model::model3::Actuator};

/// A closed-loop scenario, fully described.
#[derive(Debug, Clone)]
pub struct ClosedLoopSpec {
    /// The model flown (Model 2's equations for Model 3, with `model3` set).
    pub model: Model,
    /// Parameters.
    pub params: Params,
    /// The model the servo is designed on.
    pub controller_model: Model,
    /// LQ weights.
    pub weights: Weights,
    /// Which model integrates.
    pub fidelity: Fidelity,
    /// The commands, duration and settings.
    pub scenario: Scenario,
    /// Fly the periodic model about the exact hover with this feedback (`None`: the averaged trim).
    pub exact: Option<Feedback>,
    /// Model 3: its drive's rotor ratio and quality factor, and the inner loop's bandwidth (multiple of ω).
    pub model3: Option<[f64; 3]>,
    /// The parameters the servo is designed on, when they differ from the flown vehicle's (a robustness
    /// run: the nominal design flown on a perturbed vehicle, which starts on its own exact hover orbit, so a
    /// vehicle without one fails with [`crate::Error::NoHoverOrbit`]).
    pub design_params: Option<Params>,
    /// The coordinates the averaged model is averaged in: the averaged design's model, the averaged and
    /// linear fidelities, and the averaged trim a periodic run starts on.
    pub averaging: Coordinates,
    /// Gusts and turbulence the flown vehicle meets (on top of the steady wind of its parameters; the
    /// controller is designed without them). The periodic fidelity only.
    pub wind: Option<std::sync::Arc<crate::model::wind::Wind>>,
}

impl ClosedLoopSpec {
    /// The vehicle flown: its parameters' plant in the spec's gusts and turbulence.
    pub fn flown_plant(&self) -> Result<Plant> {
        let p = Plant::new(self.params, self.model)?;
        Ok(match &self.wind {
            Some(w) => p.with_wind(w.clone()),
            None => p,
        })
    }

    /// The parameters the servo of Models 1–2 is designed on: in still air, always. The wind, steady or not,
    /// is the air the vehicle flies in, which the controller does not know; its integrators take a steady
    /// wind out. (Model 3's hierarchical design is about its own hover, steady wind included:
    /// [`Model3Flight::fly`].)
    pub fn design(&self) -> Params {
        let mut p = self.design_params.unwrap_or(self.params);
        p.vehicle.wind_horizontal = 0.0;
        p.vehicle.wind_vertical = 0.0;
        p
    }
}

impl ClosedLoopSpec {
    /// Model 3's rules, once for every adapter: it flies its time-periodic model from its exact hover,
    /// under a beat-synchronous outer loop designed on Model 2 (its body).
    pub fn check(&self) -> Result<()> {
        let refuse = |name, expected| Err(crate::Error::Setting { name, expected });
        if self.wind.is_some() && self.fidelity != Fidelity::Periodic {
            return refuse("wind", "gusts and turbulence act on the time-periodic models only");
        }
        if self.model3.is_none() {
            return Ok(());
        }
        if self.fidelity != Fidelity::Periodic || self.exact.is_none() {
            return refuse("fidelity", "Model 3 flies its time-periodic model from its exact hover only");
        }
        if self.exact == Some(Feedback::Continuous) {
            return refuse("feedback", "Model 3's outer loop is beat-map, beat-mean or beat-map-amplitude");
        }
        if self.model != Model::M2 || self.controller_model != Model::M2 {
            return refuse("controller_model", "Model 3's body and outer-loop design model are Model 2");
        }
        Ok(())
    }
}

/// Runs `sp` (checked by [`ClosedLoopSpec::check`]): the run and the controller's operating point.
pub fn run_spec(sp: &ClosedLoopSpec) -> Result<(ClosedLoopRun, Trim)> {
    sp.check()?;
    if let (Some(m3), Some(fb)) = (sp.model3, sp.exact) {
        return run_model3(sp, m3, fb);
    }
    let feedback = if sp.fidelity == Fidelity::Periodic { sp.exact } else { None };
    let design = ControllerSpec {
        params: sp.design(),
        model: sp.controller_model,
        weights: sp.weights,
        feedback,
        steps_per_beat: sp.scenario.steps_per_beat,
        crossover: None,
        averaging: sp.averaging,
    };
    match design_controller(&design)? {
        Controller::Hover(c) => Ok((fly(&sp.flown_plant()?, &c, &sp.scenario)?, c.operating_point())),
        Controller::Averaged(d) => {
            let plant = flown_in(sp.params, sp.model, sp.averaging)?;
            // The averaged field has no time: the gusts reach the periodic model inside it only.
            let avg = Averaged::first(sp.flown_plant()?).with_coordinates(sp.averaging)?;
            let r = run_closed_loop(sp.fidelity, &avg, &plant.linear, &d, &sp.scenario)?;
            Ok((r, d.plant.operating_point))
        }
    }
}

/// What flies a vehicle, described: the design model and its parameters, the LQ weights, and the
/// feedback about the exact hover (`None`: the thesis's continuous servo about the averaged trim).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerSpec {
    /// The parameters the controller is designed on.
    pub params: Params,
    /// The model it is designed on (Model 3's outer loop: Model 2).
    pub model: Model,
    /// LQ weights.
    pub weights: Weights,
    /// The feedback about the exact hover, or `None` for the averaged design.
    pub feedback: Option<Feedback>,
    /// RK4 steps per wing beat of the exact hover and the beat map.
    pub steps_per_beat: usize,
    /// For the averaged design: the input crossover (rad/s) to match, the weights searched for the best
    /// minimum damping there (at least [`MIN_DAMPING`]); `None`: the weights as given.
    pub crossover: Option<f64>,
    /// The coordinates of the averaged linearisation the continuous servo is designed on.
    pub averaging: Coordinates,
}

/// The least minimum damping a design matched to a crossover may have.
pub const MIN_DAMPING: f64 = 0.5;

pub use crate::flight::controller::Controller;

impl ControllerSpec {
    /// The thesis's continuous servo on `model`'s averaged hover linearisation with `weights`.
    pub fn averaged(params: Params, model: Model, weights: Weights) -> Self {
        ControllerSpec {
            params,
            model,
            weights,
            feedback: None,
            steps_per_beat: 100,
            crossover: None,
            averaging: Coordinates::Velocity,
        }
    }
}

/// Designs the controller `spec` describes: the one place where a controller is designed for a run. A
/// design is a pure function of its spec, and studies fly the same design many times (the gust study's
/// searches, a robust Monte Carlo's nominal design), so the last [`KEPT_DESIGNS`] designs of the process are
/// kept and handed out again for a spec equal to the bit.
pub fn design_controller(spec: &ControllerSpec) -> Result<Controller> {
    // `{:?}` of the spec tells every f64 apart to the bit (it prints -0.0, and the shortest decimal that
    // reads back the same number), so a kept design is only reused for the very same inputs.
    let key = format!("{spec:?}");
    let kept = || DESIGNS.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if let Some((_, c)) = kept().iter().find(|(k, _)| *k == key) {
        return Ok(c.clone());
    }
    let c = design_afresh(spec)?;
    let mut designs = kept();
    if designs.len() == KEPT_DESIGNS {
        designs.remove(0);
    }
    designs.push((key, c.clone()));
    Ok(c)
}

/// How many designs [`design_controller`] keeps.
pub const KEPT_DESIGNS: usize = 8;

/// The designs kept, oldest first, by their spec's `{:?}`.
static DESIGNS: std::sync::Mutex<Vec<(String, Controller)>> = std::sync::Mutex::new(Vec::new());

fn design_afresh(spec: &ControllerSpec) -> Result<Controller> {
    Ok(match spec.feedback {
        Some(_) if spec.crossover.is_some() => {
            return Err(crate::Error::Setting {
                name: "crossover",
                expected: "a crossover for the averaged design (the designs about the exact hover take weights)",
            })
        }
        Some(fb) => Controller::Hover(Box::new(design_hover_in(
            &Plant::new(spec.params, spec.model)?,
            &spec.weights,
            fb,
            spec.steps_per_beat,
            spec.averaging,
        )?)),
        None => {
            let linear = flown_in(spec.params, spec.model, spec.averaging)?.linear;
            Controller::Averaged(Box::new(match spec.crossover {
                Some(wc) => design_for_crossover(&linear, &spec.weights, wc, MIN_DAMPING)?,
                None => design_servo(&linear, &spec.weights)?,
            }))
        }
    })
}

/// Model 3 flown by the hierarchical controller from its own hover (what `hawkmoth model3` runs).
fn run_model3(sp: &ClosedLoopSpec, drive: [f64; 3], fb: Feedback) -> Result<(ClosedLoopRun, Trim)> {
    let v = Model3Flight::build(sp.params, drive, &sp.weights, fb, sp.scenario.steps_per_beat)?;
    Ok((v.fly(&sp.scenario, sp.wind.as_ref())?.0, v.outer.operating_point()))
}

/// Model 3 and its hierarchical controller (Fig. 5.32), built by its rules: a resonant drive, the inner
/// flap loop, the sampled outer loop designed on Model 2 (Model 3 with a perfect inner loop) about Model
/// 2's exact hover, and Model 3's own hover orbit found from it, where every run starts.
pub struct Model3Flight {
    /// The vehicle with its drive.
    pub plant: crate::model::model3::Plant3,
    /// The inner flap loop.
    pub inner_loop: FlapLoop,
    /// The outer loop.
    pub outer: HoverController,
    /// Model 3's hover with the inner loop closed.
    pub hover: crate::flight::model3::Hover3,
}

impl Model3Flight {
    /// Builds it: the drive's rotor ratio and quality factor and the inner loop's bandwidth (multiple of
    /// ω) in `drive`, the outer loop's weights and (sampled) feedback, the grid.
    pub fn build(
        params: Params,
        [ratio, quality, bandwidth]: [f64; 3],
        weights: &Weights,
        feedback: Feedback,
        steps_per_beat: usize,
    ) -> Result<Self> {
        use crate::{flight::model3 as drive, model::model3::Plant3};
        if feedback == Feedback::Continuous {
            return Err(crate::Error::Setting {
                name: "feedback",
                expected: "Model 3's outer loop is beat-map, beat-mean or beat-map-amplitude",
            });
        }
        let plant = Plant3::new(params, Actuator::resonant(&params, ratio, quality)?)?;
        let inner_loop = FlapLoop::design(&plant, bandwidth * params.stroke.omega())?;
        let outer = design_hover(plant.body(), weights, feedback, steps_per_beat)?;
        let hover = drive::hover3_from(&plant, &inner_loop, &outer.hover)?;
        Ok(Model3Flight { plant, inner_loop, outer, hover })
    }

    /// Flies scenario `s` from the hover, through `wind` (gusts, turbulence) if given: the run and the motor
    /// torque per wing at each sample (N m). The design and the hover it starts from are those of the
    /// parameters, their steady wind included (Model 3's hierarchical design is about its own hover).
    pub fn fly(
        &self,
        s: &Scenario,
        wind: Option<&std::sync::Arc<crate::model::wind::Wind>>,
    ) -> Result<(ClosedLoopRun, Vec<f64>)> {
        let (lp, outer, start) = (&self.inner_loop, &self.outer, &self.hover.start);
        match wind {
            Some(w) => crate::flight::model3::fly3(&self.plant.clone().with_wind(w.clone()), lp, outer, start, s),
            None => crate::flight::model3::fly3(&self.plant, lp, outer, start, s),
        }
    }
}

/// A plant to fly: its averaged field and its own linearisation at hover.
pub struct Flown {
    /// Averaged field (and the time-periodic plant inside).
    pub avg: Averaged,
    /// Linearisation about its hover trim.
    pub linear: StateSpace,
}

/// Trims and linearises a plant at hover (first order, the thesis's coordinates).
pub fn flown(params: Params, model: Model) -> Result<Flown> {
    flown_in(params, model, Coordinates::Velocity)
}

/// [`flown`], averaged in `averaging`.
pub fn flown_in(params: Params, model: Model, averaging: Coordinates) -> Result<Flown> {
    let avg = Averaged::first(Plant::new(params, model)?).with_coordinates(averaging)?;
    let t = trim(&avg, 0.0)?;
    let linear = linearize(&avg, &t);
    Ok(Flown { avg, linear })
}
