//! One closed-loop scenario from its description, and what it answers: the orchestration every adapter
//! (the gRPC service, the Python package) runs, so a scenario means the same run everywhere.

use crate::control::{design_servo, Weights};
use crate::dynamics::{Model, Plant};
use crate::error::Result;
use crate::flight::{design_hover, fly, Feedback};
use crate::model3::{inner::FlapLoop, Actuator};
use crate::params::Params;
use crate::robustness::{flown, survived};
use crate::scenario::{run_closed_loop, ClosedLoopRun, Saturation, Scenario};
use crate::sim::Fidelity;
use crate::trim::Trim;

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
}

impl ClosedLoopSpec {
    /// The parameters the servo is designed on.
    pub fn design(&self) -> Params {
        self.design_params.unwrap_or(self.params)
    }
}

/// Runs `sp`: the run and the controller's operating point.
pub fn run_spec(sp: &ClosedLoopSpec) -> Result<(ClosedLoopRun, Trim)> {
    if let (Some(m3), Some(fb)) = (sp.model3, sp.exact) {
        return run_model3(sp, m3, fb);
    }
    if let (Fidelity::Periodic, Some(fb)) = (sp.fidelity, sp.exact) {
        let n = sp.scenario.steps_per_beat;
        let flown_plant = Plant::new(sp.params, sp.model)?;
        let c = design_hover(&Plant::new(sp.design(), sp.controller_model)?, &sp.weights, fb, n)?;
        return Ok((fly(&flown_plant, &c, &sp.scenario)?, c.operating_point()));
    }
    let plant = flown(sp.params, sp.model)?;
    let ctrl = if sp.controller_model == sp.model && sp.design_params.is_none() {
        plant.linear.clone()
    } else {
        flown(sp.design(), sp.controller_model)?.linear
    };
    let d = design_servo(&ctrl, &sp.weights)?;
    let r = run_closed_loop(sp.fidelity, &plant.avg, &plant.linear, &d, &sp.scenario)?;
    Ok((r, d.plant.operating_point))
}

/// Model 3 flown by the hierarchical controller from its own hover (what `hawkmoth model3` runs).
fn run_model3(
    sp: &ClosedLoopSpec,
    [ratio, quality, bandwidth]: [f64; 3],
    fb: Feedback,
) -> Result<(ClosedLoopRun, Trim)> {
    use crate::model3::{drive, Plant3};
    let n = sp.scenario.steps_per_beat;
    let m3 = Plant3::new(sp.params, Actuator::resonant(&sp.params, ratio, quality)?)?;
    let lp = FlapLoop::design(&m3, bandwidth * sp.params.stroke.omega())?;
    let c = design_hover(m3.body(), &sp.weights, fb, n)?;
    let h = drive::hover3_from(&m3, &lp, &c.hover)?;
    Ok((drive::fly3(&m3, &lp, &c, &h.start, &sp.scenario)?.0, c.operating_point()))
}

/// One control's time on its limit.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct OnLimit {
    /// `phi_0`, `alpha_m`, `alpha_0` or `phi_m`.
    pub control: &'static str,
    /// First time on the limit (s).
    pub first: f64,
    /// Time on the limit in all (s).
    pub duration: f64,
}

/// The names of a step command `[u, w, θ]` in every interface (deviations from hover).
pub const COMMAND_NAMES: [&str; 3] = ["u_ref", "w_ref", "theta_ref"];

/// The names of the stroke controls' deviations from the operating point, as a scenario's samples carry
/// them (`d_` and [`crate::params::CONTROL_NAMES`]).
pub const CONTROL_DEVIATION_NAMES: [&str; 3] = ["d_phi_0", "d_alpha_m", "d_alpha_0"];

/// The body state's deviation from the operating point, by name: `d_` marks a deviation wherever a value
/// is one (the CLI's JSON and CSV, the FMUs' inputs, the Python packages).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct StateDeviation {
    /// Climb speed (m/s).
    pub d_u: f64,
    /// Horizontal speed (m/s).
    pub d_w: f64,
    /// Pitch (rad).
    pub d_theta: f64,
    /// Pitch rate (rad/s).
    pub d_q: f64,
}

impl StateDeviation {
    /// The names, in the state's order (`d_` and [`crate::dynamics::STATE_NAMES`]).
    pub const NAMES: [&'static str; 4] = ["d_u", "d_w", "d_theta", "d_q"];

    /// As `[u, w, θ, q]`.
    pub fn to_array(self) -> [f64; 4] {
        [self.d_u, self.d_w, self.d_theta, self.d_q]
    }
}

impl From<[f64; 4]> for StateDeviation {
    fn from([d_u, d_w, d_theta, d_q]: [f64; 4]) -> Self {
        StateDeviation { d_u, d_w, d_theta, d_q }
    }
}

/// What a scenario run answers: followed or not, where it ended, which control sat on its limit and when.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// `linear`, `averaged` or `periodic`.
    pub fidelity: &'static str,
    /// Whether the command was followed ([`crate::robustness::survived`]: no divergence, the last second's
    /// mean within 10 % + 0.01 of each command, 0.05 of a zero one).
    pub followed: bool,
    /// Mean of the state's deviation over the last second (`None`: shorter than a second, or diverged).
    pub final_mean_deviation: Option<StateDeviation>,
    /// The controls that sat on a limit.
    pub limits: Vec<OnLimit>,
    /// Why the run stopped early, if it did.
    pub diverged: Option<String>,
    /// When, if it diverged (s).
    pub diverged_time: Option<f64>,
}

impl RunSummary {
    /// The summary of `r` against the commands `refs`.
    pub fn of(r: &ClosedLoopRun, refs: &[f64; 3]) -> RunSummary {
        let mut limits: Vec<OnLimit> = ["phi_0", "alpha_m", "alpha_0"]
            .iter()
            .zip(r.saturation.iter())
            .filter_map(|(n, s)| s.first.map(|t| OnLimit { control: n, first: t, duration: s.duration }))
            .collect();
        if let Some(Saturation { first: Some(t), duration }) = r.amplitude_saturation {
            limits.push(OnLimit { control: "phi_m", first: t, duration });
        }
        let diverged_time = match &r.diverged {
            Some(crate::Error::Diverged { time, .. }) => Some(*time),
            _ => None,
        };
        RunSummary {
            fidelity: r.fidelity.name(),
            followed: survived(r, refs),
            final_mean_deviation: r.final_mean(1.0).map(StateDeviation::from),
            limits,
            diverged: r.diverged.as_ref().map(|e| e.to_string()),
            diverged_time,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_deviation_is_named_d_and_the_quantity() {
        let d = |names: &[&str]| names.iter().map(|n| format!("d_{n}")).collect::<Vec<_>>();
        assert_eq!(StateDeviation::NAMES.to_vec(), d(&crate::dynamics::STATE_NAMES));
        assert_eq!(CONTROL_DEVIATION_NAMES.to_vec(), d(&crate::params::CONTROL_NAMES));
    }
}
