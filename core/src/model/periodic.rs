//! A time-periodic plant as the adapters see it: the states and inputs the model declares, and its vector
//! field on slices. Service sessions (and whatever else steps "a model" without knowing which) hold a
//! `dyn Periodic` and a [`crate::integrate::stepper::AnyStepper`], so a new model is its own file plus an
//! `impl Periodic`, and the adapters carry its state and inputs by the names it declares.

use crate::error::{Error, Result};
use crate::model::dual::Dual;
use crate::model::phase::PhaseCache;
use crate::model::wind::Air;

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
    /// `dx = f(t, x, u)` in the wind `air` held on top of the model's own (an adapter's wind input;
    /// [`Air::STILL`] for none); `x`, `dx` have [`Periodic::states`]' length, `u` [`Periodic::inputs`]'.
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], air: Air, dx: &mut [f64]);
    /// [`Periodic::rhs`] on a phase-locked grid of step `h` with `u` and `air` held over the step, reusing
    /// what depends on the wing phase alone through `cache` ([`crate::model::phase`]); `half` is the stage's
    /// half-step index in the beat when the stepper knows it ([`crate::model::grid_field::GridField`]). A
    /// model with nothing to reuse (its wing is a state) evaluates its field.
    #[allow(clippy::too_many_arguments)] // the field's arguments and the grid's three
    #[inline]
    fn rhs_cached(
        &self,
        _cache: &PhaseCache,
        _h: f64,
        t: f64,
        _half: Option<usize>,
        x: &[f64],
        u: &[f64],
        air: Air,
        dx: &mut [f64],
    ) {
        self.rhs(t, x, u, air, dx)
    }
    /// The right wing's angles and the aerodynamic loads at `t` in state `x` with inputs `u` and the wind
    /// `air` on top of the model's own (what the FMUs and plots read besides the state).
    fn wing(&self, t: f64, x: &[f64], u: &[f64], air: Air) -> Wing;
    /// The flapping drive's motor torque per wing (N m), for a model with a drive.
    fn motor_torque(&self, _t: f64, _x: &[f64], _u: &[f64]) -> Option<f64> {
        None
    }
    /// The field, the wing and the motor torque on dual numbers: their values and their exact derivatives
    /// along the direction seeded in the dual parts of `x`, `u` and the wind `air` (a Jacobian-vector
    /// product in one evaluation). `None` for a model that does not provide it.
    fn tangent(&self, _t: f64, _x: &[Dual], _u: &[Dual], _air: Air<Dual>, _dx: &mut [Dual]) -> Option<Tangent> {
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
    pub loads: crate::model::aero::Loads<T>,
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
