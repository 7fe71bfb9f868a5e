//! The continuous-time algebraic Riccati equation `AᵀX + XA − XBR⁻¹BᵀX + Q = 0`.
//!
//! Solved by the matrix sign function of the Hamiltonian (Roberts 1971; Byers 1987) with determinant
//! scaling, which needs no ordered Schur form and is insensitive to the poor scaling of this vehicle
//! (`B` entries of order 10³), then polished by Newton–Kleinman steps (each a Lyapunov equation) from that
//! stabilising start. The result is refused with a typed error when `A − BK` is not Hurwitz — that is,
//! when `(A, B)` is not stabilisable or `(Q, A)` not detectable — or when the residual stays large.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// A stabilising Riccati solution.
#[derive(Debug, Clone)]
pub struct CareSolution {
    /// `X = Xᵀ ≥ 0`.
    pub x: DMatrix<f64>,
    /// `K = R⁻¹ BᵀX`.
    pub k: DMatrix<f64>,
    /// `‖AᵀX + XA − XGX + Q‖_F / (‖AᵀX‖_F + ‖XA‖_F + ‖XGX‖_F + ‖Q‖_F)`.
    pub residual: f64,
    /// Eigenvalues of `A − BK`, all with negative real part.
    pub closed_loop: Vec<(f64, f64)>,
}

fn residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    let atx = a.transpose() * x;
    let xa = x * a;
    let xgx = x * g * x;
    let r = &atx + &xa - &xgx + q;
    r.norm() / (atx.norm() + xa.norm() + xgx.norm() + q.norm()).max(f64::MIN_POSITIVE)
}

/// Solves `FᵀX + XF = −M` by the Kronecker form (fine for the n ≤ 10 of this project).
pub fn lyapunov(f: &DMatrix<f64>, m: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = f.nrows();
    let ft = f.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let op = eye.kronecker(&ft) + ft.kronecker(&eye);
    let rhs = DMatrix::from_column_slice(n * n, 1, (-m).as_slice());
    let v = op.lu().solve(&rhs).ok_or(Error::Numerical("singular Lyapunov operator"))?;
    let x = DMatrix::from_column_slice(n, n, v.as_slice());
    Ok((&x + x.transpose()) * 0.5)
}

pub(crate) fn check(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<()> {
    let n = a.nrows();
    let bad = |s: &str| Err(Error::NoStabilizingSolution { reason: s.to_string() });
    if a.ncols() != n || b.nrows() != n || q.shape() != (n, n) || r.shape() != (b.ncols(), b.ncols()) {
        return bad("matrix dimensions do not agree");
    }
    if a.iter().chain(b.iter()).chain(q.iter()).chain(r.iter()).any(|v| !v.is_finite()) {
        return bad("a matrix has a NaN or infinite entry");
    }
    if (q - q.transpose()).norm() > 1e-12 * q.norm().max(1.0) || (r - r.transpose()).norm() > 1e-12 * r.norm() {
        return bad("Q and R must be symmetric");
    }
    if r.clone().cholesky().is_none() {
        return bad("R must be positive definite");
    }
    if q.clone().symmetric_eigenvalues().iter().any(|&e| e < -1e-12 * q.norm().max(1.0)) {
        return bad("Q must be positive semidefinite");
    }
    Ok(())
}

/// Stabilising solution of the CARE with `G = B R⁻¹ Bᵀ`.
pub fn solve_care(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<CareSolution> {
    check(a, b, q, r)?;
    let n = a.nrows();
    let r_inv = r.clone().try_inverse().ok_or(Error::Numerical("R is singular"))?;
    let g = b * &r_inv * b.transpose();
    // Hamiltonian H = [[A, −G], [−Q, −Aᵀ]].
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    let mut z = h;
    let mut converged = false;
    for _ in 0..100 {
        let det = z.clone().lu().determinant();
        if !det.is_finite() || det == 0.0 {
            return Err(Error::NoStabilizingSolution {
                reason: "the Hamiltonian has eigenvalues on the imaginary axis (unstabilisable or undetectable mode)"
                    .into(),
            });
        }
        let c = det.abs().powf(-1.0 / (2 * n) as f64);
        let zi = z.clone().try_inverse().ok_or_else(|| Error::NoStabilizingSolution {
            reason: "the Hamiltonian has eigenvalues on the imaginary axis".into(),
        })?;
        let next = (&z * c + zi / c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < 1e-13 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(Error::NoStabilizingSolution { reason: "sign-function iteration did not converge".into() });
    }
    // (W + I) [I; X] = 0: [W12; W22 + I] X = −[W11 + I; W21], solved in the least-squares sense.
    let w = z;
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w.view((n, 0), (n, n))));
    // Householder QR rather than nalgebra's SVD: on ill-conditioned stacks (cond ~ 1e6) the SVD solve lost
    // three digits of X here, enough to leave A − BK unstable, where QR keeps the accuracy of LAPACK's lstsq.
    let qr = lhs.qr();
    let mut x =
        qr.r().solve_upper_triangular(&(qr.q().transpose() * &rhs)).ok_or_else(|| Error::NoStabilizingSolution {
            reason:
                "the stable invariant subspace is not a graph [I; X]: (A, B) not stabilisable or (Q, A) not detectable"
                    .into(),
        })?;
    x = (&x + x.transpose()) * 0.5;
    // Newton–Kleinman polish from the (stabilising) sign-function solution, in defect-correction form: each
    // step solves `FᵀΔ + ΔF = −Res(X)` with `F = A − GX` for a small correction, which keeps the accuracy
    // that forming `Q + KᵀRK` afresh loses when ‖X‖ is large. The best iterate is kept.
    let mut res = residual(a, &g, q, &x);
    for _ in 0..8 {
        if res < 1e-14 {
            break;
        }
        let f = a - &g * &x;
        let defect = a.transpose() * &x + &x * a - &x * &g * &x + q;
        let Ok(delta) = lyapunov(&f, &defect) else { break };
        let next = &x + delta;
        let next = (&next + next.transpose()) * 0.5;
        let nres = residual(a, &g, q, &next);
        if nres.is_nan() || nres >= res {
            break;
        }
        x = next;
        res = nres;
    }
    let k = &r_inv * b.transpose() * &x;
    let acl = a - b * &k;
    let eig = crate::analysis::numeric::eigenvalues(&acl)?;
    if let Some(&(re, im)) = eig.iter().find(|(re, _)| *re >= 0.0) {
        return Err(Error::NoStabilizingSolution {
            reason: format!(
                "A − BK keeps the eigenvalue {re:.4} {im:+.4}j: (A, B) not stabilisable or (Q, A) not detectable"
            ),
        });
    }
    if res > 1e-8 {
        return Err(Error::NoStabilizingSolution { reason: format!("relative residual {res:.2e} too large") });
    }
    Ok(CareSolution { x, k, residual: res, closed_loop: eig })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    /// CAREX example 1 (Benner, Laub & Mehrmann 1995): the double integrator, X = [[2, 1], [1, 2]].
    #[test]
    fn carex_double_integrator() {
        let s =
            solve_care(&m(2, 2, &[0., 1., 0., 0.]), &m(2, 1, &[0., 1.]), &m(2, 2, &[1., 0., 0., 2.]), &m(1, 1, &[1.]))
                .unwrap();
        assert!((s.x.clone() - m(2, 2, &[2., 1., 1., 2.])).norm() < 1e-12, "{}", s.x);
        assert!(s.residual < 1e-14);
    }

    /// Scalar CARE: x = (a r + sqrt(a² r² + b² q r)) / b².
    #[test]
    fn scalar_closed_form() {
        for &(a, b, q, r) in &[(1.0, 1.0, 1.0, 1.0), (-2.0, 3.0, 5.0, 0.1), (10.0, 1e3, 1.0, 1e-2)] {
            let s = solve_care(&m(1, 1, &[a]), &m(1, 1, &[b]), &m(1, 1, &[q]), &m(1, 1, &[r])).unwrap();
            let exact = (a * r + (a * a * r * r + b * b * q * r).sqrt()) / (b * b);
            assert!((s.x[(0, 0)] - exact).abs() < 1e-12 * exact.abs().max(1e-12), "{} vs {exact}", s.x[(0, 0)]);
        }
    }

    #[test]
    fn refuses_an_unstabilisable_pair() {
        // The unstable mode x2 is not reachable from u.
        let e =
            solve_care(&m(2, 2, &[-1., 0., 0., 2.]), &m(2, 1, &[1., 0.]), &DMatrix::identity(2, 2), &m(1, 1, &[1.]));
        assert!(matches!(e, Err(Error::NoStabilizingSolution { .. })), "{e:?}");
    }

    #[test]
    fn refuses_an_undetectable_unstable_mode() {
        // Q does not see the unstable mode x2 and nothing in it moves x2 by the cost, so X is not stabilising.
        let e =
            solve_care(&m(2, 2, &[-1., 0., 0., 0.]), &m(2, 1, &[1., 1.]), &m(2, 2, &[1., 0., 0., 0.]), &m(1, 1, &[1.]));
        assert!(matches!(e, Err(Error::NoStabilizingSolution { .. })), "{e:?}");
    }

    #[test]
    fn refuses_bad_weights() {
        let a = m(1, 1, &[1.0]);
        let b = m(1, 1, &[1.0]);
        assert!(solve_care(&a, &b, &m(1, 1, &[-1.0]), &m(1, 1, &[1.0])).is_err());
        assert!(solve_care(&a, &b, &m(1, 1, &[1.0]), &m(1, 1, &[0.0])).is_err());
        assert!(solve_care(&a, &b, &m(1, 1, &[f64::NAN]), &m(1, 1, &[1.0])).is_err());
    }
}
