//! One shooting routine: Newton's method on a beat map's fixed point or on any residual built from beats,
//! the Jacobian by central differences or a model's own linearisation, refreshed at every iterate or held
//! while it keeps halving the residual (chord). Every periodic orbit of the project goes through
//! [`newton`]: the exact hover and beat map of Models 1–2, the orbit of any model at held inputs
//! ([`orbit`]), Model 3's hover and the closed-loop Floquet orbits.

use crate::error::{Error, Result};
use crate::model::periodic::Periodic;
use crate::model::wind::Air;
use nalgebra::{DMatrix, DVector};

/// What [`newton`] solves for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Root {
    /// `f(z) = 0`; the Jacobian given is `∂f/∂z`.
    Zero,
    /// `f(z) = z` (a map's fixed point); the Jacobian given is the map's, `∂f/∂z`, and Newton solves with
    /// `∂f/∂z − I`.
    FixedPoint,
}

/// How [`newton`] iterates and what it says when it cannot.
#[derive(Debug, Clone, Copy)]
pub struct Newton {
    /// Most Newton steps.
    pub max_iterations: usize,
    /// A residual norm below this is a solution.
    pub tolerance: f64,
    /// After the last step, a residual norm below this is accepted too (`tolerance`: no slack).
    pub accept: f64,
    /// Hold the Jacobian while each step at least halves the residual (chord), instead of refreshing it at
    /// every iterate.
    pub chord: bool,
    /// Evaluate the Jacobian at the solution too, and return it (a fixed point's monodromy).
    pub jacobian_at_solution: bool,
    /// The error when the linear system is singular.
    pub singular: &'static str,
    /// The error when no solution was found.
    pub not_converged: &'static str,
}

/// What [`newton`] found.
#[derive(Debug, Clone)]
pub struct Solved {
    /// The solution.
    pub z: Vec<f64>,
    /// The Jacobian given at the solution, when [`Newton::jacobian_at_solution`].
    pub jacobian: Option<DMatrix<f64>>,
    /// Newton steps taken.
    pub iterations: usize,
    /// The residual norm at the solution.
    pub residual: f64,
}

/// Newton's method for `root` of `f` from `z`, with `jacobian` (see [`Root`]) and the settings `o`.
pub fn newton(
    f: &dyn Fn(&[f64]) -> Result<Vec<f64>>,
    jacobian: &dyn Fn(&[f64]) -> Result<DMatrix<f64>>,
    root: Root,
    mut z: Vec<f64>,
    o: &Newton,
) -> Result<Solved> {
    let residual = |z: &[f64]| -> Result<DVector<f64>> {
        let fz = f(z)?;
        Ok(match root {
            Root::Zero => DVector::from_vec(fz),
            Root::FixedPoint => DVector::from_fn(z.len(), |i, _| fz[i] - z[i]),
        })
    };
    let solved = |z: Vec<f64>, iterations, residual| -> Result<Solved> {
        let jacobian = if o.jacobian_at_solution { Some(jacobian(&z)?) } else { None };
        Ok(Solved { z, jacobian, iterations, residual })
    };
    let mut lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>> = None;
    let mut last = f64::INFINITY;
    for it in 0..o.max_iterations {
        crate::cancel::check()?;
        let r = residual(&z)?;
        let norm = r.norm();
        if norm < o.tolerance {
            return solved(z, it, norm);
        }
        if lu.is_none() || !o.chord || norm > 0.5 * last {
            let mut a = jacobian(&z)?;
            if root == Root::FixedPoint {
                a -= DMatrix::<f64>::identity(z.len(), z.len());
            }
            lu = Some(a.lu());
        }
        last = norm;
        let d = lu.as_ref().and_then(|lu| lu.solve(&(-r))).ok_or(Error::Numerical(o.singular))?;
        z.iter_mut().zip(d.iter()).for_each(|(a, b)| *a += b);
    }
    let norm = residual(&z)?.norm();
    if norm < o.accept {
        return solved(z, o.max_iterations, norm);
    }
    Err(Error::Numerical(o.not_converged))
}

/// One beat of `plant` with inputs `u` held, from `x0` at `t = 0` on `steps` grid steps (the one beat
/// routine, [`crate::integrate::stepper::one_beat`], on the padded state): the end state, and the smallest
/// and largest pitch rate on the grid.
fn one_beat(plant: &dyn Periodic, u: &[f64], x0: &[f64], steps: usize) -> Result<(Vec<f64>, [f64; 2])> {
    use crate::integrate::stepper::{one_beat, padded};
    use crate::model::periodic::MAX_STATES;
    let n = x0.len();
    if !(4..=MAX_STATES).contains(&n) {
        return Err(Error::Length { name: "state", expected: 4, got: n });
    }
    let (cache, h) = (crate::model::phase::PhaseCache::new(), plant.period() / steps as f64);
    let field = |t: f64, half: Option<usize>, y: &[f64], dy: &mut [f64]| {
        plant.rhs_cached(&cache, h, t, half, y, u, Air::STILL, dy)
    };
    let mut start = [0.0; MAX_STATES];
    start[..n].copy_from_slice(x0);
    let mut q = [x0[3]; 2];
    let (end, _) = one_beat(plant.period(), steps, &start, &padded(n, &field), |x| {
        q = [q[0].min(x[3]), q[1].max(x[3])];
    })?;
    Ok((end[..n].to_vec(), q))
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
    let jacobian = |x: &[f64]| crate::analysis::numeric::central_jacobian(map, x, step);
    let o = Newton {
        max_iterations: 30,
        tolerance: 1e-12,
        accept: 1e-12,
        chord: false,
        jacobian_at_solution: true,
        singular: "a Floquet multiplier at 1: no isolated periodic orbit",
        not_converged: "shooting for the periodic orbit did not converge",
    };
    let sol = newton(&map, &jacobian, Root::FixedPoint, guess.to_vec(), &o)?;
    let mono = sol.jacobian.ok_or(Error::Numerical("no monodromy at the orbit"))?;
    let mut multipliers = crate::analysis::numeric::eigenvalues(&mono)?;
    crate::analysis::numeric::sort_multipliers(&mut multipliers);
    let exponents = crate::analysis::numeric::exponents_of(&multipliers, plant.period());
    let (_, q) = one_beat(plant, u, &sol.z, steps_per_beat)?;
    Ok(Orbit { start: sol.z, multipliers, exponents, q_ripple: q[1] - q[0], residual: sol.residual })
}
