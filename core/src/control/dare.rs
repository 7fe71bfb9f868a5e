//! The discrete-time algebraic Riccati equation
//! `X = AᵀXA − AᵀXB (R + BᵀXB)⁻¹ BᵀXA + Q`, for LQ design on the beat-to-beat map.
//!
//! Solved by the structure-preserving doubling algorithm (Chu, Fan, Lin & Wang 2004): with
//! `A₀ = A`, `G₀ = BR⁻¹Bᵀ`, `H₀ = Q`, and `W = (I + G_k H_k)⁻¹`,
//! `A_{k+1} = A_k W A_k`, `G_{k+1} = G_k + A_k W G_k A_kᵀ`, `H_{k+1} = H_k + A_kᵀ H_k W A_k`;
//! `H_k` converges quadratically to the stabilising `X` when `(A, B)` is stabilisable and `(Q, A)`
//! detectable. No eigenvectors are needed. The result is refused with a typed error when `A − BK` is not
//! Schur stable or the residual stays large.

use super::care::check;
use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// A stabilising discrete Riccati solution.
#[derive(Debug, Clone)]
pub struct DareSolution {
    /// `X = Xᵀ ≥ 0`.
    pub x: DMatrix<f64>,
    /// `K = (R + BᵀXB)⁻¹ BᵀXA`; `u = −Kx`.
    pub k: DMatrix<f64>,
    /// Relative residual of the equation.
    pub residual: f64,
    /// Eigenvalues of `A − BK`, all inside the unit circle.
    pub closed_loop: Vec<(f64, f64)>,
}

const MAX_DOUBLINGS: usize = 60;

/// Stabilising solution of the DARE.
pub fn solve_dare(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DareSolution> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let r_inv = r.clone().try_inverse().ok_or(Error::Numerical("R is singular"))?;
    let (mut ak, mut gk, mut hk) = (a.clone(), b * &r_inv * b.transpose(), q.clone());
    let mut converged = false;
    for _ in 0..MAX_DOUBLINGS {
        let w = (&eye + &gk * &hk)
            .try_inverse()
            .ok_or_else(|| Error::NoStabilizingSolution { reason: "I + GH singular in the doubling".into() })?;
        let a_next = &ak * &w * &ak;
        let g_next = &gk + &ak * &w * &gk * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &w * &ak;
        if !h_next.iter().all(|v| v.is_finite()) {
            return Err(Error::NoStabilizingSolution { reason: "the doubling diverged".into() });
        }
        let change = (&h_next - &hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        (ak, gk, hk) = (a_next, g_next, h_next);
        if change < 1e-15 || ak.norm() < 1e-300 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(Error::NoStabilizingSolution { reason: "the doubling did not converge".into() });
    }
    let x = (&hk + hk.transpose()) * 0.5;
    let btx = b.transpose() * &x;
    let k = (r + &btx * b).lu().solve(&(&btx * a)).ok_or(Error::Numerical("R + BᵀXB is singular"))?;
    let atxa = a.transpose() * &x * a;
    let cross = a.transpose() * &x * b * &k;
    let res = (&atxa - &cross + q - &x).norm() / (atxa.norm() + cross.norm() + q.norm() + x.norm());
    let closed_loop = crate::analysis::numeric::eigenvalues(&(a - b * &k))?;
    if closed_loop.iter().any(|&(re, im)| re.hypot(im) >= 1.0) {
        return Err(Error::NoStabilizingSolution {
            reason: "A − BK is not Schur stable: (A, B) not stabilisable or (Q, A) not detectable".into(),
        });
    }
    if res.is_nan() || res >= 1e-8 {
        return Err(Error::NoStabilizingSolution { reason: format!("residual {res:.2e} too large") });
    }
    Ok(DareSolution { x, k, residual: res, closed_loop })
}
