//! The wing's coordinate frames (eqs. 2.1–2.3), as unit vectors in body axes.
//!
//! `R_β`, `R_φ`, `R_α` of eq. 2.2 map body → stroke plane → intermediate (flapping) → wing frame, so
//! the rows of their products are the frames' unit vectors in body coordinates. Working with these
//! vectors keeps the hot path free of 3×3 matrix products.

use crate::model::dual::Real;
use nalgebra::Vector3;

/// Unit vectors of the stroke-plane, flapping and wing frames of the right wing, in body axes.
#[derive(Debug, Clone, Copy, Default)]
pub struct WingFrame<T: Real = f64> {
    /// `z_sp`: the flapping axis (normal to the stroke plane).
    pub ez: Vector3<T>,
    /// `x'_sp`: chordwise direction in the stroke plane, before pitching.
    pub ex1: Vector3<T>,
    /// `y'_sp = y_w`: the span axis, about which the wing pitches.
    pub ey1: Vector3<T>,
    /// `x_w`: the chord, pointing to the leading edge.
    pub exw: Vector3<T>,
    /// `z_w`: the wing normal.
    pub ezw: Vector3<T>,
    /// `cos α`, `sin α`: the chord in the (`x'`, `z'`) plane is `(cos α, −sin α)`.
    pub cos_alpha: T,
    /// See `cos_alpha`.
    pub sin_alpha: T,
}

impl<T: Real> WingFrame<T> {
    /// Frames for stroke plane angle `β` (given as `sin β`, `cos β`), flapping `φ` and pitch `α`.
    #[inline]
    pub fn new(sin_beta: f64, cos_beta: f64, phi: T, alpha: T) -> Self {
        let (sp, cp) = phi.sin_cos();
        let (sa, ca) = alpha.sin_cos();
        // Rows of R_β: x_sp = (cβ, 0, −sβ), y_sp = (0, 1, 0), z_sp = (sβ, 0, cβ).
        let ez = Vector3::new(T::cst(sin_beta), T::cst(0.0), T::cst(cos_beta));
        // Rows of R_φ R_β.
        let ex1 = Vector3::new(cp * cos_beta, sp, -cp * sin_beta);
        let ey1 = Vector3::new(-sp * cos_beta, cp, sp * sin_beta);
        // Rows of R_α R_φ R_β (pitching about y').
        let exw = ex1 * ca - ez * sa;
        let ezw = ex1 * sa + ez * ca;
        WingFrame { ez, ex1, ey1, exw, ezw, cos_alpha: ca, sin_alpha: sa }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_orthonormal_and_right_handed() {
        for &(b, p, a) in &[(-1.57, 0.3, 0.44), (0.2, -0.8, 2.7), (1.0, 1.2, -0.3)] {
            let f = WingFrame::new(f64::sin(b), f64::cos(b), p, a);
            let eyw = f.ey1;
            for v in [f.ez, f.ex1, f.ey1, f.exw, f.ezw] {
                assert!((v.norm() - 1.0).abs() < 1e-14);
            }
            assert!((f.exw.cross(&eyw) - f.ezw).norm() < 1e-14);
            assert!((f.ex1.cross(&f.ey1) - f.ez).norm() < 1e-14);
        }
    }
}
