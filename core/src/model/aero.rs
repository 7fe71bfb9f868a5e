//! Quasi-steady blade-element aerodynamics (eqs. 2.30–2.47) and body parasitic forces (eq. 2.48).
//!
//! Conventions, decided in `docs/model.md` :
//! - the wing's velocity `U` is that of its centre of pressure relative to still air (eq. 2.34),
//!   including the body's rates and the wing's own flapping **and pitching** rates;
//! - only its components in the chord plane (`x'`, `z'`) count (blade element);
//! - the angle of attack `α_A` is the signed angle from `U` to the chord (atan2 of the full relative
//!   velocity, never `arctan(V_z/V_x)`), so drag always opposes `U` and lift is perpendicular to it on the
//!   side the leading edge points to, in both half-strokes, without `sgn φ̇`;
//! - the moment arm is `R_h + R_ac` (eq. 2.40, `M = r × F`);
//! - `C_t = 0.4 cos²(2α_A)` is not clipped (eq. 2.37).
//!
//! Both wings move symmetrically; their longitudinal loads add, their lateral loads cancel.

use crate::model::dual::Real;
use crate::model::frames::WingFrame;
use crate::model::kinematics::WingAngles;
use nalgebra::Vector3;

/// Longitudinal loads in body axes: force along `x_b`, `z_b` and moment about `y_b` at the body C.G.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Loads<T = f64> {
    /// `X` (N).
    pub fx: T,
    /// `Z` (N).
    pub fz: T,
    /// `M` (N m).
    pub my: T,
}

impl<T: Real> std::ops::Add for Loads<T> {
    type Output = Loads<T>;
    fn add(self, o: Loads<T>) -> Loads<T> {
        Loads { fx: self.fx + o.fx, fz: self.fz + o.fz, my: self.my + o.my }
    }
}

/// Translational force coefficients `(C_l, C_d)` of eqs. 2.37–2.38 from `sin α_A`, `cos α_A`.
#[inline]
pub fn coefficients<T: Real>(s: T, c: T) -> (T, T) {
    let cn = s * 3.4;
    let c2 = c * c - s * s; // cos 2α
    let ct = c2 * 0.4 * c2;
    (cn * c - ct * s, cn * s + ct * c)
}

/// Constants of the wing aerodynamics, precomputed from the parameters.
#[derive(Debug, Clone, Copy)]
pub struct WingAero {
    /// `½ ρ A_w` (kg/m).
    pub half_rho_area: f64,
    /// Hinge position `R_h` in body axes (right wing), eq. 2.27.
    pub hinge: Vector3<f64>,
    /// Chordwise offset of the centre of pressure from the pitch axis, `c_w/4`.
    pub cp_chord: f64,
    /// Spanwise position of the centre of pressure, `r̂₂ b_w`.
    pub cp_span: f64,
    /// Spanwise arm of the flap moment about the hinge: `cp_span`, or the blade-element `r̂₃³/r̂₂² b_w`
    /// (the force grows as the local speed squared, `r²`, so its moment as `r³`).
    pub flap_arm_span: f64,
    /// 1 if the wing pitch rate enters the velocity, else 0.
    pub pitch_rate_gain: f64,
    /// 1 if the body pitch rate enters the velocity, else 0.
    pub body_rate_gain: f64,
}

impl WingAero {
    /// Loads of both wings at body velocity `(u, w)`, pitch rate `q`, for the given frames and rates.
    #[inline]
    pub fn loads<T: Real>(&self, u: T, w: T, q: T, f: &WingFrame<T>, a: &WingAngles<T>) -> Loads<T> {
        let zero = T::cst(0.0);
        let Some((force, _)) = self.right_wing_force(u, w, q, f, a) else {
            return Loads { fx: zero, fz: zero, my: zero };
        };
        let p = self.hinge.map(T::cst) + f.exw * T::cst(self.cp_chord) + f.ey1 * T::cst(self.cp_span);
        // Both wings: twice the right wing's longitudinal loads; M = (R_h + R_ac) × F (eq. 2.40).
        Loads { fx: force.x * 2.0, fz: force.z * 2.0, my: (p.z * force.x - p.x * force.z) * 2.0 }
    }

    /// The aerodynamic moment of the right wing about its flapping axis `z_sp` through the hinge (N m),
    /// `z_sp · (R_ac × F)`: the hinge moment of eq. 2.47 that a flapping drive works against (Model 3).
    #[inline]
    pub fn flap_hinge_moment<T: Real>(&self, u: T, w: T, q: T, f: &WingFrame<T>, a: &WingAngles<T>) -> T {
        let Some((force, _)) = self.right_wing_force(u, w, q, f, a) else { return T::cst(0.0) };
        let arm = f.exw * T::cst(self.cp_chord) + f.ey1 * T::cst(self.flap_arm_span);
        f.ez.dot(&arm.cross(&force))
    }

    /// The aerodynamic moment of the right wing about its pitch axis `y'` through the hinge (N m),
    /// `y' · (R_ac × F)`: what the wing's pitch actuator works against. Only the chordwise arm counts.
    #[inline]
    pub fn pitch_hinge_moment<T: Real>(&self, u: T, w: T, q: T, f: &WingFrame<T>, a: &WingAngles<T>) -> T {
        self.right_wing_force(u, w, q, f, a).map_or(T::cst(0.0), |(force, arm)| f.ey1.dot(&arm.cross(&force)))
    }

    /// The right wing's force (body axes) and its point of application relative to the hinge, `R_ac`;
    /// `None` in still air.
    #[inline]
    pub(crate) fn right_wing_force<T: Real>(
        &self,
        u: T,
        w: T,
        q: T,
        f: &WingFrame<T>,
        a: &WingAngles<T>,
    ) -> Option<(Vector3<T>, Vector3<T>)> {
        let (ux, uz) = self.chord_plane_velocity(u, w, q, f, a);
        let speed = ux.hypot(uz);
        if speed.re() == 0.0 {
            return None;
        }
        // Chord direction in the (x', z') plane.
        let (cx, cz) = (f.cos_alpha, -f.sin_alpha);
        let sin_a = (ux * cz - uz * cx) / speed;
        let cos_a = (ux * cx + uz * cz) / speed;
        let (cl, cd) = coefficients(sin_a, cos_a);
        // Lift along U turned +90° in (x', z'); drag along −U. |U|² × unit vector = |U| × components.
        let k = speed * self.half_rho_area;
        let fx1 = k * (-cl * uz - cd * ux);
        let fz1 = k * (cl * ux - cd * uz);
        Some((f.ex1 * fx1 + f.ez * fz1, f.exw * T::cst(self.cp_chord) + f.ey1 * T::cst(self.cp_span)))
    }

    /// Velocity of the centre of pressure relative to still air in the chord plane, `(U_x', U_z')`:
    /// eq. 2.34, `V_b + ω_b × R_h + Ω_w × R_ac` with `Ω_w = ω_b + φ̇ z_sp + α̇ y'`.
    #[inline]
    pub(crate) fn chord_plane_velocity<T: Real>(
        &self,
        u: T,
        w: T,
        q: T,
        f: &WingFrame<T>,
        a: &WingAngles<T>,
    ) -> (T, T) {
        let q = q * self.body_rate_gain;
        let zero = T::cst(0.0);
        let arm = f.exw * T::cst(self.cp_chord) + f.ey1 * T::cst(self.cp_span);
        let omega_w = Vector3::new(zero, q, zero) + f.ez * a.phi_dot + f.ey1 * (a.alpha_dot * self.pitch_rate_gain);
        let v = Vector3::new(u, zero, w - q * self.hinge.x) + omega_w.cross(&arm);
        (v.dot(&f.ex1), v.dot(&f.ez))
    }

    /// Angle of attack `α_A` (rad) of the right wing, for diagnostics and plots.
    pub fn angle_of_attack(&self, u: f64, w: f64, q: f64, f: &WingFrame, a: &WingAngles) -> f64 {
        let (ux, uz) = self.chord_plane_velocity(u, w, q, f, a);
        let (cx, cz) = (f.cos_alpha, -f.sin_alpha);
        (ux * cz - uz * cx).atan2(ux * cx + uz * cz)
    }
}

/// Parasitic body loads (eq. 2.48) at the body centre of pressure, `l₂` behind the C.G. on `x_b`.
#[derive(Debug, Clone, Copy)]
pub struct BodyAero {
    /// `½ ρ A` (kg/m).
    pub half_rho_area: f64,
    /// `C_db`.
    pub drag: f64,
    /// `C_lb`.
    pub lift: f64,
    /// `l₂` (m).
    pub cp_offset: f64,
}

impl BodyAero {
    /// Drag opposes the velocity of the body's centre of pressure; lift is perpendicular to it.
    #[inline]
    pub fn loads<T: Real>(&self, u: T, w: T, q: T) -> Loads<T> {
        // Velocity of the point (−l₂, 0, 0): V_b + ω × r = (u, 0, w + q l₂).
        let (vx, vz) = (u, w + q * self.cp_offset);
        let speed = vx.hypot(vz);
        let k = speed * self.half_rho_area;
        let fx = k * (vx * -self.drag - vz * self.lift);
        let fz = k * (vz * -self.drag + vx * self.lift);
        Loads { fx, fz, my: fz * self.cp_offset }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coefficients_match_eq_2_37_2_38() {
        for deg in [-170.0f64, -60.0, -10.0, 0.0, 25.0, 45.0, 90.0, 135.0] {
            let a = deg.to_radians();
            let cn = 3.4 * a.sin();
            let ct = 0.4 * (2.0 * a).cos().powi(2);
            let (cl, cd) = coefficients(a.sin(), a.cos());
            assert!((cl - (cn * a.cos() - ct * a.sin())).abs() < 1e-12);
            assert!((cd - (cn * a.sin() + ct * a.cos())).abs() < 1e-12);
        }
    }
}
