//! Prescribed wing kinematics: flapping (eq. 2.24) and pitching (eq. 2.25), with exact rates.
//!
//! `t = 0` is mid-downstroke: `φ̇ < 0` (the right wing sweeps forward), `α = α_m + α₀`.
//! At mid-upstroke (`ωt = π`) the chord has flipped to `α = π − α_m + α₀`.

use crate::model::dual::Real;
use crate::model::frames::WingFrame;
use crate::model::params::Stroke;
use nalgebra::Vector3;
use std::f64::consts::FRAC_PI_2;

/// Wing angles and their first two time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WingAngles<T = f64> {
    /// Flapping angle `φ` (rad).
    pub phi: T,
    /// `φ̇` (rad/s).
    pub phi_dot: T,
    /// `φ̈` (rad/s²).
    pub phi_ddot: T,
    /// Pitch angle `α` (rad).
    pub alpha: T,
    /// `α̇` (rad/s).
    pub alpha_dot: T,
    /// `α̈` (rad/s²).
    pub alpha_ddot: T,
}

/// `φ`, `α` and their rates at time `t` (s) for the given stroke.
#[inline]
pub fn wing_angles(stroke: &Stroke, t: f64) -> WingAngles {
    wing_angles_with(stroke, &[stroke.flap_offset, stroke.pitch_amplitude, stroke.pitch_offset], t)
}

/// [`wing_angles`] with the stroke controls `[φ₀, α_m, α₀]` given on any scalar (to differentiate with
/// respect to them); the stroke's own three fields are ignored.
#[inline]
pub fn wing_angles_with<T: Real>(stroke: &Stroke, controls: &[T; 3], t: f64) -> WingAngles<T> {
    wing_angles_at(stroke, controls, &Phase::at(stroke, t))
}

/// What the wing's angles take from the time alone, for a stroke's frequency, flap amplitude and pitch
/// sharpness: `sin ωt`, `cos ωt` and the pitch shape `tanh(k cos ωt)`. The same at the same phase for any
/// controls, so a caller that evaluates many controls at fixed phases (the averaged field's nodes)
/// computes it once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phase {
    /// `ω` (rad/s).
    w: f64,
    /// `sin ωt`, `cos ωt`.
    s: f64,
    c: f64,
    /// `tanh(k cos ωt)`.
    th: f64,
}

impl Phase {
    /// At time `t` (s).
    #[inline]
    pub fn at(stroke: &Stroke, t: f64) -> Phase {
        let w = stroke.omega();
        let (s, c) = (w * t).sin_cos();
        Phase { w, s, c, th: (stroke.pitch_sharpness * c).tanh() }
    }
}

/// [`wing_angles_with`] at a phase computed beforehand.
#[inline]
pub fn wing_angles_at<T: Real>(stroke: &Stroke, controls: &[T; 3], p: &Phase) -> WingAngles<T> {
    let [flap_offset, pitch_amplitude, pitch_offset] = *controls;
    let Phase { w, s, c, th } = *p;
    let pm = stroke.flap_amplitude;
    // eq. 2.24: φ = φ₀ − φ_m sin ωt
    let phi = flap_offset - pm * s;
    let phi_dot = -pm * w * c;
    let phi_ddot = pm * w * w * s;
    // eq. 2.25: α = (α_m − π/2) tanh(k sin(ωt + π/2)) + α₀ + π/2, and sin(ωt + π/2) = cos ωt.
    let a = pitch_amplitude - FRAC_PI_2;
    let k = stroke.pitch_sharpness;
    let sech2 = 1.0 - th * th;
    let darg = -k * w * s;
    let ddarg = -k * w * w * c;
    let alpha = a * th + pitch_offset + FRAC_PI_2;
    let alpha_dot = a * sech2 * darg;
    let alpha_ddot = a * sech2 * (ddarg - 2.0 * th * darg * darg);
    WingAngles { phi, phi_dot: T::cst(phi_dot), phi_ddot: T::cst(phi_ddot), alpha, alpha_dot, alpha_ddot }
}

/// The wing's kinematics at one instant: everything the field takes from time.
#[derive(Debug, Clone, Copy, Default)]
pub struct Kinematics<T: Real = f64> {
    /// The stroke's angles and rates.
    pub angles: WingAngles<T>,
    /// The wing frames for those angles.
    pub frame: WingFrame<T>,
    /// Model 2's terms of the wing's motion that depend on time alone (zero for Model 1).
    pub inertial: Inertial<T>,
}

/// The parts of Model 2's equations that depend on the wing's prescribed motion alone, not on the body
/// state: evaluated once per phase with the kinematics, each with the arithmetic (and order) the full
/// equations use, so the field is the same to the bit either way.
#[derive(Debug, Clone, Copy, Default)]
pub struct Inertial<T: Real = f64> {
    /// `(m13, m23, m33)` of the mass matrix.
    pub(crate) mass: [T; 3],
    /// Wing C.G. relative to the body C.G.
    pub(crate) r: Vector3<T>,
    /// Velocity and the acceleration (not proportional to body accelerations) of the C.G. relative to
    /// the body frame.
    pub(crate) r_dot_rel: Vector3<T>,
    pub(crate) r_ddot_rel: Vector3<T>,
    /// The wing's angular acceleration relative to the body: `φ̈ z_sp + α̈ y' + α̇ φ̇ z_sp × y'`.
    pub(crate) alpha_rel: Vector3<T>,
}

impl<T: Real> Inertial<T> {
    pub(crate) fn zero() -> Self {
        let z = Vector3::new(T::cst(0.0), T::cst(0.0), T::cst(0.0));
        Inertial { mass: [T::cst(0.0); 3], r: z, r_dot_rel: z, r_ddot_rel: z, alpha_rel: z }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rates agree with central differences of the angles (exactness of the hand-derived rates).
    #[test]
    fn rates_match_finite_differences() {
        let s = Stroke { flap_offset: 0.1, pitch_offset: -0.05, ..Stroke::default() };
        let h = 1e-7;
        for i in 0..50 {
            let t = i as f64 * s.period() / 50.0 + 1e-4;
            let (a, m, b) = (wing_angles(&s, t - h), wing_angles(&s, t), wing_angles(&s, t + h));
            let d = |x: f64, y: f64| (y - x) / (2.0 * h);
            assert!((d(a.phi, b.phi) - m.phi_dot).abs() < 1e-5 * (1.0 + m.phi_dot.abs()));
            assert!((d(a.phi_dot, b.phi_dot) - m.phi_ddot).abs() < 1e-4 * (1.0 + m.phi_ddot.abs()));
            assert!((d(a.alpha, b.alpha) - m.alpha_dot).abs() < 1e-5 * (1.0 + m.alpha_dot.abs()));
            assert!((d(a.alpha_dot, b.alpha_dot) - m.alpha_ddot).abs() < 1e-4 * (1.0 + m.alpha_ddot.abs()));
        }
    }

    #[test]
    fn mid_strokes() {
        let s = Stroke::default();
        let d = wing_angles(&s, 0.0);
        assert!((d.alpha - s.pitch_amplitude).abs() < 1e-3);
        assert!(d.phi_dot < 0.0);
        let u = wing_angles(&s, s.period() / 2.0);
        assert!((u.alpha - (std::f64::consts::PI - s.pitch_amplitude)).abs() < 1e-3);
        assert!(u.phi_dot > 0.0);
    }
}
