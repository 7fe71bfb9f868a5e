//! The numerical helpers every analysis shares: eigenvalues and poles, their one ordering, Floquet
//! exponents, central-difference Jacobians, and the conversions of static matrices.

use crate::error::{Error, Result};
use nalgebra::{DMatrix, Matrix4, SMatrix, Schur};
use serde::{Deserialize, Serialize};

/// One eigenvalue with its damping ratio and natural frequency.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pole {
    /// Real part (1/s).
    pub re: f64,
    /// Imaginary part (rad/s).
    pub im: f64,
    /// `−re/|λ|`.
    pub damping: f64,
    /// `|λ|` (rad/s).
    pub wn: f64,
}

impl Pole {
    /// From a complex eigenvalue.
    pub fn new(re: f64, im: f64) -> Self {
        let wn = re.hypot(im);
        let damping = if wn > 0.0 { -re / wn } else { 1.0 };
        Pole { re, im, damping, wn }
    }
}

/// Poles of `A`, sorted by real part then imaginary part.
pub fn poles(a: &Matrix4<f64>) -> Result<Vec<Pole>> {
    let mut p: Vec<Pole> = eigenvalues(&dynamic(a))?.into_iter().map(|(re, im)| Pole::new(re, im)).collect();
    sort_poles(&mut p);
    Ok(p)
}

/// Eigenvalues of a square matrix as `(re, im)`, in no particular order: the one eigenvalue routine of the
/// project. nalgebra's `complex_eigenvalues` iterates without bound, and its shifted QR (no exceptional
/// shifts) was caught cycling forever on a random 5 × 5 closed loop; here the iteration is bounded and, if it
/// stalls, retried once on an orthogonally similar matrix (same eigenvalues, different Hessenberg form).
pub fn eigenvalues(m: &DMatrix<f64>) -> Result<Vec<(f64, f64)>> {
    let n = m.nrows();
    if m.ncols() != n || m.iter().any(|v| !v.is_finite()) {
        return Err(Error::Numerical("eigenvalues of a non-square or non-finite matrix"));
    }
    let max_sweeps = 100 * n.max(1);
    let of = |m: DMatrix<f64>| {
        Schur::try_new(m, f64::EPSILON, max_sweeps)
            .map(|s| s.complex_eigenvalues().iter().map(|z| (z.re, z.im)).collect())
    };
    if let Some(e) = of(m.clone()) {
        return Ok(e);
    }
    // Householder reflector P = I − 2vvᵀ/vᵀv (P = Pᵀ = P⁻¹) with a fixed, generic v.
    let v = DMatrix::from_fn(n, 1, |i, _| 1.0 + (i as f64 + 1.0).sqrt());
    let p = DMatrix::<f64>::identity(n, n) - &v * v.transpose() * (2.0 / v.norm_squared());
    of(&p * m * &p).ok_or(Error::Numerical("the eigenvalue (Schur) iteration did not converge"))
}

/// Central-difference Jacobian of `f` at `x`, column `j` with the step `step(j, x[j])`: the one such
/// helper of the beat map and of the closed-loop Floquet analysis, whatever their dimension.
pub fn central_jacobian(
    f: impl Fn(&[f64]) -> crate::Result<Vec<f64>>,
    x: &[f64],
    step: impl Fn(usize, f64) -> f64,
) -> crate::Result<nalgebra::DMatrix<f64>> {
    let mut jac = nalgebra::DMatrix::<f64>::zeros(0, x.len());
    for j in 0..x.len() {
        let d = step(j, x[j]);
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += d;
        xm[j] -= d;
        let (fp, fm) = (f(&xp)?, f(&xm)?);
        if j == 0 {
            jac = nalgebra::DMatrix::zeros(fp.len(), x.len());
        }
        for i in 0..fp.len() {
            jac[(i, j)] = (fp[i] - fm[i]) / (2.0 * d);
        }
    }
    Ok(jac)
}

/// The one multiplier ordering: largest modulus first, then by imaginary part, descending.
pub fn sort_multipliers(m: &mut [(f64, f64)]) {
    m.sort_by(|a, b| b.0.hypot(b.1).total_cmp(&a.0.hypot(a.1)).then(b.1.total_cmp(&a.1)));
}

/// Floquet exponents `ln μ / T` (1/s) of multipliers `μ = (re, im)` of a map of period `period`, sorted
/// as poles. A multiplier on the negative real axis gets the imaginary part `π/T` (the exponent is defined
/// modulo `2πj/T`).
pub fn exponents_of(multipliers: &[(f64, f64)], period: f64) -> Vec<Pole> {
    let mut p: Vec<Pole> =
        multipliers.iter().map(|&(re, im)| Pole::new(re.hypot(im).ln() / period, im.atan2(re) / period)).collect();
    sort_poles(&mut p);
    p
}

/// The one pole ordering: by real part, then imaginary part.
pub fn sort_poles(p: &mut [Pole]) {
    p.sort_by(|x, y| x.re.total_cmp(&y.re).then(x.im.total_cmp(&y.im)));
}

/// A static matrix as the dynamic one the eigenvalue and Riccati solvers take.
pub fn dynamic<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

/// A matrix's rows as nested arrays (the shape of every matrix in JSON and of the thesis's printed ones).
pub fn rows<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> [[f64; C]; R] {
    std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
}

/// Serialises a nalgebra matrix as row-major nested arrays (the JSON shape every matrix here has).
pub fn serialize_rows<S, const R: usize, const C: usize>(
    m: &SMatrix<f64, R, C>,
    s: S,
) -> std::result::Result<S::Ok, S::Error>
where
    S: serde::Serializer,
{
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(R))?;
    for row in rows(m) {
        seq.serialize_element(&row[..])?;
    }
    seq.end()
}
