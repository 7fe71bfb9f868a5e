//! Which model a run integrates: the time-periodic model, the averaged model or its linearisation.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Which model a simulation integrates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Fidelity {
    /// The time-periodic nonlinear model (Model 1 or 2).
    Periodic,
    /// The first-order averaged nonlinear model.
    Averaged,
    /// The linearised averaged model about the trim.
    Linear,
}

impl Fidelity {
    /// `"periodic"`, `"averaged"` or `"linear"`.
    pub fn name(self) -> &'static str {
        match self {
            Fidelity::Periodic => "periodic",
            Fidelity::Averaged => "averaged",
            Fidelity::Linear => "linear",
        }
    }
}

impl std::str::FromStr for Fidelity {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "periodic" => Ok(Fidelity::Periodic),
            "averaged" => Ok(Fidelity::Averaged),
            "linear" => Ok(Fidelity::Linear),
            _ => Err(Error::UnknownName {
                kind: "fidelity",
                got: crate::error::echo(s),
                expected: "periodic, averaged, linear".into(),
            }),
        }
    }
}
