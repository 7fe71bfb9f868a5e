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
//! agree to rounding (`core/tests/slot.rs`, 1e-13 relative). `rates_lanes` is the same field for
//! vehicles side by side in vector lanes (the batch, [`crate::integrate::batch`]): one function,
//! `accelerations`, serves both, its multiplies and adds fused in the lanes (one instruction each there)
//! and not for the vehicle alone, so a lane computes what its vehicle alone would to rounding; the same
//! function on dual numbers ([`Slot::rates`] on jets) gives the cached field's derivatives in the state.

use crate::model::aero::BodyAero;
use crate::model::dual::Real;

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
    /// Whether the wings are massless (Model 1, eq. 2.6): then only the `N`, `T` columns and the body's own
    /// gravity (`sin θ` in `u̇`, `cos θ` in `ẇ`) and rotation (`q w` in `u̇`, `q u` in `ẇ`) entries of the
    /// rows are not zero, and the field sums those alone, in the order of the whole sum (so the same
    /// numbers, without the zeros' multiplications).
    pub(crate) massless: bool,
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
    ///
    /// On any scalar: on [`crate::model::dual::Jet`]s, the compiled field's derivatives with respect to the
    /// state, which is all a phase's coefficients leave to vary.
    #[inline]
    pub fn rates<X: Real>(&self, x: &[X; 4], air: Option<[X; 2]>, body: Option<&BodyAero>) -> [X; 4] {
        let [u, w, theta, q] = *x;
        let (st, ct) = theta.sin_cos_inline();
        let (ur, wr) = match air {
            None => (u, w),
            Some([wx, wz]) => (u - (ct * wx - st * wz), w - (st * wx + ct * wz)),
        };
        let v = ([u, w, q], [ur, wr], [st, ct]);
        let mut d = if self.massless {
            accelerations::<X, true, false>(self, 0, v, self.aero)
        } else {
            accelerations::<X, false, false>(self, 0, v, self.aero)
        };
        if let (true, Some(b)) = (self.aero, body) {
            let l = b.loads(ur, wr, q);
            for (i, m) in self.inverse_mass.iter().enumerate() {
                d[i] += l.fx * m[0] + l.fz * m[1] + l.my * m[2];
            }
        }
        [d[0], d[1], q, d[2]]
    }
}

/// A slot's coefficients as lane `l` of a set of vehicles side by side sees them: one slot that every
/// lane shares ([`Slot`]), or a slot per lane ([`LaneSlots`]).
pub(crate) trait Coefficients {
    /// Whether every lane's wings are massless ([`Slot::massless`]).
    fn massless(&self) -> bool;
    /// [`Slot::sin_u`]`[j]` of lane `l`.
    fn sin_u(&self, l: usize, j: usize) -> f64;
    /// [`Slot::cos_u`]`[j]` of lane `l`.
    fn cos_u(&self, l: usize, j: usize) -> f64;
    /// [`Slot::rows`]`[i][j]` of lane `l`.
    fn row(&self, l: usize, i: usize, j: usize) -> f64;
}

impl Coefficients for Slot {
    #[inline(always)]
    fn massless(&self) -> bool {
        self.massless
    }
    #[inline(always)]
    fn sin_u(&self, _: usize, j: usize) -> f64 {
        self.sin_u[j]
    }
    #[inline(always)]
    fn cos_u(&self, _: usize, j: usize) -> f64 {
        self.cos_u[j]
    }
    #[inline(always)]
    fn row(&self, _: usize, i: usize, j: usize) -> f64 {
        self.rows[i][j]
    }
}

/// The slots of `L` vehicles at one phase, coefficient by coefficient (structure of arrays, so that lane
/// `l`'s are the `l`-th of consecutive numbers); a slot whose aerodynamics are off has zero `S`, `C`
/// coefficients here, which is the same field ([`Slot::rates`] with `|U| = 0`).
#[derive(Debug, Clone, Copy)]
pub(crate) struct LaneSlots<const L: usize> {
    sin_u: [[f64; L]; 4],
    cos_u: [[f64; L]; 4],
    rows: [[[f64; L]; 9]; 3],
    massless: bool,
}

impl<const L: usize> LaneSlots<L> {
    /// Lane `l`'s is `slots[l]`.
    pub(crate) fn new(slots: [&Slot; L]) -> Self {
        let on = |l: usize, v: f64| if slots[l].aero { v } else { 0.0 };
        LaneSlots {
            sin_u: std::array::from_fn(|j| std::array::from_fn(|l| on(l, slots[l].sin_u[j]))),
            cos_u: std::array::from_fn(|j| std::array::from_fn(|l| on(l, slots[l].cos_u[j]))),
            rows: std::array::from_fn(|i| std::array::from_fn(|j| std::array::from_fn(|l| slots[l].rows[i][j]))),
            massless: slots.iter().all(|s| s.massless),
        }
    }
}

impl<const L: usize> Coefficients for LaneSlots<L> {
    #[inline(always)]
    fn massless(&self) -> bool {
        self.massless
    }
    #[inline(always)]
    fn sin_u(&self, l: usize, j: usize) -> f64 {
        self.sin_u[j][l]
    }
    #[inline(always)]
    fn cos_u(&self, l: usize, j: usize) -> f64 {
        self.cos_u[j][l]
    }
    #[inline(always)]
    fn row(&self, l: usize, i: usize, j: usize) -> f64 {
        self.rows[i][j][l]
    }
}

/// `[u̇, ẇ, q̇]` of lane `l` at ground velocity `(u, w)`, air-relative velocity `(ur, wr)`, pitch rate `q`
/// and `(sin θ, cos θ)`, the wing's loads included when `aero` ([`Slot::rates`]); `MASSLESS`: the sums of
/// [`Slot::massless`]; `FUSED`: each `x a + c` as one fused operation (the lanes). One function for one
/// vehicle and for lanes of them, so that a lane computes what the vehicle alone would, to rounding.
// Each coefficient multiplies from the right (`X · f64`, what [`Real`] offers); products and sums of two
// numbers commute exactly, so on `f64` these are the same numbers as written coefficient first.
#[inline(always)]
fn accelerations<X: Real, const MASSLESS: bool, const FUSED: bool>(
    k: &impl Coefficients,
    l: usize,
    ([u, w, q], [ur, wr], [st, ct]): ([X; 3], [X; 2], [X; 2]),
    aero: bool,
) -> [X; 3] {
    // `x a + c`, fused or as written (then a product and a sum of two numbers, which commute exactly).
    let madd = |x: X, a: f64, c: X| if FUSED { x.mul_add(a, c) } else { x * a + c };
    let (mut n, mut t) = (X::zero(), X::zero());
    if aero {
        let s = madd(ur, k.sin_u(l, 1), X::cst(k.sin_u(l, 0))) + madd(wr, k.sin_u(l, 2), q * k.sin_u(l, 3));
        let c = madd(ur, k.cos_u(l, 1), X::cst(k.cos_u(l, 0))) + madd(wr, k.cos_u(l, 2), q * k.cos_u(l, 3));
        let speed2 = s * s + c * c;
        let d = c * c - s * s;
        // Both computed and then chosen, so that lanes of vehicles do not branch.
        let (n1, t1) = (speed2.sqrt() * s, d * d / speed2);
        (n, t) = if speed2.re() != 0.0 { (n1, t1) } else { (X::zero(), X::zero()) };
    }
    let (qq, qu, qw) = (q * q, q * u, q * w);
    if MASSLESS {
        // The whole sum below with its zero terms left out: adding them changes no number but a zero's sign.
        let r = |i: usize, j: usize| k.row(l, i, j);
        let wing = |i: usize| madd(n, r(i, N), t * r(i, T));
        // Fused, the whole sum of row 0 keeps `sin θ`'s product apart and fuses `q w`'s, and row 1 fuses
        // neither (`q u`'s product meets a zero's): so does this, to give the whole sum's numbers.
        return [st * r(0, SIN) + madd(qw, r(0, QW), wing(0)), ct * r(1, COS) + (qu * r(1, QU) + wing(1)), wing(2)];
    }
    let row = |i: usize| {
        let r = |j: usize| k.row(l, i, j);
        (madd(st, r(SIN), X::cst(r(ONE))) + madd(ct, r(COS), q * r(Q)))
            + (madd(qq, r(QQ), qu * r(QU)) + madd(qw, r(QW), madd(n, r(N), t * r(T))))
    };
    [row(0), row(1), row(2)]
}

/// [`Slot::rates`] of `L` vehicles in still air without body loads, side by side: `x[i][l]` is component
/// `i` of lane `l`'s state. Each lane's rates are those of [`Slot::rates`] for its vehicle but for the sine
/// and cosine of `θ`, whose polynomials are fused ([`crate::model::trig::sin_cos_fused`]: the lanes run
/// where the CPU fuses in one instruction), so the two agree to rounding; every lane computes the same
/// numbers whatever its neighbours.
#[inline(always)]
pub(crate) fn rates_lanes<const L: usize>(k: &impl Coefficients, x: &[[f64; L]; 4]) -> [[f64; L]; 4] {
    use crate::model::trig::{reduced_fused, reduces, sin_cos_fused};
    // The inline sin and cos without a branch per lane where every lane's θ is in their range (always,
    // inside the model's domain), with libm's in a lane that is not.
    let inline = x[2].iter().fold(true, |all, &theta| all & reduces(theta));
    match (k.massless(), inline) {
        (true, true) => lanes::<L, true>(k, x, reduced_fused),
        (false, true) => lanes::<L, false>(k, x, reduced_fused),
        (true, false) => lanes::<L, true>(k, x, sin_cos_fused),
        (false, false) => lanes::<L, false>(k, x, sin_cos_fused),
    }
}

/// [`rates_lanes`] of one kind of wing, with `trig`'s sine and cosine of `θ`.
#[inline(always)]
fn lanes<const L: usize, const MASSLESS: bool>(
    k: &impl Coefficients,
    x: &[[f64; L]; 4],
    trig: impl Fn(f64) -> (f64, f64),
) -> [[f64; L]; 4] {
    let mut out = [[0.0; L]; 4];
    for l in 0..L {
        let (u, w, q) = (x[0][l], x[1][l], x[3][l]);
        let (st, ct) = trig(x[2][l]);
        let d = accelerations::<f64, MASSLESS, true>(k, l, ([u, w, q], [u, w], [st, ct]), true);
        (out[0][l], out[1][l], out[2][l], out[3][l]) = (d[0], d[1], q, d[2]);
    }
    out
}
