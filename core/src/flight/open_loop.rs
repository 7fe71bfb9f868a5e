//! Open-loop runs on the three fidelities: the time-periodic model, the averaged model and its
//! linearisation, from the trim or the exact hover.

use crate::analysis::averaging::Averaged;
use crate::analysis::linearize::StateSpace;
use crate::analysis::trim::Trim;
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
        Fidelity::Averaged => integrate(|_, x| avg.rhs(x, controls), x0, period, s),
        Fidelity::Linear => {
            let op = linear.operating_point;
            let du: Controls = std::array::from_fn(|i| controls[i] - op.controls[i]);
            let dx0: State = std::array::from_fn(|i| x0[i] - op.state[i]);
            let mut tr = integrate(|_, dx| linear.rhs(dx, &du), &dx0, period, s)?;
            for smp in &mut tr.samples {
                smp.x = std::array::from_fn(|i| smp.x[i] + op.state[i]);
            }
            Ok(tr)
        }
    }
}

/// An open-loop run from the trim, as `hawkmoth simulate` does it: the averaged trim at `speed`, or, for the
/// periodic model with `exact`, the exact periodic orbit (its start, and its controls held), perturbed by
/// `dx`. Returns the trajectory and the operating point whose controls were held.
pub fn open_loop_run(
    avg: &Averaged,
    fidelity: Fidelity,
    exact: bool,
    speed: f64,
    dx: &State,
    settings: &SimSettings,
) -> Result<(Trajectory, Trim)> {
    let mut t = crate::analysis::trim::trim(avg, speed)?;
    let ss = crate::analysis::linearize::linearize(avg, &t);
    let mut from = t.state;
    if fidelity == Fidelity::Periodic && exact {
        let p = avg.plant();
        let n = settings.steps_per_beat;
        let h0 = crate::analysis::beatmap::hover(p, n)?;
        let h = if speed == 0.0 {
            h0
        } else {
            crate::analysis::beatmap::exact_trim(p, &h0.controls, &h0.map.start, [0.0, speed, h0.map.mean[2]], n)?
        };
        t = crate::analysis::beatmap::hover_trim(&h);
        from = h.map.start;
    }
    let x0: State = std::array::from_fn(|i| from[i] + dx[i]);
    Ok((simulate(fidelity, avg, &ss, &x0, &t.controls, settings)?, t))
}
