//! Equations of motion of the body under the periodic wing loads.
//!
//! - **Model 1** (eq. 2.6): the body alone, the wings massless.
//! - **Model 2** (first four rows of eq. 2.28): the body with the inertia of two rigid wings whose motion
//!   is prescribed by the stroke. The coupling is derived here from Newton–Euler for the three bodies
//!   (eqs. 2.9–2.21) instead of taken from the printed mass matrix; the printed `m14`,
//!   `m24` are reproduced exactly, and the tests check conservation of linear momentum and of angular
//!   momentum about the system's centre of mass with aerodynamics and gravity off.
//!
//! The wing inertia tensor is taken about the wing's own centre of mass, a thin plate
//! `M_w/12 · diag(b², c², b² + c²)`: eq. 2.7 is the same plate about the hinge, and using it together with
//! the explicit `M_w R_w × a` terms of eq. 2.18 would count the parallel-axis part twice.
//!
//! State `x = [u, w, θ, q]`: body velocity along `x_b`, `z_b` (m/s), pitch angle (rad), pitch rate (rad/s).

use crate::error::{Error, Result};
use crate::model::aero::{BodyAero, Loads, WingAero};
use crate::model::dual::Real;
use crate::model::frames::WingFrame;
use crate::model::kinematics::{
    wing_angles, wing_angles_at, wing_angles_with, Inertial, Kinematics, Phase, WingAngles,
};
use crate::model::params::{Controls, Params, Stroke};
use crate::model::wind::Air;
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Body state `[u, w, θ, q]`.
pub type State = [f64; 4];

/// Names of the state components, in order.
pub const STATE_NAMES: [&str; 4] = ["u", "w", "theta", "q"];
/// Units of the state components.
pub const STATE_UNITS: [&str; 4] = ["m/s", "m/s", "rad", "rad/s"];

/// Which equations of motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Model {
    /// Body only, massless wings (eq. 2.6).
    M1,
    /// Body with wing inertia, prescribed wing motion (eq. 2.28, first four rows).
    M2,
}

impl Model {
    /// `"m1"` or `"m2"`.
    pub fn name(self) -> &'static str {
        match self {
            Model::M1 => "m1",
            Model::M2 => "m2",
        }
    }

    /// `"Model 1"` or `"Model 2"`, as the thesis names them (figure titles, reports).
    pub fn title(self) -> &'static str {
        match self {
            Model::M1 => "Model 1",
            Model::M2 => "Model 2",
        }
    }
}

impl std::str::FromStr for Model {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "m1" | "1" => Ok(Model::M1),
            "m2" | "2" => Ok(Model::M2),
            _ => Err(Error::UnknownName { kind: "model", got: crate::error::echo(s), expected: "m1, m2".into() }),
        }
    }
}

/// A validated configuration with everything the right-hand side needs precomputed.
#[derive(Debug, Clone)]
pub struct Plant {
    params: Params,
    model: Model,
    sin_beta: f64,
    cos_beta: f64,
    pub(crate) wing: WingAero,
    body: Option<BodyAero>,
    aero_on: bool,
    /// Wing inertia about its C.G. in wing axes `(x_w, y_w, z_w)`.
    wing_inertia: Vector3<f64>,
    /// The steady wind in earth axes `(x_e, z_e)` (`z_e` down), `None` in still air (the still-air field is
    /// then the same to the bit).
    wind: Option<[f64; 2]>,
    /// Gusts and turbulence on top of it, for the time-domain fields.
    gusts: Option<std::sync::Arc<crate::model::wind::Wind>>,
}

/// A wind of `f64`s as the air of a field on any scalar (a constant: no derivative).
#[inline]
fn steady<T: Real>(air: Option<[f64; 2]>) -> Option<[T; 2]> {
    air.map(|a| a.map(T::cst))
}

/// `[u, w] − R(θ) W` for the air moving at `air` (earth axes `(x_e, z_e)`, `None`: still): the body's
/// velocity relative to the air in body axes, what the aerodynamics see (the inertial dynamics keep the
/// ground velocity).
#[inline]
pub(crate) fn relative_to<T: Real>(x: &[T; 4], air: Option<[T; 2]>) -> (T, T) {
    match air {
        None => (x[0], x[1]),
        Some([wx, wz]) => {
            let (s, c) = x[2].sin_cos();
            (x[0] - (c * wx - s * wz), x[1] - (s * wx + c * wz))
        }
    }
}

/// Inertial and gravitational quantities of the right wing at one instant, shared by the equations of
/// motion and the momentum check.
pub(crate) struct WingMotion<T: Real = f64> {
    /// Wing C.G. relative to the body C.G. (body axes).
    pub(crate) r: Vector3<T>,
    /// Velocity of the wing C.G. relative to the body frame.
    pub(crate) r_dot_rel: Vector3<T>,
    /// Absolute angular velocity of the wing.
    pub(crate) omega: Vector3<T>,
}

impl Plant {
    /// Validates the parameters and precomputes the constants.
    pub fn new(params: Params, model: Model) -> Result<Self> {
        params.validate()?;
        let v = &params.vehicle;
        let (sin_beta, cos_beta) = params.stroke.stroke_plane.sin_cos();
        let wing = WingAero {
            half_rho_area: 0.5 * v.air_density * v.wing_area,
            hinge: Vector3::new(v.hinge_offset, v.body_radius, 0.0),
            cp_chord: v.wing_chord / 4.0,
            cp_span: v.r2_hat * v.wing_span,
            flap_arm_span: if v.blade_element_flap_moment {
                v.r3_hat.powi(3) / (v.r2_hat * v.r2_hat) * v.wing_span
            } else {
                v.r2_hat * v.wing_span
            },
            pitch_rate_gain: f64::from(u8::from(v.pitch_rate_aero)),
            body_rate_gain: f64::from(u8::from(v.body_rate_aero)),
        };
        let body = v.body_forces.then_some(BodyAero {
            half_rho_area: 0.5 * v.air_density * v.body_area,
            drag: v.body_drag_coefficient,
            lift: v.body_lift_coefficient,
            cp_offset: v.body_cp_offset,
        });
        let (b, c, m) = (v.wing_span, v.wing_chord, v.wing_mass);
        let wing_inertia = Vector3::new(m * b * b / 12.0, m * c * c / 12.0, m * (b * b + c * c) / 12.0);
        let wind =
            (v.wind_horizontal != 0.0 || v.wind_vertical != 0.0).then_some([v.wind_horizontal, -v.wind_vertical]);
        Ok(Plant { params, model, sin_beta, cos_beta, wing, body, aero_on: true, wing_inertia, wind, gusts: None })
    }

    /// The same plant with the flap amplitude `φ_m` (rad) set to `flap_amplitude` (checked like the
    /// parameter): the fourth stroke control of the amplitude servo.
    pub fn with_flap_amplitude(&self, flap_amplitude: f64) -> Result<Plant> {
        let mut p = self.params;
        p.stroke.flap_amplitude = flap_amplitude;
        let mut out = Plant::new(p, self.model)?;
        out.aero_on = self.aero_on;
        out.gusts = self.gusts.clone();
        Ok(out)
    }

    /// The same plant with every aerodynamic load switched off (for conservation checks).
    pub fn without_aero(mut self) -> Self {
        self.aero_on = false;
        self
    }

    /// Whether aerodynamic loads are on ([`Plant::without_aero`] turns them off).
    pub(crate) fn aero_on(&self) -> bool {
        self.aero_on
    }

    /// The parameters this plant was built from.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// Which equations of motion.
    pub fn model(&self) -> Model {
        self.model
    }

    /// The stroke with the given controls.
    #[inline]
    pub fn stroke(&self, c: &Controls) -> Stroke {
        self.params.stroke.with_controls(*c)
    }

    /// Wing-beat period (s).
    pub fn period(&self) -> f64 {
        self.params.stroke.period()
    }

    /// Frames of the right wing for these angles.
    #[inline]
    pub fn frame<T: Real>(&self, a: &WingAngles<T>) -> WingFrame<T> {
        WingFrame::new(self.sin_beta, self.cos_beta, a.phi, a.alpha)
    }

    /// Aerodynamic loads (wings + body if enabled) on state `x` at time `t`.
    #[inline]
    pub fn loads(&self, t: f64, x: &State, c: &Controls) -> Loads {
        let a = wing_angles(&self.stroke(c), t);
        self.loads_in(x, &a, &self.frame(&a), self.air_with(Air::STILL))
    }

    /// The loads in the steady wind (what the averaged models, which have no time, see).
    #[inline]
    pub(crate) fn loads_at<T: Real>(&self, x: &[T; 4], a: &WingAngles<T>, f: &WingFrame<T>) -> Loads<T> {
        self.loads_in(x, a, f, steady(self.wind))
    }

    /// The loads in the air moving at `air` (earth axes `(x_e, z_e)`, `None`: still).
    #[inline]
    pub(crate) fn loads_in<T: Real>(
        &self,
        x: &[T; 4],
        a: &WingAngles<T>,
        f: &WingFrame<T>,
        air: Option<[T; 2]>,
    ) -> Loads<T> {
        if !self.aero_on {
            let zero = T::cst(0.0);
            return Loads { fx: zero, fz: zero, my: zero };
        }
        let (u, w) = relative_to(x, air);
        let q = x[3];
        let l = self.wing.loads(u, w, q, f, a);
        match &self.body {
            Some(b) => l + b.loads(u, w, q),
            None => l,
        }
    }

    /// The same plant flying in a wind that changes with time (gusts, turbulence), on top of the steady wind
    /// of its parameters. Its fields do not read it: a run samples it at each grid point and holds it over
    /// the step ([`Plant::wind_held_at`]), as a co-simulation holds a wind input over its communication
    /// step, so that the built-in wind and one fed in from outside give the same run.
    pub fn with_wind(mut self, wind: std::sync::Arc<crate::model::wind::Wind>) -> Self {
        self.gusts = Some(wind);
        self
    }

    /// Whether the plant flies in a time-varying wind ([`Plant::with_wind`]).
    pub fn has_gusts(&self) -> bool {
        self.gusts.is_some()
    }

    /// The time-varying wind at `t` that a step starting there holds ([`Plant::with_wind`]); still air
    /// without one.
    #[inline]
    pub fn wind_held_at(&self, t: f64) -> Air {
        self.gusts.as_ref().map_or(Air::STILL, |g| {
            let [h, v] = g.at(t);
            Air::new(h, v)
        })
    }

    /// The air with `extra` (a wind held over the call) on top of the steady wind, in earth axes
    /// `(x_e, z_e)`; `None` in still air, so that the still-air field runs unchanged.
    #[inline]
    pub fn air_with<T: Real>(&self, extra: Air<T>) -> Option<[T; 2]> {
        if extra.is_still() {
            return steady(self.wind);
        }
        let [sx, sz] = self.wind.unwrap_or([0.0; 2]);
        Some([extra.horizontal + sx, -extra.vertical + sz])
    }

    /// Angle of attack of the right wing (rad) on state `x` at time `t`.
    pub fn angle_of_attack(&self, t: f64, x: &State, c: &Controls) -> f64 {
        let a = wing_angles(&self.stroke(c), t);
        let (u, w) = relative_to(x, self.air_with(Air::STILL));
        self.wing.angle_of_attack(u, w, x[3], &self.frame(&a), &a)
    }

    /// The time-periodic vector field `ẋ = f(x, t)` with the stroke controls `c`, as derived (a run on the
    /// grid evaluates the same field compiled per phase, [`crate::model::slot`]; the two agree to rounding).
    #[inline]
    pub fn rhs(&self, t: f64, x: &State, c: &Controls) -> State {
        self.rhs_on(t, x, c)
    }

    /// [`Plant::rhs`] at a phase computed beforehand ([`Phase`]): what the averaged field evaluates at its
    /// fixed nodes for every state and control.
    #[inline]
    pub fn rhs_at(&self, p: &Phase, x: &State, c: &Controls) -> State {
        let a = wing_angles_at(&self.params.stroke, c, p);
        let f = self.frame(&a);
        self.field(x, &a, &f, || self.inertial(&a, &f))
    }

    /// [`Plant::rhs`] on any scalar: with [`crate::model::dual::Dual`] states and controls, the field and its
    /// derivative along their seeded direction.
    #[inline]
    pub fn rhs_on<T: Real>(&self, t: f64, x: &[T; 4], c: &[T; 3]) -> [T; 4] {
        self.rhs_in(t, x, c, Air { horizontal: T::cst(0.0), vertical: T::cst(0.0) })
    }

    /// [`Plant::rhs_on`] with the wind `extra` held on top of the plant's own (on dual numbers, a direction
    /// of the wind too).
    #[inline]
    pub fn rhs_in<T: Real>(&self, t: f64, x: &[T; 4], c: &[T; 3], extra: Air<T>) -> [T; 4] {
        self.rhs_air(t, x, c, self.air_with(extra))
    }

    /// [`Plant::rhs_in`] in the air moving at `air` (earth axes, [`Plant::air_with`]).
    #[inline]
    fn rhs_air<T: Real>(&self, t: f64, x: &[T; 4], c: &[T; 3], air: Option<[T; 2]>) -> [T; 4] {
        let a = wing_angles_with(&self.params.stroke, c, t);
        let f = self.frame(&a);
        self.field_in(x, &a, &f, || self.inertial(&a, &f), air)
    }

    /// [`Plant::rhs`] on a phase-locked grid of step `h` with the controls `c` and the wind `extra` (on top of
    /// the plant's own) held: the wing's kinematics come from `cache` (see [`crate::model::phase`]),
    /// computed once per phase of the beat. On any scalar state, the controls and the wind held as numbers:
    /// on [`crate::model::dual::Jet`]s, the cached field and its derivatives with respect to the state (the
    /// beat map's monodromy, [`crate::analysis::beatmap`]).
    #[inline]
    #[allow(clippy::too_many_arguments)] // the field's arguments, the grid's two and the stage's index
    pub fn rhs_cached_in<X: Real>(
        &self,
        cache: &crate::model::phase::PhaseCache,
        h: f64,
        t: f64,
        half: Option<usize>,
        x: &[X; 4],
        c: &Controls,
        extra: Air,
    ) -> [X; 4] {
        let air = self.air_with(extra).map(|a| a.map(X::cst));
        cache.with(
            t,
            half,
            h,
            &self.stroke(c),
            |tau| self.slot_at(tau, c),
            |s| s.rates(x, air, self.body.as_ref()),
            || self.rhs_air(t, x, &c.map(X::cst), air),
        )
    }

    /// The field with the controls `c` held on a phase-locked grid of step `h`, owning its slots: what a
    /// stepper integrates ([`crate::model::grid_field::GridField`]); [`Held::in_air`] gives it a wind per
    /// step.
    pub fn held<'a>(&'a self, c: &'a Controls, h: f64) -> Held<'a> {
        let phases = std::cell::RefCell::new(crate::model::phase::Phases::new(self.period(), h));
        Held { plant: self, controls: c, phases, still: self.air_with(Air::STILL) }
    }

    /// What the field needs of time: the stroke's angles and rates and the wing frames at `t` with the
    /// controls `c`.
    #[inline]
    pub fn kinematics<T: Real>(&self, t: f64, c: &[T; 3]) -> Kinematics<T> {
        let angles = wing_angles_with(&self.params.stroke, c, t);
        let frame = self.frame(&angles);
        let inertial = match self.model {
            Model::M1 => Inertial::zero(),
            Model::M2 => self.inertial(&angles, &frame),
        };
        Kinematics { angles, frame, inertial }
    }

    /// The field from the wing's angles and frames, taking Model 2's time-only terms from `inertial` (only
    /// Model 2 asks, so Model 1 never builds them).
    #[inline]
    fn field<T: Real>(
        &self,
        x: &[T; 4],
        a: &WingAngles<T>,
        f: &WingFrame<T>,
        inertial: impl FnOnce() -> Inertial<T>,
    ) -> [T; 4] {
        self.field_in(x, a, f, inertial, steady(self.wind))
    }

    /// [`Plant::field`] in the air moving at `air` (earth axes).
    #[inline]
    fn field_in<T: Real>(
        &self,
        x: &[T; 4],
        a: &WingAngles<T>,
        f: &WingFrame<T>,
        inertial: impl FnOnce() -> Inertial<T>,
        air: Option<[T; 2]>,
    ) -> [T; 4] {
        let l = self.loads_in(x, a, f, air);
        match self.model {
            Model::M1 => self.rhs_model1(x, &l),
            Model::M2 => {
                let (m, g) = self.model2_terms_given(x, a, f, &l, &inertial());
                solve_model2(self.params.vehicle.body_mass + 2.0 * self.params.vehicle.wing_mass, &m, &g, x[3])
            }
        }
    }

    /// `∂f/∂x` at `(t, x)` with controls `c`, exact (one evaluation of the field on four-direction jets).
    pub fn jacobian(&self, t: f64, x: &State, c: &Controls) -> [[f64; 4]; 4] {
        use crate::model::dual::Jet;
        let xj: [Jet<4>; 4] = std::array::from_fn(|i| Jet::variable(x[i], i));
        let f = self.rhs_on(t, &xj, &c.map(Jet::cst));
        std::array::from_fn(|i| f[i].d)
    }

    /// eq. 2.6.
    #[inline]
    fn rhs_model1<T: Real>(&self, x: &[T; 4], l: &Loads<T>) -> [T; 4] {
        let v = &self.params.vehicle;
        let [u, w, theta, q] = *x;
        let (st, ct) = theta.sin_cos();
        [
            l.fx / v.body_mass - st * v.gravity - q * w,
            l.fz / v.body_mass + ct * v.gravity + q * u,
            q,
            l.my / v.body_inertia_y,
        ]
    }

    #[inline]
    pub(crate) fn wing_motion<T: Real>(&self, q: T, a: &WingAngles<T>, f: &WingFrame<T>) -> WingMotion<T> {
        let r_rel = f.ey1 * T::cst(0.5 * self.params.vehicle.wing_span);
        let r = self.wing.hinge.map(T::cst) + r_rel;
        // The C.G. sits on the pitch axis, so only flapping moves it relative to the body.
        let r_dot_rel = f.ez.cross(&r_rel) * a.phi_dot;
        let zero = T::cst(0.0);
        let omega = Vector3::new(zero, q, zero) + f.ez * a.phi_dot + f.ey1 * a.alpha_dot;
        WingMotion { r, r_dot_rel, omega }
    }

    /// Wing inertia tensor (about its C.G., in body axes) applied to `v`.
    #[inline]
    pub(crate) fn wing_inertia_times<T: Real>(&self, f: &WingFrame<T>, v: &Vector3<T>) -> Vector3<T> {
        let i = &self.wing_inertia;
        f.exw * (f.exw.dot(v) * i.x) + f.ey1 * (f.ey1.dot(v) * i.y) + f.ezw * (f.ezw.dot(v) * i.z)
    }

    /// Model 2's mass matrix on `[u̇, ẇ, q̇]` (two wings) at time `t`: the symmetric matrix of eq. 2.29
    /// without the `θ` row. With the hinge-referenced tensor of eq. 2.7 it equals the printed
    /// `m14, m24, m44` times two wings (the tests check it).
    pub fn mass_matrix(&self, t: f64, c: &Controls) -> [[f64; 3]; 3] {
        let a = wing_angles(&self.stroke(c), t);
        let f = self.frame(&a);
        let (m13, m23, m33) = self.mass_terms(&f);
        let mt = self.params.vehicle.body_mass + 2.0 * self.params.vehicle.wing_mass;
        [[mt, 0.0, m13], [0.0, mt, m23], [m13, m23, m33]]
    }

    #[inline]
    pub(crate) fn mass_terms<T: Real>(&self, f: &WingFrame<T>) -> (T, T, T) {
        let v = &self.params.vehicle;
        let mw = v.wing_mass;
        let r = self.wing.hinge.map(T::cst) + f.ey1 * T::cst(0.5 * v.wing_span);
        let iyy = self.wing_inertia_times(f, &Vector3::y()).y;
        (r.z * (2.0 * mw), r.x * (-2.0 * mw), (r.x * r.x + r.z * r.z) * (2.0 * mw) + v.body_inertia_y + iyy * 2.0)
    }

    /// Model 2 as `M(t) [u̇, ẇ, q̇] = F(x, t)` (eq. 2.29): returns `(m13, m23, m33)` and `F`, the
    /// generalised forces with every term not proportional to an acceleration.
    pub(crate) fn model2_terms<T: Real>(
        &self,
        x: &[T; 4],
        a: &WingAngles<T>,
        f: &WingFrame<T>,
        l: &Loads<T>,
    ) -> ([T; 3], [T; 3]) {
        self.model2_terms_given(x, a, f, l, &self.inertial(a, f))
    }

    /// What [`Plant::model2_terms`] takes from the wing's motion alone.
    fn inertial<T: Real>(&self, a: &WingAngles<T>, f: &WingFrame<T>) -> Inertial<T> {
        // The pitch rate enters `wing_motion` only through ω, which is not used here.
        let wm = self.wing_motion(T::cst(0.0), a, f);
        let r_rel = wm.r - self.wing.hinge.map(T::cst);
        // r̈_rel = φ̈ z_sp×r_rel + φ̇ z_sp×ṙ_rel.
        let r_ddot_rel = f.ez.cross(&r_rel) * a.phi_ddot + f.ez.cross(&wm.r_dot_rel) * a.phi_dot;
        let alpha_rel = f.ez * a.phi_ddot + f.ey1 * a.alpha_ddot + f.ez.cross(&f.ey1) * (a.alpha_dot * a.phi_dot);
        let (m13, m23, m33) = self.mass_terms(f);
        Inertial { mass: [m13, m23, m33], r: wm.r, r_dot_rel: wm.r_dot_rel, r_ddot_rel, alpha_rel }
    }

    /// [`Plant::model2_terms`] with its time-only part given.
    #[inline]
    fn model2_terms_given<T: Real>(
        &self,
        x: &[T; 4],
        a: &WingAngles<T>,
        f: &WingFrame<T>,
        l: &Loads<T>,
        i: &Inertial<T>,
    ) -> ([T; 3], [T; 3]) {
        let v = &self.params.vehicle;
        let [u, w, theta, q] = *x;
        let (st, ct) = theta.sin_cos();
        let mw = v.wing_mass;
        let mt = v.body_mass + 2.0 * mw;
        let zero = T::cst(0.0);
        let g = Vector3::new(st * -v.gravity, zero, ct * v.gravity);
        let omega = Vector3::new(zero, q, zero) + f.ez * a.phi_dot + f.ey1 * a.alpha_dot;
        let r = i.r;
        let omega_b = Vector3::new(zero, q, zero);
        // Acceleration of the wing C.G. not proportional to [u̇, ẇ, q̇]: ω×(ω×r) + 2ω×ṙ_rel + r̈_rel.
        let b = omega_b.cross(&omega_b.cross(&r)) + omega_b.cross(&i.r_dot_rel) * T::cst(2.0) + i.r_ddot_rel;
        let a_b0 = Vector3::new(q * w, zero, -q * u);
        // Wing angular acceleration not proportional to q̇: d/dt|_b ω_rel + ω_b × ω_rel.
        let omega_rel = omega - omega_b;
        let alpha0 = i.alpha_rel + omega_b.cross(&omega_rel);
        let h_dot0 = self.wing_inertia_times(f, &alpha0) + omega.cross(&self.wing_inertia_times(f, &omega));
        let [m13, m23, m33] = i.mass;
        let acc = a_b0 + b;
        let f1 = l.fx + g.x * mt - a_b0.x * mt - b.x * (2.0 * mw);
        let f2 = l.fz + g.z * mt - a_b0.z * mt - b.z * (2.0 * mw);
        let f3 =
            l.my + (r.z * g.x - r.x * g.z) * (2.0 * mw) - (r.z * acc.x - r.x * acc.z) * (2.0 * mw) - h_dot0.y * 2.0;
        ([m13, m23, m33], [f1, f2, f3])
    }

    /// Model 2's mass-matrix entries and generalised forces at time `t` (eq. 2.29), for averaging them
    /// separately as eq. 3.12 does.
    pub fn model2_system(&self, t: f64, x: &State, c: &Controls) -> ([f64; 3], [f64; 3]) {
        self.model2_system_at(&Phase::at(&self.params.stroke, t), x, c)
    }

    /// [`Plant::model2_system`] at a phase computed beforehand.
    pub fn model2_system_at(&self, p: &Phase, x: &State, c: &Controls) -> ([f64; 3], [f64; 3]) {
        let a = wing_angles_at(&self.params.stroke, c, p);
        let f = self.frame(&a);
        let l = self.loads_at(x, &a, &f);
        self.model2_terms(x, &a, &f, &l)
    }

    /// Total mass, body plus two wings (kg).
    pub fn total_mass(&self) -> f64 {
        self.params.vehicle.body_mass + 2.0 * self.params.vehicle.wing_mass
    }

    /// Linear momentum in inertial axes `(x_e, z_e)` and angular momentum about the system's centre of
    /// mass (`y` component), of body plus both wings. Conserved when aerodynamics and gravity are off.
    pub fn momentum(&self, t: f64, x: &State, c: &Controls) -> ([f64; 2], f64) {
        self.momentum_at(x, &wing_angles(&self.stroke(c), t))
    }

    /// [`Plant::momentum`] for given wing angles (Model 3 takes `φ`, `φ̇` from its state).
    pub(crate) fn momentum_at(&self, x: &State, a: &WingAngles) -> ([f64; 2], f64) {
        let v = &self.params.vehicle;
        let [u, w, theta, q] = *x;
        let a = *a;
        let f = self.frame(&a);
        let wm = self.wing_motion(q, &a, &f);
        let mw = match self.model {
            Model::M1 => 0.0,
            Model::M2 => v.wing_mass,
        };
        let mt = v.body_mass + 2.0 * mw;
        let vb = Vector3::new(u, 0.0, w);
        let omega_b = Vector3::new(0.0, q, 0.0);
        let vw = vb + omega_b.cross(&wm.r) + wm.r_dot_rel;
        let p = vb * v.body_mass + vw * (2.0 * mw);
        let h_wing = if mw > 0.0 { self.wing_inertia_times(&f, &wm.omega).y } else { 0.0 };
        let h_o = v.body_inertia_y * q + 2.0 * mw * wm.r.cross(&vw).y + 2.0 * h_wing;
        let r_g = wm.r * (2.0 * mw / mt);
        let h_g = h_o - r_g.cross(&p).y;
        // Body → inertial: R_θᵀ.
        let (st, ct) = theta.sin_cos();
        ([ct * p.x + st * p.z, -st * p.x + ct * p.z], h_g)
    }
}

impl Plant {
    /// The field at the phase whose kinematics are `k` (for this plant's model), as a [`crate::model::slot::Slot`].
    pub fn slot(&self, k: &Kinematics) -> crate::model::slot::Slot {
        let v = &self.params.vehicle;
        let (a, f, i) = (&k.angles, &k.frame, &k.inertial);
        let wing = &self.wing;
        let two_wings = self.model == Model::M2;
        let mw = if two_wings { v.wing_mass } else { 0.0 };
        let mt = v.body_mass + 2.0 * mw;
        let g = v.gravity;

        // Chord-plane velocity: V_b + ω_b × R_h + Ω_w × R_ac with Ω_w = q' y + φ̇ z_sp + α̇' y'.
        let arm = f.exw * wing.cp_chord + f.ey1 * wing.cp_span;
        let own = (f.ez * a.phi_dot + f.ey1 * (a.alpha_dot * wing.pitch_rate_gain)).cross(&arm);
        // q' (y × R_ac − R_h,x z): the body rate's part, per unit q.
        let rate = Vector3::new(arm.z, 0.0, -(wing.hinge.x + arm.x)) * wing.body_rate_gain;
        let along = |e: &Vector3<f64>| [own.dot(e), e.x, e.z, rate.dot(e)];

        // Across and along the chord (cos α, −sin α) of the (x', z') plane: S = U × x_c, C = U · x_c.
        let (ux, uz) = (along(&f.ex1), along(&f.ez));
        let (cx, cz) = (f.cos_alpha, -f.sin_alpha);
        let sin_u = std::array::from_fn(|j| ux[j] * cz - uz[j] * cx);
        let cos_u = std::array::from_fn(|j| ux[j] * cx + uz[j] * cz);

        // Loads of both wings per unit of the right wing's force along x' and z' (½ ρ A_w folded in), and
        // along the chord's normal n = (−cz, cx) (times 3.4) and against the chord (times 0.4).
        let p = wing.hinge + arm;
        let load = |e: &Vector3<f64>| {
            let k = 2.0 * wing.half_rho_area;
            Vector3::new(e.x * k, e.z * k, (p.z * e.x - p.x * e.z) * k)
        };
        let (lx, lz) = (load(&f.ex1), load(&f.ez));

        // Generalised forces (eq. 2.29) per factor; Model 1 keeps the body's terms only.
        use crate::model::slot::{COS, N, ONE, Q, QQ, QU, QW, SIN, T};
        let mut cols = [Vector3::zeros(); 9];
        cols[N] = (lx * -cz + lz * cx) * 3.4;
        cols[T] = (lx * cx + lz * cz) * -0.4;
        cols[SIN] = Vector3::new(-mt * g, 0.0, -2.0 * mw * g * i.r.z);
        cols[COS] = Vector3::new(0.0, mt * g, -2.0 * mw * g * i.r.x);
        cols[QU] = Vector3::new(0.0, mt, -2.0 * mw * i.r.x);
        cols[QW] = Vector3::new(-mt, 0.0, -2.0 * mw * i.r.z);
        let mass = if two_wings {
            let (r, rd, rdd) = (i.r, i.r_dot_rel, i.r_ddot_rel);
            // The wing's angular momentum rate about its C.G. (y): I α₀ + ω × I ω with α₀ = α_rel + q y × ω_rel,
            // ω = ω_rel + q y.
            let omega_rel = f.ez * a.phi_dot + f.ey1 * a.alpha_dot;
            let inertia = |v: &Vector3<f64>| self.wing_inertia_times(f, v);
            let (i_rel, i_y) = (inertia(&omega_rel), inertia(&Vector3::y()));
            let h0 = inertia(&i.alpha_rel).y + (omega_rel.z * i_rel.x - omega_rel.x * i_rel.z);
            let h1 = inertia(&Vector3::y().cross(&omega_rel)).y + (omega_rel.z * i_y.x - omega_rel.x * i_y.z);
            cols[ONE] =
                Vector3::new(-2.0 * mw * rdd.x, -2.0 * mw * rdd.z, -2.0 * mw * (r.z * rdd.x - r.x * rdd.z) - 2.0 * h0);
            cols[Q] = Vector3::new(-4.0 * mw * rd.z, 4.0 * mw * rd.x, -4.0 * mw * (r.z * rd.z + r.x * rd.x) - 2.0 * h1);
            cols[QQ] = Vector3::new(2.0 * mw * r.x, 2.0 * mw * r.z, 0.0);
            let [m13, m23, m33] = i.mass;
            nalgebra::Matrix3::new(mt, 0.0, m13, 0.0, mt, m23, m13, m23, m33)
        } else {
            nalgebra::Matrix3::from_diagonal(&Vector3::new(mt, mt, v.body_inertia_y))
        };
        // A mass matrix is positive definite; a parameter set the checks let through keeps it so.
        let inv = mass.try_inverse().unwrap_or_else(|| nalgebra::Matrix3::from_element(f64::NAN));
        let cols = cols.map(|c| inv * c);
        crate::model::slot::Slot {
            sin_u,
            cos_u,
            aero: self.aero_on,
            massless: !two_wings,
            rows: std::array::from_fn(|r| std::array::from_fn(|k| cols[k][r])),
            inverse_mass: std::array::from_fn(|r| std::array::from_fn(|k| inv[(r, k)])),
        }
    }

    /// The field at `t` as a [`crate::model::slot::Slot`], with the controls `c`.
    #[inline]
    pub fn slot_at(&self, t: f64, c: &[f64; 3]) -> crate::model::slot::Slot {
        self.slot(&self.kinematics(t, c))
    }

    /// Whether a slot is this plant's whole field in still air: no steady wind of its own, no parasitic
    /// body loads (what vehicles flown side by side need, [`crate::model::slot::rates_lanes`]).
    pub(crate) fn slot_is_whole_field(&self) -> bool {
        self.wind.is_none() && self.body.is_none()
    }

    /// [`crate::model::slot::Slot::rates`] of this plant's slot `s` at `x` in the air `air` ([`Plant::air_with`]).
    #[inline]
    pub fn rates(&self, s: &crate::model::slot::Slot, x: &State, air: Option<[f64; 2]>) -> State {
        s.rates(x, air, self.body.as_ref())
    }
}

/// [`Plant::held`]: the field of a plant with its controls held on one phase-locked grid, its slots compiled
/// the first time each phase is reached.
#[derive(Debug)]
pub struct Held<'a> {
    plant: &'a Plant,
    controls: &'a Controls,
    // The stroke is fixed, so its slots are used without the cache's key check.
    phases: std::cell::RefCell<crate::model::phase::Phases>,
    /// The plant's own air ([`Plant::air_with`] of still air).
    still: Option<[f64; 2]>,
}

impl<'a> Held<'a> {
    /// The same field in the wind `extra` on top of the plant's own (held over a step by the caller), on
    /// the same slots.
    #[inline]
    pub fn in_air(&self, extra: Air) -> InAir<'_, 'a> {
        InAir { held: self, air: self.plant.air_with(extra) }
    }

    #[inline]
    fn at_in(&self, t: f64, half: Option<usize>, x: &State, air: Option<[f64; 2]>) -> State {
        let (p, c) = (self.plant, self.controls);
        self.phases.borrow_mut().with(
            t,
            half,
            |tau| p.slot_at(tau, c),
            |s| p.rates(s, x, air),
            || p.rhs_air(t, x, c, air),
        )
    }
}

impl crate::model::grid_field::GridField<4> for Held<'_> {
    #[inline]
    fn at(&self, t: f64, half: Option<usize>, x: &State) -> State {
        self.at_in(t, half, x, self.still)
    }
}

/// [`Held::in_air`].
#[derive(Debug, Clone, Copy)]
pub struct InAir<'h, 'a> {
    held: &'h Held<'a>,
    air: Option<[f64; 2]>,
}

impl crate::model::grid_field::GridField<4> for InAir<'_, '_> {
    #[inline]
    fn at(&self, t: f64, half: Option<usize>, x: &State) -> State {
        self.held.at_in(t, half, x, self.air)
    }
}

/// Solves `[[M_t, 0, m13], [0, M_t, m23], [m13, m23, m33]] a = F` for `a = [u̇, ẇ, q̇]` and returns the
/// full state derivative (with `θ̇ = q`).
#[inline]
pub fn solve_model2<T: Real>(mt: f64, m: &[T; 3], g: &[T; 3], q: T) -> [T; 4] {
    let [m13, m23, m33] = *m;
    let [f1, f2, f3] = *g;
    let q_dot = (f3 - (m13 * f1 + m23 * f2) / mt) / (m33 - (m13 * m13 + m23 * m23) / mt);
    [(f1 - m13 * q_dot) / mt, (f2 - m23 * q_dot) / mt, q, q_dot]
}

/// Checks a state: finite and inside the model's domain ([`crate::model::limits::LIMITS`], where a run stops as
/// diverged), so that a start no run could continue from is refused up front.
pub fn validate_state(x: &State) -> Result<()> {
    for (i, (&v, &bound)) in x.iter().zip(crate::model::limits::LIMITS.iter()).enumerate() {
        if !(v.is_finite() && v.abs() <= bound) {
            return Err(Error::BadState { name: STATE_NAMES[i], value: v, bound });
        }
    }
    Ok(())
}

/// Checks the state of any model whose first four components are the body's `[u, w, θ, q]` (Models 1–3,
/// with or without the inertial position): the body as [`validate_state`] checks it, every other component
/// finite. The one check of a state an adapter is handed (a session's start or saved state, an FMU's).
pub fn validate_state_vector(x: &[f64]) -> Result<()> {
    let Some(body) = x.first_chunk::<4>() else {
        return Err(Error::Length { name: "state", got: x.len(), expected: 4 });
    };
    validate_state(body)?;
    match x.iter().find(|v| !v.is_finite()) {
        Some(&value) => Err(Error::BadSetting { name: "state", value, expected: "every component must be finite" }),
        None => Ok(()),
    }
}

/// Models 1 and 2 as adapters step them: the body state and the three stroke controls.
impl crate::model::periodic::Periodic for Plant {
    fn name(&self) -> &'static str {
        self.model.name()
    }
    fn states(&self) -> &'static [crate::model::periodic::Signal] {
        &BODY_SIGNALS
    }
    fn inputs(&self) -> &'static [crate::model::periodic::Signal] {
        &STROKE_SIGNALS
    }
    fn period(&self) -> f64 {
        Plant::period(self)
    }
    fn check_inputs(&self, u: &[f64]) -> Result<()> {
        crate::model::periodic::check_count("inputs", u, 3)?;
        crate::model::params::validate_controls(&[u[0], u[1], u[2]])
    }
    #[inline]
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], air: Air, dx: &mut [f64]) {
        dx.copy_from_slice(&Plant::rhs_in(self, t, &[x[0], x[1], x[2], x[3]], &[u[0], u[1], u[2]], air));
    }
    #[inline]
    fn rhs_cached(
        &self,
        cache: &crate::model::phase::PhaseCache,
        h: f64,
        t: f64,
        half: Option<usize>,
        x: &[f64],
        u: &[f64],
        air: Air,
        dx: &mut [f64],
    ) {
        let (x, c) = ([x[0], x[1], x[2], x[3]], [u[0], u[1], u[2]]);
        dx.copy_from_slice(&Plant::rhs_cached_in(self, cache, h, t, half, &x, &c, air));
    }
    fn wing(&self, t: f64, x: &[f64], u: &[f64], air: Air) -> crate::model::periodic::Wing {
        self.wing_on(t, &[x[0], x[1], x[2], x[3]], &[u[0], u[1], u[2]], air)
    }
    fn tangent(
        &self,
        t: f64,
        x: &[crate::model::dual::Dual],
        u: &[crate::model::dual::Dual],
        air: Air<crate::model::dual::Dual>,
        dx: &mut [crate::model::dual::Dual],
    ) -> Option<crate::model::periodic::Tangent> {
        let (x, c) = ([x[0], x[1], x[2], x[3]], [u[0], u[1], u[2]]);
        dx.copy_from_slice(&self.rhs_in(t, &x, &c, air));
        Some(crate::model::periodic::Tangent { wing: self.wing_on(t, &x, &c, air), motor_torque: None })
    }
}

impl Plant {
    /// The right wing's angles and the loads at `t` in state `x` with controls `c` and the wind `extra`
    /// held on top of the plant's own, on any scalar.
    fn wing_on<T: Real>(&self, t: f64, x: &[T; 4], c: &[T; 3], extra: Air<T>) -> crate::model::periodic::Wing<T> {
        let a = wing_angles_with(&self.params.stroke, c, t);
        let loads = self.loads_in(x, &a, &self.frame(&a), self.air_with(extra));
        crate::model::periodic::Wing { phi: a.phi, phi_dot: a.phi_dot, alpha: a.alpha, loads }
    }
}

/// The body state `[u, w, θ, q]`, first in every model's state.
pub const BODY_SIGNALS: [crate::model::periodic::Signal; 4] = [
    crate::model::periodic::Signal { name: "u", unit: "m/s", description: "body velocity along x_b (up at hover)" },
    crate::model::periodic::Signal { name: "w", unit: "m/s", description: "body velocity along z_b" },
    crate::model::periodic::Signal { name: "theta", unit: "rad", description: "pitch angle" },
    crate::model::periodic::Signal { name: "q", unit: "rad/s", description: "pitch rate" },
];

/// The stroke controls of Models 1 and 2.
pub const STROKE_SIGNALS: [crate::model::periodic::Signal; 3] = [
    crate::model::periodic::Signal { name: "phi_0", unit: "rad", description: "flapping offset" },
    crate::model::periodic::Signal { name: "alpha_m", unit: "rad", description: "pitch magnitude" },
    crate::model::periodic::Signal { name: "alpha_0", unit: "rad", description: "pitch offset" },
];

#[cfg(test)]
mod tests {
    use super::validate_state_vector;

    #[test]
    fn a_state_vector_has_its_body_in_the_domain_and_every_component_finite() {
        assert!(validate_state_vector(&[0.0, 0.0, 1.57, 0.0, 0.3, -20.0, 1e9, -4.0]).is_ok());
        for bad in [
            vec![51.0, 0.0, 1.57, 0.0],
            vec![0.0, 0.0, 1e10, 0.0, 0.0, 0.0],
            vec![0.0, 0.0, 1.57, 0.0, f64::NAN, 0.0],
            vec![0.0, 0.0, 1.57, 0.0, 0.0, f64::INFINITY],
            vec![0.0, 0.0, 1.57],
        ] {
            assert!(validate_state_vector(&bad).is_err(), "{bad:?}");
        }
    }
}
