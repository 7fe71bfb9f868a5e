//! Closed-loop flight of the time-periodic model about its exact hover, with feedback that keeps the
//! wing-beat ripple out of the loop ([`crate::flight::controller`]), and the closed loop's Floquet
//! multipliers (beyond the thesis).

use crate::analysis::beatmap;
use crate::analysis::trim::Trim;
use crate::error::{Error, Result};
use crate::flight::law::Law;
use crate::flight::run::{run, run_body, Stroked};
use crate::flight::scenario::{ClosedLoopRun, ControlLimits, Scenario};
use crate::model::dynamics::{Plant, State};
use crate::model::params::Controls;
use crate::{analysis::numeric::Pole, flight::controller::Controller};
use serde::Serialize;

pub use crate::flight::autopilot::Autopilot;
pub use crate::flight::controller::{
    design_hover, design_hover_in, Feedback, HoverController, AMPLITUDE_LIMITS, BEAT_MEAN_SAMPLES,
};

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
    let mut law = Law::of(&Controller::Hover(Box::new(controller.clone())), &s.limits, s.references, s.update)?;
    let op = controller.operating_point();
    run_body(Stroked::new(plant, s.steps_per_beat), &mut law, &op, &start, s, n)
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
    /// The stroke commands over that orbit (no command limits apply in this analysis).
    pub commands: OrbitCommands,
}

/// The stroke commands `[φ₀, α_m, α₀]` (rad) over one beat of a closed-loop periodic orbit.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct OrbitCommands {
    /// Their mean over the beat.
    pub mean: Controls,
    /// Their largest distance from that mean.
    pub swing: Controls,
}

/// The commands over the closed-loop orbit through the stacked state `v`: the sampled servos rest at the
/// hover controls on the open-loop hover orbit; the continuous servo's orbit is flown again, every step
/// sampled.
fn orbit_commands(plant: &Plant, c: &HoverController, wide: &ControlLimits, v: &[f64]) -> Result<OrbitCommands> {
    if c.feedback != Feedback::Continuous {
        return Ok(OrbitCommands { mean: c.hover.controls, swing: [0.0; 3] });
    }
    let x: [f64; 7] = std::array::from_fn(|i| v[i]);
    let n = c.hover.map.steps_per_beat;
    let (run, _) = crate::flight::run::closed_loop_beat(plant, &c.continuous, wide, &x, n, 1)?;
    // The run's last sample is the next beat's first: one beat is its first `n` samples.
    let op = c.continuous.plant.operating_point.controls;
    let applied: Vec<Controls> = run.samples.iter().take(n).map(|s| std::array::from_fn(|i| op[i] + s.u[i])).collect();
    let m = applied.len() as f64;
    let mean: Controls = std::array::from_fn(|i| applied.iter().map(|a| a[i]).sum::<f64>() / m);
    let swing = std::array::from_fn(|i| applied.iter().map(|a| (a[i] - mean[i]).abs()).fold(0.0, f64::max));
    Ok(OrbitCommands { mean, swing })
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
            let servo = &controller.continuous;
            let f = move |v: &[f64]| {
                let x: [f64; 7] = std::array::from_fn(|i| v[i]);
                crate::flight::run::closed_loop_beat(plant, servo, &wide, &x, n, n).map(|(_, y)| y.to_vec())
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
                let mut law = Law::Sampled(ap);
                let (run, end) = run(&mut Stroked::new(plant, n), &mut law, &op, &x0, &flight, n)?;
                if let Some(e) = run.diverged {
                    return Err(e);
                }
                let mut out = end.to_vec();
                out.extend(law.core_state());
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
    let commands = orbit_commands(plant, controller, &wide, &v)?;
    let exponents = crate::analysis::numeric::exponents_of(&multipliers[..multipliers.len().min(8)], period);
    Ok(ClosedLoopFloquet {
        feedback: controller.feedback,
        dimension: dim,
        multipliers,
        spectral_radius,
        exponents,
        orbit_start: std::array::from_fn(|i| v[i]),
        commands,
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
