//! One shooting routine for the periodic orbit of any model at held inputs, and its Floquet multipliers.

use crate::error::{Error, Result};
use crate::{integrate::stepper::AnyStepper, model::periodic::Periodic};

/// One beat of `plant` with inputs `u` held, from `x0` at `t = 0` on `steps` grid steps: the end state, and
/// the smallest and largest pitch rate on the grid.
fn one_beat(plant: &dyn Periodic, u: &[f64], x0: &[f64], steps: usize) -> Result<(Vec<f64>, [f64; 2])> {
    let mut s = AnyStepper::at(plant.period() / steps as f64, 0, x0.to_vec())?;
    let mut q = [x0[3]; 2];
    for _ in 0..steps {
        let x = s.step(plant, u)?;
        q = [q[0].min(x[3]), q[1].max(x[3])];
    }
    Ok((s.state().to_vec(), q))
}

/// A periodic orbit of any model at held inputs, and its Floquet multipliers.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Orbit {
    /// The model's state at `t = 0` on the orbit, in its declared order.
    pub start: Vec<f64>,
    /// Floquet multipliers `(re, im)`, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    /// Floquet exponents `ln μ / T`, as poles.
    pub exponents: Vec<crate::analysis::numeric::Pole>,
    /// Peak-to-peak pitch rate over the beat (rad/s).
    pub q_ripple: f64,
    /// `‖x(T) − x(0)‖` at the solution.
    pub residual: f64,
}

/// The periodic orbit of `plant` at inputs `u` by Newton's method on `x(T) = x(0)` from `guess` (the
/// monodromy matrix by central differences, relative steps of 1e-6), then its multipliers: the beat map
/// analysis of every model, whatever its number of states.
pub fn orbit(plant: &dyn Periodic, u: &[f64], guess: &[f64], steps_per_beat: usize) -> Result<Orbit> {
    crate::model::limits::check_steps_per_beat(steps_per_beat)?;
    plant.check_inputs(u)?;
    if guess.len() != plant.states().len() {
        return Err(Error::Length { name: "state", expected: plant.states().len(), got: guess.len() });
    }
    let map = |x: &[f64]| one_beat(plant, u, x, steps_per_beat).map(|r| r.0);
    let step = |_: usize, v: f64| 1e-6 * (1.0 + v.abs());
    let mut x = guess.to_vec();
    for _ in 0..30 {
        let end = map(&x)?;
        let r = nalgebra::DVector::from_fn(x.len(), |i, _| end[i] - x[i]);
        let mono = crate::analysis::numeric::central_jacobian(map, &x, step)?;
        if r.norm() < 1e-12 {
            let mut multipliers = crate::analysis::numeric::eigenvalues(&mono)?;
            crate::analysis::numeric::sort_multipliers(&mut multipliers);
            let exponents = crate::analysis::numeric::exponents_of(&multipliers, plant.period());
            let (_, q) = one_beat(plant, u, &x, steps_per_beat)?;
            return Ok(Orbit { start: x, multipliers, exponents, q_ripple: q[1] - q[0], residual: r.norm() });
        }
        let n = x.len();
        let d = (mono - nalgebra::DMatrix::<f64>::identity(n, n))
            .lu()
            .solve(&(-r))
            .ok_or(Error::Numerical("a Floquet multiplier at 1: no isolated periodic orbit"))?;
        x.iter_mut().zip(d.iter()).for_each(|(a, b)| *a += b);
    }
    Err(Error::Numerical("shooting for the periodic orbit did not converge"))
}
