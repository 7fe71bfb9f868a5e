//! A time-periodic plant as the adapters see it: the states and inputs the model declares, and its vector
//! field on slices. Service sessions (and whatever else steps "a model" without knowing which) hold a
//! `dyn Periodic` and an [`AnyStepper`], so a new model is its own file plus an `impl Periodic`, and the
//! adapters carry its state and inputs by the names it declares.
//!
//! [`AnyStepper`] is [`crate::stepper::Stepper`] on a slice: the same RK4 arithmetic in the same order, so a
//! model stepped through it gives the same bits as through its own typed stepper; the same grid locked to
//! the wing beat, and the same domain check (the body state `[u, w, θ, q]`, which every model has first,
//! held to [`crate::sim::LIMITS`], everything finite).

use crate::dual::Dual;
use crate::error::{Error, Result};
use crate::phase::PhaseCache;

/// One named component of a model's state or input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signal {
    /// Name (`u`, `phi_dot`, `d_hinge_torque`, ...).
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// One line.
    pub description: &'static str,
}

/// Most states a model may declare (the slice integrator's stack buffers).
pub const MAX_STATES: usize = 16;

/// A time-periodic plant: its declared shape and `ẋ = f(t, x, u)`.
pub trait Periodic: Send + Sync + std::fmt::Debug {
    /// Short name (`m1`, `m2`, `m3`).
    fn name(&self) -> &'static str;
    /// Its states, in order; the first four are the body state `[u, w, θ, q]`.
    fn states(&self) -> &'static [Signal];
    /// Its inputs, in order.
    fn inputs(&self) -> &'static [Signal];
    /// Wing-beat period (s).
    fn period(&self) -> f64;
    /// Refuses inputs outside the model's domain (wrong count, non-finite, outside a control's range).
    fn check_inputs(&self, u: &[f64]) -> Result<()>;
    /// `dx = f(t, x, u)`; `x`, `dx` have [`Periodic::states`]' length, `u` [`Periodic::inputs`]'.
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]);
    /// [`Periodic::rhs`] on a phase-locked grid of step `h` with `u` held over the step, reusing what
    /// depends on the wing phase alone through `cache` ([`crate::phase`]). A model with nothing to reuse
    /// (its wing is a state) evaluates its field.
    #[inline]
    fn rhs_cached(&self, _cache: &PhaseCache, _h: f64, t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        self.rhs(t, x, u, dx)
    }
    /// The right wing's angles and the aerodynamic loads at `t` in state `x` with inputs `u` (what the FMUs
    /// and plots read besides the state).
    fn wing(&self, t: f64, x: &[f64], u: &[f64]) -> Wing;
    /// The flapping drive's motor torque per wing (N m), for a model with a drive.
    fn motor_torque(&self, _t: f64, _x: &[f64], _u: &[f64]) -> Option<f64> {
        None
    }
    /// The field, the wing and the motor torque on dual numbers: their values and their exact derivatives
    /// along the direction seeded in the dual parts of `x` and `u` (a Jacobian-vector product in one
    /// evaluation). `None` for a model that does not provide it.
    fn tangent(&self, _t: f64, _x: &[Dual], _u: &[Dual], _dx: &mut [Dual]) -> Option<Tangent> {
        None
    }
}

/// What [`Periodic::tangent`] returns besides the field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tangent {
    /// The right wing and the loads.
    pub wing: Wing<Dual>,
    /// The motor torque per wing, for a model with a drive.
    pub motor_torque: Option<Dual>,
}

/// The right wing at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wing<T = f64> {
    /// Flapping angle `φ` (rad).
    pub phi: T,
    /// Flapping rate `φ̇` (rad/s).
    pub phi_dot: T,
    /// Pitch angle `α` (rad).
    pub alpha: T,
    /// Aerodynamic loads on the body (both wings, and the body's own if on).
    pub loads: crate::aero::Loads<T>,
}

/// Checks that `u` has `n` finite components.
pub fn check_count(name: &'static str, u: &[f64], n: usize) -> Result<()> {
    if u.len() != n {
        return Err(Error::Length { name, expected: n, got: u.len() });
    }
    if let Some(v) = u.iter().find(|v| !v.is_finite()) {
        return Err(Error::BadInput { name, value: *v, expected: "must be finite" });
    }
    Ok(())
}

/// A phase-locked RK4 integrator of a model's state, of the length the model declares, with the
/// [`PhaseCache`] of its grid.
#[derive(Debug, Clone)]
pub struct AnyStepper {
    h: f64,
    k: u64,
    x: Vec<f64>,
    cache: PhaseCache,
}

impl PartialEq for AnyStepper {
    /// The grid and the state (the cache holds nothing but what they determine).
    fn eq(&self, o: &Self) -> bool {
        (self.h, self.k, &self.x) == (o.h, o.k, &o.x)
    }
}

impl AnyStepper {
    /// At grid point `k` with state `x`, grid step `h` (s). `x` must have at least four and at most
    /// [`MAX_STATES`] components.
    pub fn at(h: f64, k: u64, x: Vec<f64>) -> Result<Self> {
        AnyStepper::with_cache(h, k, x, PhaseCache::new())
    }

    /// [`AnyStepper::at`] reusing a cache kept from an earlier stepper (a caller that holds the state between
    /// calls, such as a service session); [`AnyStepper::into_cache`] gives it back.
    pub fn with_cache(h: f64, k: u64, x: Vec<f64>, cache: PhaseCache) -> Result<Self> {
        if !(4..=MAX_STATES).contains(&x.len()) {
            return Err(Error::Length { name: "state", expected: 4, got: x.len() });
        }
        Ok(AnyStepper { h, k, x, cache })
    }

    /// The cache, to keep for the next stepper on the same grid.
    pub fn into_cache(self) -> PhaseCache {
        self.cache
    }

    /// Grid points passed.
    pub fn k(&self) -> u64 {
        self.k
    }

    /// Time of the current grid point (s).
    pub fn time(&self) -> f64 {
        self.k as f64 * self.h
    }

    /// The state.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// One grid step of `plant` with inputs `u` (checked by the caller). A new state outside the model's
    /// domain is refused with [`Error::Diverged`] and nothing changes.
    pub fn step(&mut self, plant: &dyn Periodic, u: &[f64]) -> Result<&[f64]> {
        let (cache, h) = (std::mem::take(&mut self.cache), self.h);
        let stepped = self.step_with(&|t, y, dy| plant.rhs_cached(&cache, h, t, y, u, dy)).map(|_| ());
        self.cache = cache;
        stepped.map(|_| self.x.as_slice())
    }

    /// Grid step (s).
    pub fn h(&self) -> f64 {
        self.h
    }

    /// One grid step of any field `dy = f(t, y)` on this state (a model with states riding along, such
    /// as the inertial position).
    pub fn step_with(&mut self, f: &impl Fn(f64, &[f64], &mut [f64])) -> Result<&[f64]> {
        if self.k % crate::cancel::POLL_EVERY == 0 {
            crate::cancel::check()?;
        }
        let (t, h) = (self.time(), self.h);
        let mut next = [0.0; MAX_STATES];
        rk4(f, t, &self.x, h, &mut next);
        let next = &next[..self.x.len()];
        check(next, t + h)?;
        self.x.copy_from_slice(next);
        self.k += 1;
        Ok(&self.x)
    }

    /// The state at `t` (s), at or after the current grid point and before the next: a partial RK4 step
    /// from the current grid point; the grid does not move (as [`crate::stepper::Stepper::state_at`]).
    pub fn state_at(&self, t: f64, f: &impl Fn(f64, &[f64], &mut [f64])) -> Result<Vec<f64>> {
        let Some(dt) = crate::stepper::partial_step(t, self.time(), self.h)? else {
            return Ok(self.x.clone());
        };
        let mut next = [0.0; MAX_STATES];
        rk4(f, self.time(), &self.x, dt, &mut next);
        let next = &next[..self.x.len()];
        check(next, t)?;
        Ok(next.to_vec())
    }
}

/// One RK4 step of length `h` from `x` at `t` into `out`: the arithmetic of `sim::rk4_step`, term for term.
#[inline]
fn rk4(f: &impl Fn(f64, &[f64], &mut [f64]), t: f64, x: &[f64], h: f64, out: &mut [f64; MAX_STATES]) {
    let n = x.len();
    let ([mut k1, mut k2, mut k3, mut k4], mut y) = ([[0.0; MAX_STATES]; 4], [0.0; MAX_STATES]);
    f(t, x, &mut k1[..n]);
    (0..n).for_each(|i| y[i] = x[i] + 0.5 * h * k1[i]);
    f(t + 0.5 * h, &y[..n], &mut k2[..n]);
    (0..n).for_each(|i| y[i] = x[i] + 0.5 * h * k2[i]);
    f(t + 0.5 * h, &y[..n], &mut k3[..n]);
    (0..n).for_each(|i| y[i] = x[i] + h * k3[i]);
    f(t + h, &y[..n], &mut k4[..n]);
    (0..n).for_each(|i| out[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
}

/// The domain check of every stepper: body state in [`crate::sim::LIMITS`], everything finite.
fn check(x: &[f64], t: f64) -> Result<()> {
    let body: [f64; 4] = std::array::from_fn(|i| x[i]);
    if crate::stepper::in_domain(&body) && x.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::Diverged { time: t, state: body.to_vec() })
    }
}

/// One beat of `plant` with inputs `u` held, from `x0` at `t = 0` on `steps` grid steps: the end state, and
/// the smallest and largest pitch rate on the grid.
pub fn one_beat(plant: &dyn Periodic, u: &[f64], x0: &[f64], steps: usize) -> Result<(Vec<f64>, [f64; 2])> {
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
    pub exponents: Vec<crate::linearize::Pole>,
    /// Peak-to-peak pitch rate over the beat (rad/s).
    pub q_ripple: f64,
    /// `‖x(T) − x(0)‖` at the solution.
    pub residual: f64,
}

/// The periodic orbit of `plant` at inputs `u` by Newton's method on `x(T) = x(0)` from `guess` (the
/// monodromy matrix by central differences, relative steps of 1e-6), then its multipliers: the beat map
/// analysis of every model, whatever its number of states.
pub fn orbit(plant: &dyn Periodic, u: &[f64], guess: &[f64], steps_per_beat: usize) -> Result<Orbit> {
    crate::sim::check_steps_per_beat(steps_per_beat)?;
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
        let mono = crate::linearize::central_jacobian(map, &x, step)?;
        if r.norm() < 1e-12 {
            let mut multipliers = crate::linearize::eigenvalues(&mono)?;
            crate::linearize::sort_multipliers(&mut multipliers);
            let exponents = crate::linearize::exponents_of(&multipliers, plant.period());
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
