//! The field of Models 1 and 2 at one wing phase, reduced to what the body state still changes.
//!
//! At a fixed phase the wing's angles, rates, frames and Model 2's inertial terms are numbers, and the
//! field becomes a short function of the state:
//! - the centre of pressure's chord-plane velocity `U` (eq. 2.34) is affine in `(u, w, q)`, and so are its
//!   components across and along the chord, `S = |U| sin α_A` and `C = |U| cos α_A`;
//! - the loads of both wings (eqs. 2.37–2.40) are the right wing's force along the chord's normal and
//!   along the chord (see [`Slot::rates`]) times fixed vectors;
//! - Model 2's generalised forces (eq. 2.29) are affine in those two forces and `sin θ, cos θ, q, q², q u, q w`
//!   (the wing's angular momentum rate is affine in `q`: the `q²` part of `ω × Iω` has no `y` component),
//!   and its mass matrix at that phase is a fixed 3×3 matrix whose inverse folds into the coefficients.
//!   Model 1 (eq. 2.6) is the same form with massless wings.
//!
//! A [`Slot`] holds those coefficients, and [`Slot::rates`] is the whole field: two affine maps, one square
//! root and one division side by side, three dot products, and `sin θ`, `cos θ`, which do not wait for the
//! aerodynamics. The time-domain runs of Models 1 and 2 evaluate it wherever a phase comes back with the
//! same controls (the phase cache keeps one slot per half-step phase); the first evaluation after the
//! controls change, off-grid times and one-off calls take the field as derived. The generic field on any scalar (the dual numbers of the
//! tangents, the averaged models) evaluates the same equations in the order they are derived; the two
//! agree to rounding (`core/tests/slot.rs`, 1e-13 relative).

use crate::model::aero::BodyAero;

/// The field of Models 1 and 2 at one wing phase (module docs).
#[derive(Debug, Clone, Copy, Default)]
pub struct Slot {
    /// `S` = `[1, u, w, q]` · this: the chord-plane velocity `U` of the centre of pressure crossed with the
    /// chord, `|U| sin α_A`, with `(u, w)` the body's velocity relative to the air.
    pub(crate) sin_u: [f64; 4],
    /// `C`, likewise: `U` along the chord, `|U| cos α_A`.
    pub(crate) cos_u: [f64; 4],
    /// Whether the aerodynamic loads are on.
    pub(crate) aero: bool,
    /// Whether the wings have inertia (Model 2); without it (Model 1) only the `N`, `T` columns and the
    /// body's own gravity (`sin θ` in `u̇`, `cos θ` in `ẇ`) and rotation (`q w` in `u̇`, `q u` in `ẇ`)
    /// entries of the rows are not zero.
    pub(crate) inertial: bool,
    /// `[u̇, ẇ, q̇]`: row `i` · the factors `1`, `sin θ`, `cos θ`, `q`, `q²`, `q u`, `q w` (ground velocity),
    /// `N = |U| S` and `T = (C² − S²)² / |U|²`.
    pub(crate) rows: [[f64; 9]; 3],
    /// The inverse mass matrix, for the body's own parasitic loads when they are on.
    pub(crate) inverse_mass: [[f64; 3]; 3],
}

/// The factors of [`Slot::rows`], in order.
pub(crate) const ONE: usize = 0;
pub(crate) const SIN: usize = 1;
pub(crate) const COS: usize = 2;
pub(crate) const Q: usize = 3;
pub(crate) const QQ: usize = 4;
pub(crate) const QU: usize = 5;
pub(crate) const QW: usize = 6;
pub(crate) const N: usize = 7;
pub(crate) const T: usize = 8;

impl Slot {
    /// `ẋ` at state `x` in the air moving at `air` (earth axes `(x_e, z_e)`, `None`: still), with the body's
    /// parasitic loads `body` when they are on.
    ///
    /// The wing's force, `½ ρ A_w |U|² (C_l Û⊥ − C_d Û)` (eqs. 2.37–2.39), is the same force written along
    /// the chord's normal and the chord, `½ ρ A_w |U|² (C_n n − C_t x_c)` with `C_n = 3.4 sin α_A` and
    /// `C_t = 0.4 cos² 2α_A`; with `S = |U| sin α_A` and `C = |U| cos α_A` that is `3.4 |U| S` along `n` and
    /// `0.4 (C² − S²)² / |U|²` along `−x_c`, so the square root and the one division both start from
    /// `|U|² = S² + C²` and neither waits for the other.
    #[inline]
    pub fn rates(&self, x: &[f64; 4], air: Option<[f64; 2]>, body: Option<&BodyAero>) -> [f64; 4] {
        let [u, w, theta, q] = *x;
        let (st, ct) = crate::model::trig::sin_cos(theta);
        let (mut n, mut t) = (0.0, 0.0);
        let (ur, wr) = match air {
            None => (u, w),
            Some([wx, wz]) => (u - (ct * wx - st * wz), w - (st * wx + ct * wz)),
        };
        if self.aero {
            let affine = |a: &[f64; 4]| (a[0] + a[1] * ur) + (a[2] * wr + a[3] * q);
            let (s, c) = (affine(&self.sin_u), affine(&self.cos_u));
            let speed2 = s * s + c * c;
            if speed2 != 0.0 {
                let d = c * c - s * s;
                (n, t) = (speed2.sqrt() * s, d * d / speed2);
            }
        }
        let (qq, qu, qw) = (q * q, q * u, q * w);
        let r = &self.rows;
        let mut d: [f64; 3] = if self.inertial {
            std::array::from_fn(|i| {
                let r = &r[i];
                ((r[ONE] + r[SIN] * st) + (r[COS] * ct + r[Q] * q))
                    + ((r[QQ] * qq + r[QU] * qu) + (r[QW] * qw + (r[N] * n + r[T] * t)))
            })
        } else {
            // Model 1 (eq. 2.6): gravity and the body's rotation enter u̇ and ẇ alone, once each.
            [
                (r[0][N] * n + r[0][T] * t) + (r[0][SIN] * st + r[0][QW] * qw),
                (r[1][N] * n + r[1][T] * t) + (r[1][COS] * ct + r[1][QU] * qu),
                r[2][N] * n + r[2][T] * t,
            ]
        };
        if let (true, Some(b)) = (self.aero, body) {
            let l = b.loads(ur, wr, q);
            for (i, m) in self.inverse_mass.iter().enumerate() {
                d[i] += m[0] * l.fx + m[1] * l.fz + m[2] * l.my;
            }
        }
        [d[0], d[1], q, d[2]]
    }
}
