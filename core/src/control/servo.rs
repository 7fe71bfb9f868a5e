//! The LQ servo of Fig. 5.1: the plant `ẋ = Ax + Bu` augmented with `ż = r − Cx` (integrals of the
//! tracking errors of `y = [u, w, θ]`), and the state feedback `u = −K_x x − K_z z` that minimises
//! `∫ ([x; z]ᵀ Q [x; z] + uᵀ R u) dt` (eq. 5.1) with diagonal `Q` (7) and `R` (3).

use super::care::solve_care;
use crate::error::{Error, Result};
use crate::{
    analysis::linearize::StateSpace,
    analysis::numeric::{dynamic, Pole},
};
use nalgebra::{DMatrix, DVector, SMatrix};
use serde::{Deserialize, Serialize};

/// Diagonal LQ weights: `q` on `[u, w, θ, q, ∫e_u, ∫e_w, ∫e_θ]`, `r` on `[φ₀, α_m, α₀]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// State and integrator weights (≥ 0).
    pub q: [f64; 7],
    /// Control weights (> 0).
    pub r: [f64; 3],
}

impl Default for Weights {
    /// The project's default hover design: on Model 1 its input crossover is 49 rad/s, near the thesis's
    /// chosen 48 rad/s design of section 5.1 (`docs/model.md`).
    fn default() -> Self {
        Weights { q: [1.0, 1.0, 10.0, 0.01, 100.0, 100.0, 300.0], r: [100.0, 100.0, 100.0] }
    }
}

impl Weights {
    /// Checks that every weight is finite, `Q ≥ 0`, `R > 0`.
    pub fn validate(&self) -> Result<()> {
        for (i, &v) in self.q.iter().enumerate() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::BadWeight { name: "Q", index: i, value: v, expected: "must be finite and >= 0" });
            }
        }
        for (i, &v) in self.r.iter().enumerate() {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::BadWeight { name: "R", index: i, value: v, expected: "must be finite and > 0" });
            }
        }
        Ok(())
    }

    /// From slices (for CLI and service input), checking the lengths.
    pub fn from_slices(q: &[f64], r: &[f64]) -> Result<Self> {
        if q.len() != 7 {
            return Err(Error::Length { name: "Q", got: q.len(), expected: 7 });
        }
        if r.len() != 3 {
            return Err(Error::Length { name: "R", got: r.len(), expected: 3 });
        }
        let w = Weights { q: std::array::from_fn(|i| q[i]), r: std::array::from_fn(|i| r[i]) };
        w.validate()?;
        Ok(w)
    }
}

/// A designed LQ servo.
#[derive(Debug, Clone, Serialize)]
pub struct ServoDesign {
    /// The weights.
    pub weights: Weights,
    /// The plant it was designed on.
    #[serde(skip)]
    pub plant: StateSpace,
    /// `A_aug = [[A, 0], [−C, 0]]` (7×7); serialised row by row.
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub a_aug: SMatrix<f64, 7, 7>,
    /// `B_aug = [[B], [0]]` (7×3).
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub b_aug: SMatrix<f64, 7, 3>,
    /// `K = [K_x, K_z]` (3×7); `u = −K [x; z]`.
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub k: SMatrix<f64, 3, 7>,
    /// Relative residual of the Riccati equation.
    pub riccati_residual: f64,
    /// Poles of `A_aug − B_aug K`, sorted by real part.
    pub closed_loop_poles: Vec<Pole>,
}

/// The augmented matrices of Fig. 5.1.
pub fn augment(ss: &StateSpace) -> (SMatrix<f64, 7, 7>, SMatrix<f64, 7, 3>) {
    let mut a = SMatrix::<f64, 7, 7>::zeros();
    let mut b = SMatrix::<f64, 7, 3>::zeros();
    a.fixed_view_mut::<4, 4>(0, 0).copy_from(&ss.a);
    a.fixed_view_mut::<3, 4>(4, 0).copy_from(&-ss.c);
    b.fixed_view_mut::<4, 3>(0, 0).copy_from(&ss.b);
    (a, b)
}

/// The servo law `−K_x δx − K_z z` of a gain `K = [K_x, K_z]`, continuous or beat-synchronous.
#[inline]
pub(crate) fn servo_law(k: &SMatrix<f64, 3, 7>, dx: &[f64; 4], z: &[f64; 3]) -> [f64; 3] {
    std::array::from_fn(|i| {
        -(0..4).map(|j| k[(i, j)] * dx[j]).sum::<f64>() - (0..3).map(|j| k[(i, 4 + j)] * z[j]).sum::<f64>()
    })
}

/// Designs the LQ servo for a linear plant.
pub fn design_servo(ss: &StateSpace, w: &Weights) -> Result<ServoDesign> {
    w.validate()?;
    let (a, b) = augment(ss);
    let q = DMatrix::from_diagonal(&DVector::from_column_slice(&w.q));
    let r = DMatrix::from_diagonal(&DVector::from_column_slice(&w.r));
    let sol = solve_care(&dynamic(&a), &dynamic(&b), &q, &r)?;
    let k = SMatrix::<f64, 3, 7>::from_fn(|i, j| sol.k[(i, j)]);
    let mut poles: Vec<Pole> = sol.closed_loop.iter().map(|&(re, im)| Pole::new(re, im)).collect();
    crate::analysis::numeric::sort_poles(&mut poles);
    Ok(ServoDesign {
        weights: *w,
        plant: ss.clone(),
        a_aug: a,
        b_aug: b,
        k,
        riccati_residual: sol.residual,
        closed_loop_poles: poles,
    })
}

impl ServoDesign {
    /// The same gains on another plant (e.g. Model 1's controller on Model 2, Table 5.3): the augmented
    /// matrices and closed-loop poles are recomputed, the weights and Riccati residual kept.
    pub fn transplant(&self, ss: &StateSpace) -> Result<ServoDesign> {
        let (a, b) = augment(ss);
        let mut poles: Vec<Pole> = crate::analysis::numeric::eigenvalues(&dynamic(&(a - b * self.k)))?
            .into_iter()
            .map(|(re, im)| Pole::new(re, im))
            .collect();
        crate::analysis::numeric::sort_poles(&mut poles);
        Ok(ServoDesign { plant: ss.clone(), a_aug: a, b_aug: b, closed_loop_poles: poles, ..self.clone() })
    }

    /// Smallest damping ratio of the closed-loop poles.
    pub fn min_damping(&self) -> f64 {
        self.closed_loop_poles.iter().map(|p| p.damping).fold(f64::INFINITY, f64::min)
    }

    /// The correction `δu = −K_x δx − K_z z`.
    #[inline]
    pub fn control(&self, dx: &[f64; 4], z: &[f64; 3]) -> [f64; 3] {
        servo_law(&self.k, dx, z)
    }

    /// Closed-loop matrices `(A_cl, B_r)` with `r` as input: `A_cl = A_aug − B_aug K`, `B_r = [0; I]`.
    pub fn closed_loop(&self) -> (DMatrix<f64>, DMatrix<f64>) {
        let a = dynamic(&self.a_aug);
        let b = dynamic(&self.b_aug);
        let k = dynamic(&self.k);
        let mut br = DMatrix::zeros(7, 3);
        for i in 0..3 {
            br[(4 + i, i)] = 1.0;
        }
        (a - b * k, br)
    }
}
