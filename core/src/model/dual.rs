//! Forward-mode dual numbers, so that the vector fields give their exact directional derivatives.
//!
//! The right-hand sides of the models are written once, generic over [`Real`]: with `f64` they are the
//! arithmetic every stepper runs (the same operations in the same order as before they were generic, so
//! results are unchanged to the bit); with [`Dual`] one evaluation returns the field and its derivative
//! along a direction of the states and inputs, `J·v`, exact to round-off (no difference step to choose).
//! That is what an FMI importer asks of `fmi2GetDirectionalDerivative`. A [`Jet`] carries `D` directions
//! at once ([`Dual`] is the one-direction jet), so that one evaluation gives `D` columns of a Jacobian: the
//! beat map's, by the variational equation stepped with the state ([`crate::analysis::beatmap`]).

use std::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar the vector fields can be evaluated on: `f64`, or [`Dual`] to carry a derivative.
pub trait Real:
    nalgebra::Scalar
    + Copy
    + num_traits::Zero
    + num_traits::One
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
    + Mul<f64, Output = Self>
    + Div<f64, Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
{
    /// A constant (no derivative).
    fn cst(v: f64) -> Self;
    /// The value without its derivative.
    fn re(self) -> f64;
    /// `(sin x, cos x)`.
    fn sin_cos(self) -> (Self, Self);
    /// `(sin x, cos x)` as the compiled field takes them ([`crate::model::trig::sin_cos`], inline; on a
    /// [`Jet`], its value with the derivatives).
    fn sin_cos_inline(self) -> (Self, Self);
    /// `tanh x`.
    fn tanh(self) -> Self;
    /// `√x`.
    fn sqrt(self) -> Self;
    /// `self a + c` with one rounding where the scalar has a fused multiply-add (`f64`), as written where
    /// it does not.
    fn mul_add(self, a: f64, c: Self) -> Self;
    /// `√(x² + y²)` without undue overflow.
    fn hypot(self, y: Self) -> Self;
    /// Solves `M a = b` for a symmetric positive definite `M` (Cholesky); `None` if `M` is not.
    fn solve_spd4(m: &[[Self; 4]; 4], b: &[Self; 4]) -> Option<[Self; 4]>;
}

impl Real for f64 {
    #[inline(always)]
    fn cst(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn re(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline(always)]
    fn sin_cos_inline(self) -> (Self, Self) {
        crate::model::trig::sin_cos(self)
    }
    #[inline(always)]
    fn tanh(self) -> Self {
        f64::tanh(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn mul_add(self, a: f64, c: Self) -> Self {
        f64::mul_add(self, a, c)
    }
    #[inline(always)]
    fn hypot(self, y: Self) -> Self {
        f64::hypot(self, y)
    }
    #[inline]
    fn solve_spd4(m: &[[f64; 4]; 4], b: &[f64; 4]) -> Option<[f64; 4]> {
        let m = nalgebra::Matrix4::from_fn(|i, j| m[i][j]);
        m.cholesky().map(|ch| ch.solve(&nalgebra::Vector4::from(*b)).into())
    }
}

/// `v + Σ dᵢ εᵢ` with `εᵢ εⱼ = 0`: a value and its derivatives along `D` directions at once, so that one
/// evaluation of a field gives `D` columns of its Jacobian (the value computed once, each operation's
/// derivative rule applied to every direction).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<const D: usize> {
    /// The value.
    pub v: f64,
    /// Its derivatives along the seeded directions.
    pub d: [f64; D],
}

/// A value and its derivative along one direction: what a directional derivative needs.
pub type Dual = Jet<1>;

impl Dual {
    /// A value `v` with derivative `d`.
    pub const fn new(v: f64, d: f64) -> Dual {
        Jet { v, d: [d] }
    }

    /// Values with their seeds, component by component.
    pub fn seed(values: &[f64], direction: &[f64]) -> Vec<Dual> {
        values.iter().zip(direction).map(|(&v, &d)| Dual::new(v, d)).collect()
    }
}

impl<const D: usize> Jet<D> {
    /// A value `v` with derivatives `d`.
    #[inline(always)]
    pub const fn with(v: f64, d: [f64; D]) -> Self {
        Jet { v, d }
    }

    /// The value `v` seeded as the `i`-th of the `D` directions (derivative 1 along it, 0 along the rest).
    #[inline]
    pub fn variable(v: f64, i: usize) -> Self {
        let mut d = [0.0; D];
        d[i] = 1.0;
        Jet { v, d }
    }

    /// `v` with derivatives `a · self.d` (the chain rule through a function of slope `a`).
    #[inline(always)]
    fn chain(self, v: f64, a: f64) -> Self {
        let mut d = self.d;
        for di in &mut d {
            *di *= a;
        }
        Jet { v, d }
    }

    /// `v` with derivatives `a · self.d + b · o.d` (a sum or a difference with `a`, `b` of ±1: exact, the
    /// same numbers as `self.d ± o.d`).
    #[inline(always)]
    fn chain2(self, o: Self, v: f64, a: f64, b: f64) -> Self {
        let mut d = self.d;
        for (di, oi) in d.iter_mut().zip(&o.d) {
            *di = *di * a + b * oi;
        }
        Jet { v, d }
    }
}

impl<const D: usize> Default for Jet<D> {
    fn default() -> Self {
        Jet { v: 0.0, d: [0.0; D] }
    }
}

impl<const D: usize> Add for Jet<D> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        self.chain2(o, self.v + o.v, 1.0, 1.0)
    }
}
impl<const D: usize> Sub for Jet<D> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        self.chain2(o, self.v - o.v, 1.0, -1.0)
    }
}
impl<const D: usize> Mul for Jet<D> {
    type Output = Self;
    #[inline]
    fn mul(self, o: Self) -> Self {
        self.chain2(o, self.v * o.v, o.v, self.v)
    }
}
impl<const D: usize> Div for Jet<D> {
    type Output = Self;
    #[inline]
    fn div(self, o: Self) -> Self {
        let v = self.v / o.v;
        let mut d = self.d;
        for (di, oi) in d.iter_mut().zip(&o.d) {
            *di = (*di - v * oi) / o.v;
        }
        Jet { v, d }
    }
}
impl<const D: usize> Neg for Jet<D> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0)
    }
}
impl<const D: usize> Add<f64> for Jet<D> {
    type Output = Self;
    #[inline]
    fn add(self, o: f64) -> Self {
        Jet { v: self.v + o, d: self.d }
    }
}
impl<const D: usize> Sub<f64> for Jet<D> {
    type Output = Self;
    #[inline]
    fn sub(self, o: f64) -> Self {
        Jet { v: self.v - o, d: self.d }
    }
}
impl<const D: usize> Mul<f64> for Jet<D> {
    type Output = Self;
    #[inline]
    fn mul(self, o: f64) -> Self {
        self.chain(self.v * o, o)
    }
}
impl<const D: usize> Div<f64> for Jet<D> {
    type Output = Self;
    #[inline]
    fn div(self, o: f64) -> Self {
        let mut d = self.d;
        for di in &mut d {
            *di /= o;
        }
        Jet { v: self.v / o, d }
    }
}

macro_rules! assign {
    ($tr:ident, $f:ident, $op:tt) => {
        impl<const D: usize> $tr for Jet<D> {
            #[inline]
            fn $f(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}
assign!(AddAssign, add_assign, +);
assign!(SubAssign, sub_assign, -);
assign!(MulAssign, mul_assign, *);
assign!(DivAssign, div_assign, /);

impl<const D: usize> num_traits::Zero for Jet<D> {
    fn zero() -> Self {
        Jet::default()
    }
    fn is_zero(&self) -> bool {
        self.v == 0.0 && self.d.iter().all(|d| *d == 0.0)
    }
}

impl<const D: usize> num_traits::One for Jet<D> {
    fn one() -> Self {
        Jet::with(1.0, [0.0; D])
    }
}

impl<const D: usize> Real for Jet<D> {
    #[inline]
    fn cst(v: f64) -> Self {
        Jet::with(v, [0.0; D])
    }
    #[inline]
    fn re(self) -> f64 {
        self.v
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline]
    fn sin_cos_inline(self) -> (Self, Self) {
        let (s, c) = crate::model::trig::sin_cos(self.v);
        (self.chain(s, c), self.chain(c, -s))
    }
    #[inline]
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        self.chain(t, 1.0 - t * t)
    }
    #[inline]
    fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        self.chain(r, 0.5 / r)
    }
    #[inline]
    fn mul_add(self, a: f64, c: Self) -> Self {
        self * a + c
    }
    #[inline]
    fn hypot(self, y: Self) -> Self {
        let r = self.v.hypot(y.v);
        if r == 0.0 {
            return Jet::cst(0.0);
        }
        let mut d = self.d;
        for (di, yi) in d.iter_mut().zip(&y.d) {
            *di = (self.v * *di + y.v * yi) / r;
        }
        Jet { v: r, d }
    }
    fn solve_spd4(m: &[[Self; 4]; 4], b: &[Self; 4]) -> Option<[Self; 4]> {
        // a = M⁻¹ b, so along each direction da = M⁻¹ (db − dM a): one factorisation for all of them.
        let ch = nalgebra::Matrix4::from_fn(|i, j| m[i][j].v).cholesky()?;
        let a = ch.solve(&nalgebra::Vector4::from_fn(|i, _| b[i].v));
        let mut out: [Self; 4] = std::array::from_fn(|i| Jet::cst(a[i]));
        for k in 0..D {
            let rhs = nalgebra::Vector4::from_fn(|i, _| b[i].d[k] - (0..4).map(|j| m[i][j].d[k] * a[j]).sum::<f64>());
            let da = ch.solve(&rhs);
            for i in 0..4 {
                out[i].d[k] = da[i];
            }
        }
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each elementary derivative against its closed form at a few points.
    #[test]
    fn elementary_derivatives() {
        for x in [-1.3, -0.2, 0.4, 2.1] {
            let d = Dual::new(x, 1.0);
            let (s, c) = d.sin_cos();
            assert_eq!((s.d[0], c.d[0]), (x.cos(), -x.sin()));
            assert!((d.tanh().d[0] - 1.0 / x.cosh().powi(2)).abs() < 1e-15);
            let y = Dual::new(0.7, 0.0);
            assert!((d.hypot(y).d[0] - x / x.hypot(0.7)).abs() < 1e-15);
            assert!(((d * d / (d + 3.0)).d[0] - (x * x + 6.0 * x) / (x + 3.0).powi(2)).abs() < 1e-14);
        }
    }

    /// The tangent of a 4×4 solve agrees with a central difference of the solve.
    #[test]
    fn spd_solve_tangent() {
        let m = |s: f64| -> [[f64; 4]; 4] {
            std::array::from_fn(|i| std::array::from_fn(|j| if i == j { 4.0 + s * i as f64 } else { 0.5 + s }))
        };
        let b = |s: f64| -> [f64; 4] { std::array::from_fn(|i| 1.0 + i as f64 * s) };
        let s = 0.3;
        let md: [[Dual; 4]; 4] = std::array::from_fn(|i| {
            std::array::from_fn(|j| Dual::new(m(s)[i][j], if i == j { i as f64 } else { 1.0 }))
        });
        let bd: [Dual; 4] = std::array::from_fn(|i| Dual::new(b(s)[i], i as f64));
        let a = Dual::solve_spd4(&md, &bd).expect("positive definite");
        let h = 1e-6;
        let (p, q) = (f64::solve_spd4(&m(s + h), &b(s + h)).unwrap(), f64::solve_spd4(&m(s - h), &b(s - h)).unwrap());
        for i in 0..4 {
            assert!((a[i].d[0] - (p[i] - q[i]) / (2.0 * h)).abs() < 1e-8, "{i}");
        }
    }
}
