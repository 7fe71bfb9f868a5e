//! What a closed-loop run answers, in the one shape every adapter reports: followed or not, where it
//! ended, which control sat on its limit and when; and the names of commands and deviations.

use crate::flight::scenario::{ClosedLoopRun, Saturation};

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
/// them (`d_` and [`crate::model::params::CONTROL_NAMES`]).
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
    /// The names, in the state's order (`d_` and [`crate::model::dynamics::STATE_NAMES`]).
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
    /// Whether the command was followed ([`crate::flight::summary::survived`]: no divergence, the last second's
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

/// Whether a run followed its step command ': it did not diverge, and the mean of each commanded
/// component over the last second is within 10 % + 0.01 of a non-zero command, or 0.05 of a zero one.
pub fn survived(run: &ClosedLoopRun, references: &[f64; 3]) -> bool {
    if run.diverged.is_some() {
        return false;
    }
    let Some(m) = run.final_mean(1.0) else { return false };
    (0..3).all(|i| {
        let r = references[i];
        let tol = if r != 0.0 { 0.1 * r.abs() + 0.01 } else { 0.05 };
        (m[i] - r).abs() <= tol
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_deviation_is_named_d_and_the_quantity() {
        let d = |names: &[&str]| names.iter().map(|n| format!("d_{n}")).collect::<Vec<_>>();
        assert_eq!(StateDeviation::NAMES.to_vec(), d(&crate::model::dynamics::STATE_NAMES));
        assert_eq!(CONTROL_DEVIATION_NAMES.to_vec(), d(&crate::model::params::CONTROL_NAMES));
    }
}
