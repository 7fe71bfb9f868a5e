//! Open-loop runs on the three fidelities: the time-periodic model, the averaged model and its
//! linearisation, at held controls from a given start (the starts themselves: [`crate::vehicle::factory`]).

use crate::analysis::averaging::Averaged;
use crate::analysis::linearize::StateSpace;
use crate::error::Result;
use crate::flight::fidelity::Fidelity;
use crate::integrate::sampled::{integrate, SimSettings, Trajectory};
use crate::model::dynamics::{Plant, State};
use crate::model::params::Controls;

/// Open-loop simulation at fixed controls from `x0`. The linear fidelity integrates deviations from
/// the linear model's operating point and reports absolute states.
pub fn simulate(
    fidelity: Fidelity,
    avg: &Averaged,
    linear: &StateSpace,
    x0: &State,
    controls: &Controls,
    s: &SimSettings,
) -> Result<Trajectory> {
    let plant: &Plant = avg.plant();
    let period = plant.period();
    match fidelity {
        Fidelity::Periodic => integrate(plant.held(controls, period / s.steps_per_beat as f64), x0, period, s),
        Fidelity::Averaged => integrate(|_: f64, x: &State| avg.rhs(x, controls), x0, period, s),
        Fidelity::Linear => {
            let op = linear.operating_point;
            let du: Controls = std::array::from_fn(|i| controls[i] - op.controls[i]);
            let dx0: State = std::array::from_fn(|i| x0[i] - op.state[i]);
            let mut tr = integrate(|_: f64, dx: &State| linear.rhs(dx, &du), &dx0, period, s)?;
            for smp in &mut tr.samples {
                smp.x = std::array::from_fn(|i| smp.x[i] + op.state[i]);
            }
            Ok(tr)
        }
    }
}
