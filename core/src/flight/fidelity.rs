//! Which model a run integrates: the time-periodic model, the averaged model or its linearisation.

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

crate::names::named!(Fidelity, "fidelity", [Periodic = "periodic", Averaged = "averaged", Linear = "linear"]);
