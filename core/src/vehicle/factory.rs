//! The one factory from a plant's description to what an open-loop run, a session or an FMU steps: the
//! model, its operating point, where it starts and the inputs that hold it there. Every adapter builds
//! through [`build`], so the same description starts the same vehicle at the same state everywhere.
//!
//! The rules, once:
//! - **Exact start** (the default everywhere): the exact periodic hover orbit of the time-periodic model
//!   (or its forward-flight orbit at a speed), started at its mid-downstroke state, at its controls. Held
//!   at those inputs the vehicle stays on the orbit.
//! - **Averaged start** (the thesis's way): the first-order averaged trim, and the periodic model started
//!   at the point of the averaged orbit through it at `t = 0` ([`Averaged::periodic_start`]), so the
//!   run's beat means start on the trim rather than an `O(1/ω)`-offset guiding centre. The closed-loop
//!   runner starts the same way.
//! - **Model 3** runs from Model 2's exact hover only: driven by its hinge torque about a hover
//!   feedforward ([`DrivenPlant`]), or with its inner flap loop closed ([`Closed`]) on the hover of the
//!   8-state loop.

use crate::analysis::averaging::Averaged;
use crate::analysis::beatmap::{exact_level_flight, hover, hover_trim};
use crate::analysis::driven::DrivenPlant;
use crate::analysis::linearize::linearize;
use crate::analysis::trim::{trim, Trim};
use crate::control::flap_loop::{Closed, FlapLoop};
use crate::error::{Error, Result};
use crate::flight::fidelity::Fidelity;
use crate::flight::model3::hover3;
use crate::flight::open_loop::simulate;
use crate::integrate::sampled::{SimSettings, Trajectory};
use crate::model::dynamics::{Model, Plant, State};
use crate::model::model3::{Actuator, Plant3};
use crate::model::params::Params;
use crate::model::periodic::Periodic;
use std::sync::Arc;

/// Where a run of the time-periodic model starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Start {
    /// On the exact periodic orbit at its controls: the vehicle hovers (a run with no command stays in
    /// hover; `exact`, its older name, is read too).
    #[default]
    #[serde(rename = "periodic", alias = "exact")]
    #[cfg_attr(feature = "clap", value(name = "periodic", alias = "exact"))]
    Exact,
    /// On the first-order averaged trim, as the thesis (Model 2 then sinks).
    Averaged,
}

// One name for the exact periodic hover on every surface: "periodic", as the gRPC `TRIM_KIND_PERIODIC`
// and `hawkmoth trim --periodic` (the older "exact" is still read).
crate::names::named!(Start, "trim", [Exact = "periodic" | "exact", Averaged = "averaged"]);

/// How Model 3's flap is driven.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Flap {
    /// By the hinge torque beyond a hover feedforward (inputs `[d_hinge_torque, alpha_m, alpha_0]`).
    Torque,
    /// By the inner flap loop tracking the stroke (inputs the stroke controls `[phi_0, alpha_m, alpha_0]`).
    InnerLoop,
}

/// A plant to step, described.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantSpec {
    /// The vehicle.
    pub params: Params,
    /// Model 1 or 2 (Model 3's body is Model 2's, whatever this says).
    pub model: Model,
    /// Model 3: its drive and how the flap is driven.
    pub model3: Option<(Actuator, Flap)>,
    /// Where it starts.
    pub start: Start,
    /// Forward speed of the operating point (m/s); Model 3 hovers only.
    pub speed: f64,
    /// RK4 steps per wing beat of the grid the exact orbits are found on.
    pub steps_per_beat: usize,
}

/// What [`build`] gives: the model, its operating point, its start and the inputs that hold it.
#[derive(Debug, Clone)]
pub struct Built {
    /// The model, as every stepper takes it.
    pub plant: Arc<dyn Periodic>,
    /// The operating point: beat-mean state and stroke controls.
    pub operating_point: Trim,
    /// The full state at `t = 0`, in the model's declared order.
    pub start: Vec<f64>,
    /// The inputs that hold the operating point, in the model's declared order.
    pub hold: Vec<f64>,
}

/// Builds the plant `spec` describes (see the module's rules).
pub fn build(spec: &PlantSpec) -> Result<Built> {
    crate::model::limits::check_steps_per_beat(spec.steps_per_beat)?;
    let speed = crate::analysis::trim::check_speed(spec.speed)?;
    let n = spec.steps_per_beat;
    if let Some((actuator, flap)) = spec.model3 {
        if spec.start != Start::Exact || speed != 0.0 {
            return Err(Error::Setting {
                name: "start",
                expected: "Model 3 runs from Model 2's exact hover only (start exact, speed 0)",
            });
        }
        let body = Plant::new(spec.params, Model::M2)?;
        return match flap {
            Flap::Torque => {
                let h = hover(&body, n)?;
                let dp = DrivenPlant::new(&spec.params, &actuator, &h)?;
                let (start, u) = (dp.start().to_vec(), dp.hover_input());
                Ok(Built {
                    plant: Arc::new(dp),
                    operating_point: hover_trim(&h),
                    start,
                    hold: vec![0.0, u.alpha_m, u.alpha_0],
                })
            }
            Flap::InnerLoop => {
                let p3 = Plant3::new(spec.params, actuator)?;
                let inner = FlapLoop::design_default(&p3)?;
                let h3 = hover3(&p3, &inner, n)?;
                let m = h3.beat_mean;
                let op = Trim { state: [m[0], m[1], m[2], m[3]], controls: h3.controls, residual: 0.0, iterations: 0 };
                Ok(Built {
                    plant: Arc::new(Closed { plant: p3, inner }),
                    operating_point: op,
                    start: h3.start.to_vec(),
                    hold: h3.controls.to_vec(),
                })
            }
        };
    }
    let body = Plant::new(spec.params, spec.model)?;
    let (operating_point, start) = match spec.start {
        Start::Exact => {
            let h = exact_level_flight(&body, speed, n)?;
            (hover_trim(&h), h.map.start)
        }
        Start::Averaged => {
            let avg = Averaged::first(body.clone());
            let t = trim(&avg, speed)?;
            (t, avg.periodic_start(&t.state, &t.controls)?)
        }
    };
    Ok(Built { plant: Arc::new(body), operating_point, start: start.to_vec(), hold: operating_point.controls.to_vec() })
}

/// An open-loop run from the operating point, as `hawkmoth simulate` does it, perturbed by `dx`: the
/// periodic fidelity from [`build`]'s start at its held controls; the averaged and linear fidelities from
/// the averaged trim at `speed`. Returns the trajectory and the operating point whose controls were held.
pub fn open_loop_run(
    avg: &Averaged,
    fidelity: Fidelity,
    start: Start,
    speed: f64,
    dx: &State,
    settings: &SimSettings,
) -> Result<(Trajectory, Trim)> {
    let perturbed = |from: &[f64]| -> State { std::array::from_fn(|i| from[i] + dx[i]) };
    if fidelity == Fidelity::Periodic {
        // The factory trims (or finds the exact orbit) itself; the periodic field needs no linearisation.
        let p = avg.plant();
        let spec = PlantSpec {
            params: *p.params(),
            model: p.model(),
            model3: None,
            start,
            speed,
            steps_per_beat: settings.steps_per_beat,
        };
        let b = build(&spec)?;
        let c = b.operating_point.controls;
        let h = p.period() / settings.steps_per_beat as f64;
        // In the plant's gusts and turbulence, sampled at each grid point and held over the step.
        let field = p.held(&c, h);
        let x0 = perturbed(&b.start);
        crate::model::dynamics::validate_state(&x0)?;
        let mut samples = crate::integrate::sampled::reserve(settings.validate(p.period())? / settings.decimate + 2)?;
        let diverged = crate::integrate::sampled::integrate_sampled_stepwise(
            |t0| field.in_air(p.wind_held_at(t0)),
            &x0,
            p.period(),
            settings,
            |t, x| samples.push(crate::integrate::sampled::Sample { t, x: *x }),
        )?;
        return Ok((crate::integrate::sampled::Trajectory { samples, diverged }, b.operating_point));
    }
    if avg.plant().has_gusts() {
        return Err(crate::Error::Setting {
            name: "wind",
            expected: "gusts and turbulence act on the time-periodic models only",
        });
    }
    let t = trim(avg, speed)?;
    let ss = linearize(avg, &t);
    Ok((simulate(fidelity, avg, &ss, &perturbed(&t.state), &t.controls, settings)?, t))
}
