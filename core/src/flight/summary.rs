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

/// The flap amplitude's deviation from hover, when the servo commands it (the amplitude servo).
pub const AMPLITUDE_DEVIATION_NAME: &str = "d_phi_m";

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

/// When a run follows its step command: it did not diverge, the final mean ([`ClosedLoopRun::final_mean`])
/// of each commanded component is within `relative` × |command| + `absolute` of the command, or within
/// `zero` of a zero command (in the state's units: m/s, rad), and no control was on a limit over that last
/// second ([`ClosedLoopRun::on_limit_at_end`]): a vehicle pinned at the most its controls give has not
/// settled on the command, even when the tolerance reaches down to where it is (the steady envelope is
/// where that ends).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Tolerance {
    /// Fraction of the command.
    pub relative: f64,
    /// Added to it.
    pub absolute: f64,
    /// About a zero command.
    pub zero: f64,
}

impl Default for Tolerance {
    /// 10 % + 0.01 of a command, 0.05 about a zero one.
    fn default() -> Self {
        Tolerance { relative: 0.1, absolute: 0.01, zero: 0.05 }
    }
}

impl std::fmt::Display for Tolerance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the final {} s mean within {} % + {} of each command, {} of a zero one, no control on a limit then",
            crate::flight::scenario::FINAL_WINDOW,
            100.0 * self.relative,
            self.absolute,
            self.zero
        )
    }
}

impl std::str::FromStr for Tolerance {
    type Err = crate::Error;
    /// `relative=R,absolute=A,zero=Z`, any of them (the rest keep their defaults), each finite and ≥ 0.
    fn from_str(text: &str) -> crate::Result<Tolerance> {
        let mut t = Tolerance::default();
        for item in text.split(',').filter(|i| !i.trim().is_empty()) {
            let (name, v) = crate::model::params::parse_assignment("tolerance", item)?;
            if !(v.is_finite() && v >= 0.0) {
                return Err(crate::Error::BadSetting {
                    name: "tolerance",
                    value: v,
                    expected: "must be finite and >= 0",
                });
            }
            match name {
                "relative" => t.relative = v,
                "absolute" => t.absolute = v,
                "zero" => t.zero = v,
                _ => {
                    return Err(crate::Error::UnknownName {
                        kind: "tolerance",
                        got: crate::error::echo(name),
                        expected: "relative, absolute, zero".into(),
                    })
                }
            }
        }
        Ok(t)
    }
}

impl Tolerance {
    /// Whether `run` followed the step command `references` ([`Tolerance`]).
    pub fn followed(&self, run: &ClosedLoopRun, references: &[f64; 3]) -> bool {
        if run.diverged.is_some() {
            return false;
        }
        let Some(m) = run.final_mean else { return false };
        if run.on_limit_at_end() {
            return false;
        }
        (0..3).all(|i| {
            let r = references[i];
            let tol = if r != 0.0 { self.relative * r.abs() + self.absolute } else { self.zero };
            (m[i] - r).abs() <= tol
        })
    }
}

/// What a scenario run answers: followed or not, where it ended, which control sat on its limit and when.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct RunSummary {
    /// `linear`, `averaged` or `periodic`.
    pub fidelity: &'static str,
    /// Whether the command was followed, by [`RunSummary::criterion`].
    pub followed: bool,
    /// The rule `followed` applies, in words ([`Tolerance`]'s).
    pub criterion: String,
    /// Mean of the state's deviation over the last whole beats spanning a second, from every grid point
    /// ([`ClosedLoopRun::final_mean`]; `None`: shorter than a beat, or diverged).
    pub final_mean_deviation: Option<StateDeviation>,
    /// The controls that sat on a limit.
    pub limits: Vec<OnLimit>,
    /// Why the run stopped early, if it did.
    pub diverged: Option<String>,
    /// When, if it diverged (s).
    pub diverged_time: Option<f64>,
}

impl RunSummary {
    /// The summary of `r` against the commands `refs`, followed or not by the default [`Tolerance`].
    pub fn of(r: &ClosedLoopRun, refs: &[f64; 3]) -> RunSummary {
        RunSummary::judged(r, refs, &Tolerance::default())
    }

    /// The summary of `r` against the commands `refs`, followed or not by `tolerance`.
    pub fn judged(r: &ClosedLoopRun, refs: &[f64; 3], tolerance: &Tolerance) -> RunSummary {
        let mut limits: Vec<OnLimit> = ["phi_0", "alpha_m", "alpha_0"]
            .iter()
            .zip(r.saturation.iter())
            .filter_map(|(n, s)| s.first.map(|t| OnLimit { control: n, first: t, duration: s.duration }))
            .collect();
        if let Some(Saturation { first: Some(t), duration, .. }) = r.amplitude_saturation {
            limits.push(OnLimit { control: "phi_m", first: t, duration });
        }
        let diverged_time = match &r.diverged {
            Some(crate::Error::Diverged { time, .. }) => Some(*time),
            _ => None,
        };
        RunSummary {
            fidelity: r.fidelity.name(),
            followed: tolerance.followed(r, refs),
            criterion: tolerance.to_string(),
            final_mean_deviation: r.final_mean.map(StateDeviation::from),
            limits,
            diverged: r.diverged.as_ref().map(|e| e.to_string()),
            diverged_time,
        }
    }
}

/// Whether a run followed its step command by the default [`Tolerance`].
pub fn survived(run: &ClosedLoopRun, references: &[f64; 3]) -> bool {
    Tolerance::default().followed(run, references)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_pinned_on_a_limit_at_its_end_did_not_follow() {
        use crate::flight::scenario::{ClosedLoopSample, ControlLimits, Saturation};
        let sample = |t| ClosedLoopSample { t, x: [0.0; 4], u: [0.0; 3], r: [0.12, 0.0, 0.0], d_phi_m: None };
        let run = |last: f64| ClosedLoopRun {
            fidelity: crate::flight::fidelity::Fidelity::Periodic,
            samples: vec![sample(0.0), sample(5.0)],
            diverged: None,
            saturation: [
                Saturation::default(),
                Saturation { first: Some(1.0), duration: last - 1.0, last: Some(last) },
                Saturation::default(),
            ],
            amplitude_saturation: None,
            limits: ControlLimits::default(),
            // Within 10 % + 0.01 of the 0.12 m/s command.
            final_mean: Some([0.105, 0.0, 0.0, 0.0]),
            // 30 whole beats at 30 Hz: the last second.
            final_window_start: 4.0,
        };
        let refs = [0.12, 0.0, 0.0];
        assert!(!survived(&run(5.0), &refs), "on α_m's limit to the end");
        assert!(!survived(&run(4.5), &refs), "on it within the last second");
        assert!(survived(&run(3.9), &refs), "off it for the last second");
        assert!(survived(&run(4.0), &refs), "off it from the window's start");
    }

    #[test]
    fn a_deviation_is_named_d_and_the_quantity() {
        let d = |names: &[&str]| names.iter().map(|n| format!("d_{n}")).collect::<Vec<_>>();
        assert_eq!(StateDeviation::NAMES.to_vec(), d(&crate::model::dynamics::STATE_NAMES));
        assert_eq!(CONTROL_DEVIATION_NAMES.to_vec(), d(&crate::model::params::CONTROL_NAMES));
    }
}
