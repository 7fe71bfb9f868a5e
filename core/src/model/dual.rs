//! Forward-mode dual numbers, so that the vector fields give their exact directional derivatives.
//!
//! The right-hand sides of the models are written once, generic over [`Real`]: with `f64` they are the
//! arithmetic every stepper runs (the same operations in the same order as before they were generic, so
//! results are unchanged to the bit); with [`Dual`] one evaluation returns the field and its derivative
//! along a direction of the states and inputs, `J·v`, exact to round-off (no difference step to choose).
//! That is what an FMI importer asks of `fmi2GetDirectionalDerivative`.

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
    /// `tanh x`.
    fn tanh(self) -> Self;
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
    fn tanh(self) -> Self {
        f64::tanh(self)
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

/// `v + d ε` with `ε² = 0`: a value and its derivative along one direction.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Dual {
    /// The value.
    pub v: f64,
    /// Its derivative along the seeded direction.
    pub d: f64,
}

impl Dual {
    /// A value `v` with derivative `d`.
    pub const fn new(v: f64, d: f64) -> Dual {
        Dual { v, d }
    }

    /// Values with their seeds, component by component.
    pub fn seed(values: &[f64], direction: &[f64]) -> Vec<Dual> {
        values.iter().zip(direction).map(|(&v, &d)| Dual::new(v, d)).collect()
    }
}

impl Add for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: Dual) -> Dual {
        Dual::new(self.v + o.v, self.d + o.d)
    }
}
impl Sub for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: Dual) -> Dual {
        Dual::new(self.v - o.v, self.d - o.d)
    }
}
impl Mul for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: Dual) -> Dual {
        Dual::new(self.v * o.v, self.d * o.v + self.v * o.d)
    }
}
impl Div for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: Dual) -> Dual {
        let v = self.v / o.v;
        Dual::new(v, (self.d - v * o.d) / o.v)
    }
}
impl Neg for Dual {
    type Output = Dual;
    #[inline]
    fn neg(self) -> Dual {
        Dual::new(-self.v, -self.d)
    }
}
impl Add<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn add(self, o: f64) -> Dual {
        Dual::new(self.v + o, self.d)
    }
}
impl Sub<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn sub(self, o: f64) -> Dual {
        Dual::new(self.v - o, self.d)
    }
}
impl Mul<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn mul(self, o: f64) -> Dual {
        Dual::new(self.v * o, self.d * o)
    }
}
impl Div<f64> for Dual {
    type Output = Dual;
    #[inline]
    fn div(self, o: f64) -> Dual {
        Dual::new(self.v / o, self.d / o)
    }
}

macro_rules! assign {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Dual {
            #[inline]
            fn $f(&mut self, o: Dual) {
                *self = *self $op o;
            }
        }
    };
}
assign!(AddAssign, add_assign, +);
assign!(SubAssign, sub_assign, -);
assign!(MulAssign, mul_assign, *);
assign!(DivAssign, div_assign, /);

impl num_traits::Zero for Dual {
    fn zero() -> Dual {
        Dual::new(0.0, 0.0)
    }
    fn is_zero(&self) -> bool {
        self.v == 0.0 && self.d == 0.0
    }
}

impl num_traits::One for Dual {
    fn one() -> Dual {
        Dual::new(1.0, 0.0)
    }
}

impl Real for Dual {
    #[inline]
    fn cst(v: f64) -> Self {
        Dual::new(v, 0.0)
    }
    #[inline]
    fn re(self) -> f64 {
        self.v
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (Dual::new(s, c * self.d), Dual::new(c, -s * self.d))
    }
    #[inline]
    fn tanh(self) -> Self {
        let t = self.v.tanh();
        Dual::new(t, (1.0 - t * t) * self.d)
    }
    #[inline]
    fn hypot(self, y: Self) -> Self {
        let r = self.v.hypot(y.v);
        let d = if r == 0.0 { 0.0 } else { (self.v * self.d + y.v * y.d) / r };
        Dual::new(r, d)
    }
    fn solve_spd4(m: &[[Dual; 4]; 4], b: &[Dual; 4]) -> Option<[Dual; 4]> {
        // a = M⁻¹ b, so da = M⁻¹ (db − dM a): the same factorisation twice.
        let ch = nalgebra::Matrix4::from_fn(|i, j| m[i][j].v).cholesky()?;
        let a = ch.solve(&nalgebra::Vector4::from_fn(|i, _| b[i].v));
        let rhs = nalgebra::Vector4::from_fn(|i, _| b[i].d - (0..4).map(|j| m[i][j].d * a[j]).sum::<f64>());
        let da = ch.solve(&rhs);
        Some(std::array::from_fn(|i| Dual::new(a[i], da[i])))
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
            assert_eq!((s.d, c.d), (x.cos(), -x.sin()));
            assert!((d.tanh().d - 1.0 / x.cosh().powi(2)).abs() < 1e-15);
            let y = Dual::new(0.7, 0.0);
            assert!((d.hypot(y).d - x / x.hypot(0.7)).abs() < 1e-15);
            assert!(((d * d / (d + 3.0)).d - (x * x + 6.0 * x) / (x + 3.0).powi(2)).abs() < 1e-14);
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
            assert!((a[i].d - (p[i] - q[i]) / (2.0 * h)).abs() < 1e-8, "{i}");
        }
    }
}
