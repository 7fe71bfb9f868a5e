//! Model 3 (thesis section 2.2.4; eq. 2.28 without the `α` row): a drive turns the wings, so the flap
//! angle `φ` is a state and the hinge torque `τ` the input. The wing pitch `α` stays prescribed by
//! eq. 2.25 with the controls `α_m`, `α₀`; `φ₀` is no longer a kinematic input but the offset of the flap
//! reference the inner loop tracks ([`crate::control::flap_loop`]).
//!
//! The body rows are Model 2's Newton–Euler equations for body plus wings, with `φ̈` moved to the left as an
//! unknown. The thesis's printed `φ` row has undefined entries (`m68`, the (6,6) slot), so the flap row is
//! derived here: the moment balance of the right wing about its hinge, projected on the flapping axis
//! `z_sp` (the projection removes every hinge reaction except the drive torque), summed over the two
//! mirror-image wings. Assembled this way the mass matrix on `[u̇, ẇ, q̇, φ̈]` must come out symmetric
//! (a check of both derivations, tested), and internal torques — drive, spring, damper — must leave the
//! momentum of body plus wings unchanged (tested with aerodynamics and gravity off).
//!
//! The actuator of eq. 5.2, `τ = J φ̈ + B φ̇ + K φ` plus the torque `τ_w` delivered to the wing, is part of
//! the plant: `J` adds to the flap inertia, `B φ̇` and `K φ` oppose the motor ([`Actuator`]).
//!
//! State `[u, w, θ, q, φ, φ̇]`.

use crate::error::{Error, Result};
use crate::model::dual::Real;
use crate::model::dynamics::{relative_to, Model, Plant, WingMotion};
use crate::model::frames::WingFrame;
use crate::model::kinematics::{wing_angles_with, WingAngles};
use crate::model::params::{Controls, Params};
use crate::model::wind::Air;
use nalgebra::Vector3;
use serde::Serialize;

/// Model 3's state `[u, w, θ, q, φ, φ̇]`.
pub type State3 = [f64; 6];

/// Names of the state components, in order.
pub const STATE_NAMES: [&str; 6] = ["u", "w", "theta", "q", "phi", "phi_dot"];
/// Units of the state components.
pub const STATE_UNITS: [&str; 6] = ["m/s", "m/s", "rad", "rad/s", "rad", "rad/s"];

/// The flapping drive of eq. 5.2, per wing: the motor's torque `τ` equals `J φ̈ + B φ̇ + K φ` plus the torque
/// it delivers to the wing. The thesis gives no values; [`Actuator::resonant`] chooses them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Actuator {
    /// Rotor and transmission inertia reflected to the flap axis, `J` (kg m²).
    pub inertia: f64,
    /// Viscous loss, `B` (N m s/rad).
    pub damping: f64,
    /// Spring about `φ = 0`, `K` (N m/rad).
    pub stiffness: f64,
}

impl Actuator {
    /// An ideal torque source: no rotor inertia, loss or spring.
    pub const IDEAL: Actuator = Actuator { inertia: 0.0, damping: 0.0, stiffness: 0.0 };

    /// The project's default drive: rotor inertia equal to the wing's flap inertia (`J / I_w`)...
    pub const DEFAULT_ROTOR_RATIO: f64 = 1.0;
    /// ...and a mechanical quality factor of 5 (see [`Actuator::resonant`] and `docs/model.md`).
    pub const DEFAULT_QUALITY: f64 = 5.0;

    /// [`Actuator::resonant`] with the default rotor ratio and quality factor.
    pub fn default_for(params: &Params) -> Result<Actuator> {
        Actuator::resonant(params, Self::DEFAULT_ROTOR_RATIO, Self::DEFAULT_QUALITY)
    }

    /// A resonant drive as flapping-wing vehicles use (an elastic element at the wing root): rotor inertia
    /// `J = rotor_ratio · I_w`, the spring tuning `(I_w + J)` to resonate at the flapping frequency `ω`,
    /// `K = (I_w + J) ω²`, and the loss for a mechanical quality factor `quality` (without air),
    /// `B = (I_w + J) ω / quality`. `I_w` is the wing's flap inertia ([`wing_flap_inertia`]).
    pub fn resonant(params: &Params, rotor_ratio: f64, quality: f64) -> Result<Actuator> {
        if !(rotor_ratio.is_finite() && rotor_ratio >= 0.0) {
            return Err(Error::OutOfRange {
                name: "rotor_ratio",
                value: rotor_ratio,
                expected: "must be finite and >= 0",
            });
        }
        if !(quality.is_finite() && quality > 0.0) {
            return Err(Error::OutOfRange { name: "quality", value: quality, expected: "must be finite and > 0" });
        }
        let wing = wing_flap_inertia(params);
        let i = wing * (1.0 + rotor_ratio);
        let w = params.stroke.omega();
        Ok(Actuator { inertia: rotor_ratio * wing, damping: i * w / quality, stiffness: i * w * w })
    }

    fn validate(&self) -> Result<()> {
        for (name, value) in [("inertia", self.inertia), ("damping", self.damping), ("stiffness", self.stiffness)] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(Error::OutOfRange { name, value, expected: "must be finite and >= 0" });
            }
        }
        Ok(())
    }
}

/// The wing's inertia about its flapping axis through the hinge (kg m²): a plate of span `b` and chord `c`
/// hinged at its root, `M_w (b²/3 + c² cos²α / 12)`, with `cos²α` at its beat mean of ½ (the chordwise part is
/// 3 % of the total for the hawkmoth).
pub fn wing_flap_inertia(params: &Params) -> f64 {
    let v = &params.vehicle;
    v.wing_mass * (v.wing_span * v.wing_span / 3.0 + v.wing_chord * v.wing_chord / 24.0)
}

/// The air's added inertia about the flap axis of one wing at `α = 90°` (kg m²), strip theory: the plate's
/// flap motion normal to itself, `r φ̇ sin α` at radius `r`, carries the air of a cylinder of the chord's
/// diameter, `ρ π c²/4` per unit span, so `I_a = ρ π c² b³ / 12` (times `sin²α`). The pitch rotation's share
/// and the reaction on the body are left out.
pub fn added_flap_inertia(params: &Params) -> f64 {
    let v = &params.vehicle;
    v.air_density * std::f64::consts::PI * v.wing_chord * v.wing_chord * v.wing_span.powi(3) / 12.0
}

/// Model 3: the Model 2 vehicle with its flap angle driven through an [`Actuator`].
#[derive(Debug, Clone)]
pub struct Plant3 {
    body: Plant,
    actuator: Actuator,
}

/// `M [u̇, ẇ, q̇, φ̈] = F` at one instant: the mass matrix as assembled (rows 1–3 from the body's equations,
/// row 4 from the flap balance; not symmetrised) and the generalised forces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct System3<T = f64> {
    /// Mass matrix.
    pub mass: [[T; 4]; 4],
    /// Generalised forces; the last is twice the flap balance (two wings), so that `mass` is symmetric.
    pub force: [T; 4],
}

impl Plant3 {
    /// Validates the parameters (as Model 2's) and the actuator.
    pub fn new(params: Params, actuator: Actuator) -> Result<Self> {
        actuator.validate()?;
        Ok(Plant3 { body: Plant::new(params, Model::M2)?, actuator })
    }

    /// The same plant with every aerodynamic load switched off (for conservation checks).
    pub fn without_aero(mut self) -> Self {
        self.body = self.body.without_aero();
        self
    }

    /// The same vehicle flying in a time-varying wind ([`Plant::with_wind`]: a run samples it at each grid
    /// point and holds it over the step).
    pub fn with_wind(mut self, wind: std::sync::Arc<crate::model::wind::Wind>) -> Self {
        self.body = self.body.with_wind(wind);
        self
    }

    /// The Model 2 plant with the same parameters: what Model 3 becomes when `φ` follows eq. 2.24 exactly.
    pub fn body(&self) -> &Plant {
        &self.body
    }

    /// The drive.
    pub fn actuator(&self) -> &Actuator {
        &self.actuator
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        self.body.params()
    }

    /// Wing-beat period (s).
    pub fn period(&self) -> f64 {
        self.body.period()
    }

    /// The wing angles at `t`: `φ`, `φ̇` from the state, `α` and its rates prescribed by eq. 2.25.
    #[inline]
    fn angles<T: Real>(&self, t: f64, x: &[T; 6], c: &[T; 3]) -> WingAngles<T> {
        let mut a = wing_angles_with(&self.body.params().stroke, c, t);
        a.phi = x[4];
        a.phi_dot = x[5];
        a.phi_ddot = T::cst(0.0);
        a
    }

    fn body_state<T: Real>(x: &[T; 6]) -> [T; 4] {
        [x[0], x[1], x[2], x[3]]
    }

    /// The equations of motion at time `t` with per-wing motor torque `torque` (N m) and controls `c`
    /// (`φ₀` unused: the flap angle is the state).
    pub fn system(&self, t: f64, x: &State3, torque: f64, c: &Controls) -> System3 {
        self.system_on(t, x, torque, c)
    }

    /// [`Plant3::system`] on any scalar.
    #[inline]
    pub fn system_on<T: Real>(&self, t: f64, x: &[T; 6], torque: T, c: &[T; 3]) -> System3<T> {
        self.system_in(t, x, torque, c, Air { horizontal: T::cst(0.0), vertical: T::cst(0.0) })
    }

    /// [`Plant3::system_on`] with the wind `extra` held on top of the plant's own.
    #[inline]
    pub fn system_in<T: Real>(&self, t: f64, x: &[T; 6], torque: T, c: &[T; 3], extra: Air<T>) -> System3<T> {
        let a = self.angles(t, x, c);
        let f = self.body.frame(&a);
        self.system_at(x, torque, &a, &f, self.body.air_with(extra))
    }

    #[inline]
    fn system_at<T: Real>(
        &self,
        x: &[T; 6],
        torque: T,
        a: &WingAngles<T>,
        f: &WingFrame<T>,
        air: Option<[T; 2]>,
    ) -> System3<T> {
        let v = &self.body.params().vehicle;
        let body = Self::body_state(x);
        let [u, w, theta, q] = body;
        let l = self.body.loads_in(&body, a, f, air);
        // Body rows with φ̈ = 0 (a.phi_ddot is zero): Model 2's terms.
        let ([m13, m23, m33], [f1, f2, f3]) = self.body.model2_terms(&body, a, f, &l);
        let mt = self.body.total_mass();
        let mw = v.wing_mass;
        let e = f.ez;
        let rho = f.ey1 * T::cst(0.5 * v.wing_span);
        let wm = self.body.wing_motion(q, a, f);
        let r = wm.r;
        // The φ̈ column of the body rows: wing C.G. acceleration (z_sp × ρ) φ̈, wing angular acceleration z_sp φ̈.
        let e_rho = e.cross(&rho);
        let ie = self.body.wing_inertia_times(f, &e);
        let col =
            [e_rho.x * (2.0 * mw), e_rho.z * (2.0 * mw), (r.z * e_rho.x - r.x * e_rho.z) * (2.0 * mw) + ie.y * 2.0];
        // The flap row: z_sp · [I α_w + ω × Iω + M_w ρ × a_G] = τ_w + z_sp · (M_aero + ρ × M_w g), per wing.
        let y = Vector3::y();
        let iy = self.body.wing_inertia_times(f, &y);
        let row = [
            e.dot(&rho.cross(&Vector3::x())) * (2.0 * mw),
            e.dot(&rho.cross(&Vector3::z())) * (2.0 * mw),
            e.dot(&iy) * 2.0 + e.dot(&rho.cross(&y.cross(&r))) * (2.0 * mw),
            // e_rho · e_rho is nalgebra's norm_squared of a 3-vector, term for term.
            e.dot(&ie) * 2.0 + e_rho.dot(&e_rho) * (2.0 * mw) + 2.0 * self.actuator.inertia,
        ];
        let zero = T::cst(0.0);
        let omega_b = Vector3::new(zero, q, zero);
        let h0 = self.angular_rate_terms(&wm, q, a, f);
        let b0 = omega_b.cross(&omega_b.cross(&r))
            + omega_b.cross(&wm.r_dot_rel) * T::cst(2.0)
            + e.cross(&wm.r_dot_rel) * a.phi_dot;
        let a_g0 = Vector3::new(q * w, zero, -q * u) + b0;
        let (st, ct) = theta.sin_cos();
        let g = Vector3::new(st * -v.gravity, zero, ct * v.gravity);
        let aero = if self.body.aero_on() {
            let (ua, wa) = relative_to(&body, air);
            self.body.wing.flap_hinge_moment(ua, wa, q, f, a)
        } else {
            zero
        };
        let act = &self.actuator;
        let tau_w = torque - x[5] * act.damping - x[4] * act.stiffness;
        let mut f4 =
            (tau_w + aero + e.dot(&rho.cross(&(g * T::cst(mw)))) - e.dot(&h0) - e.dot(&rho.cross(&a_g0)) * mw) * 2.0;
        let mut row = row;
        if self.body.aero_on() && v.flap_added_mass {
            // The air's moment on the flapping plate, −I_a (sin²α φ̈ + sin α cos α α̇ φ̇) per wing: its φ̈ part
            // is flap inertia (the diagonal, so the matrix stays symmetric), the rest a force.
            let ia = added_flap_inertia(self.body.params());
            let (sa, ca) = (f.sin_alpha, f.cos_alpha);
            row[3] += sa * sa * (2.0 * ia);
            f4 -= sa * ca * a.alpha_dot * x[5] * (2.0 * ia);
        }
        System3 {
            mass: [[T::cst(mt), zero, m13, col[0]], [zero, T::cst(mt), m23, col[1]], [m13, m23, m33, col[2]], row],
            force: [f1, f2, f3, f4],
        }
    }

    /// The wing's `I α₀ + ω × I ω` (about its C.G., body axes): its rate of angular momentum with the body's
    /// pitch acceleration and the flap acceleration left out (they are the mass matrix's).
    #[inline]
    fn angular_rate_terms<T: Real>(&self, wm: &WingMotion<T>, q: T, a: &WingAngles<T>, f: &WingFrame<T>) -> Vector3<T> {
        let zero = T::cst(0.0);
        let omega_b = Vector3::new(zero, q, zero);
        let omega_rel = wm.omega - omega_b;
        let alpha0 = f.ey1 * a.alpha_ddot + f.ez.cross(&f.ey1) * (a.alpha_dot * a.phi_dot) + omega_b.cross(&omega_rel);
        self.body.wing_inertia_times(f, &alpha0) + wm.omega.cross(&self.body.wing_inertia_times(f, &wm.omega))
    }

    /// The torque (per wing, N m) the wing's pitch actuator delivers about the pitch axis `y'` through the
    /// hinge to hold the prescribed `α(t)`, in state `x` with flap acceleration `phi_ddot` and body
    /// accelerations `acc = [u̇, ẇ, q̇]`: `y' · (I α_w + ω × I ω) − y' · M_aero`. The wing's C.G. lies on the
    /// pitch axis, so neither gravity nor the C.G.'s acceleration has a moment about it, and the hinge's
    /// reactions (its force, the flap torque about `z_sp`, the constraint about `z_sp × y'`) none along it.
    pub fn pitch_torque(&self, t: f64, x: &State3, phi_ddot: f64, acc: &[f64; 3], c: &Controls) -> f64 {
        let a = self.angles(t, x, c);
        let f = self.body.frame(&a);
        let h0 = self.angular_rate_terms(&self.body.wing_motion(x[3], &a, &f), x[3], &a, &f);
        let h = h0
            + self.body.wing_inertia_times(&f, &f.ez) * phi_ddot
            + self.body.wing_inertia_times(&f, &Vector3::y()) * acc[2];
        let (ua, wa) = relative_to(&Self::body_state(x), self.body.air_with(Air::STILL));
        let aero = if self.body.aero_on() { self.body.wing.pitch_hinge_moment(ua, wa, x[3], &f, &a) } else { 0.0 };
        f.ey1.dot(&h) - aero
    }

    /// The vector field `ẋ = f(t, x, τ)`. A singular mass matrix (impossible for positive masses) gives
    /// NaN, which every stepper reports as divergence.
    #[inline]
    pub fn rhs(&self, t: f64, x: &State3, torque: f64, c: &Controls) -> State3 {
        self.rhs_on(t, x, torque, c)
    }

    /// [`Plant3::rhs`] on any scalar: with [`crate::model::dual::Dual`] arguments, the field and its derivative
    /// along their seeded direction.
    #[inline]
    pub fn rhs_on<T: Real>(&self, t: f64, x: &[T; 6], torque: T, c: &[T; 3]) -> [T; 6] {
        self.rhs_in(t, x, torque, c, Air { horizontal: T::cst(0.0), vertical: T::cst(0.0) })
    }

    /// [`Plant3::rhs_on`] with the wind `extra` held on top of the plant's own.
    #[inline]
    pub fn rhs_in<T: Real>(&self, t: f64, x: &[T; 6], torque: T, c: &[T; 3], extra: Air<T>) -> [T; 6] {
        let s = self.system_in(t, x, torque, c, extra);
        let acc = T::solve_spd4(&s.mass, &s.force).unwrap_or([T::cst(f64::NAN); 4]);
        [acc[0], acc[1], x[3], acc[2], x[5], acc[3]]
    }

    /// The motor torque (per wing) that gives the flap acceleration `phi_ddot` in state `x`: inverse
    /// dynamics of the flap row after the body rows are solved with that `φ̈`. Returns the torque and the body
    /// accelerations `[u̇, ẇ, q̇]`.
    pub fn torque_for(&self, t: f64, x: &State3, phi_ddot: f64, c: &Controls) -> Result<(f64, [f64; 3])> {
        let s = self.system(t, x, 0.0, c);
        let m = nalgebra::Matrix3::from_fn(|i, j| s.mass[i][j]);
        let rhs = nalgebra::Vector3::from_fn(|i, _| s.force[i] - s.mass[i][3] * phi_ddot);
        let acc =
            m.cholesky().ok_or(Error::Numerical("Model 3's body mass matrix is not positive definite"))?.solve(&rhs);
        let row = &s.mass[3];
        let lhs = row[0] * acc[0] + row[1] * acc[1] + row[2] * acc[2] + row[3] * phi_ddot;
        Ok(((lhs - s.force[3]) / 2.0, [acc[0], acc[1], acc[2]]))
    }

    /// Linear momentum (inertial axes) and angular momentum about the system's centre of mass of body
    /// plus both wings, as [`Plant::momentum`]. The drive's rotors spin in opposite senses on the two sides,
    /// so theirs cancel.
    pub fn momentum(&self, t: f64, x: &State3, c: &Controls) -> ([f64; 2], f64) {
        self.body.momentum_at(&Self::body_state(x), &self.angles(t, x, c))
    }

    /// Aerodynamic loads (wings + body) in state `x`, with the flap where the state has it.
    pub fn loads(&self, t: f64, x: &State3, c: &Controls) -> crate::model::aero::Loads {
        let a = self.angles(t, x, c);
        let f = self.body.frame(&a);
        self.body.loads_in(&Self::body_state(x), &a, &f, self.body.air_with(Air::STILL))
    }

    /// The right wing's angles (the flap from the state) and the loads at `t` in state `x` with controls `c`.
    pub fn wing_at(&self, t: f64, x: &State3, c: &Controls) -> crate::model::periodic::Wing {
        self.wing_in(t, x, c, Air::STILL)
    }

    /// [`Plant3::wing_at`] on any scalar, with the wind `extra` held on top of the plant's own.
    pub fn wing_in<T: Real>(&self, t: f64, x: &[T; 6], c: &[T; 3], extra: Air<T>) -> crate::model::periodic::Wing<T> {
        let a = self.angles(t, x, c);
        let f = self.body.frame(&a);
        let loads = self.body.loads_in(&Self::body_state(x), &a, &f, self.body.air_with(extra));
        crate::model::periodic::Wing { phi: x[4], phi_dot: x[5], alpha: a.alpha, loads }
    }

    /// The aerodynamic flap moment on the right wing (N m) in state `x`.
    pub fn flap_hinge_moment(&self, t: f64, x: &State3, c: &Controls) -> f64 {
        let a = self.angles(t, x, c);
        let f = self.body.frame(&a);
        let body = Self::body_state(x);
        let (u, w) = relative_to(&body, self.body.air_with(Air::STILL));
        self.body.wing.flap_hinge_moment(u, w, body[3], &f, &a)
    }
}

/// Model 3's state.
pub const STATE_SIGNALS: [crate::model::periodic::Signal; 6] = {
    use crate::model::dynamics::BODY_SIGNALS as B;
    [
        B[0],
        B[1],
        B[2],
        B[3],
        crate::model::periodic::Signal { name: "phi", unit: "rad", description: "flapping angle of the right wing" },
        crate::model::periodic::Signal {
            name: "phi_dot",
            unit: "rad/s",
            description: "flapping rate of the right wing",
        },
    ]
};
