//! Linearisation of the averaged model about a trim (eqs. 4.1–4.8, 4.15), its poles (Tables 4.2, 4.4)
//! and its singular values at DC (eqs. 4.9–4.14).

use crate::averaging::Averaged;
use crate::dynamics::{State, STATE_NAMES, STATE_UNITS};
use crate::error::{Error, Result};
use crate::params::{Controls, CONTROL_NAMES};
use crate::trim::Trim;
use nalgebra::{DMatrix, Matrix3, Matrix4, SMatrix, Schur};
use serde::{Deserialize, Serialize};

/// A continuous-time linear model `ẋ = A x + B u`, `y = C x + D u`, in deviations from its operating
/// point, SI units and radians.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StateSpace {
    /// `A` (4×4); serialised row by row, as every matrix here.
    #[serde(serialize_with = "serialize_rows")]
    pub a: Matrix4<f64>,
    /// `B` (4×3).
    #[serde(serialize_with = "serialize_rows")]
    pub b: SMatrix<f64, 4, 3>,
    /// `C` (3×4): outputs `u, w, θ`.
    #[serde(serialize_with = "serialize_rows")]
    pub c: SMatrix<f64, 3, 4>,
    /// `D` (3×3), zero.
    #[serde(serialize_with = "serialize_rows")]
    pub d: Matrix3<f64>,
    /// State names.
    pub states: [&'static str; 4],
    /// State units.
    pub state_units: [&'static str; 4],
    /// Input names.
    pub inputs: [&'static str; 3],
    /// Output names.
    pub outputs: [&'static str; 3],
    /// The trim this model is linearised about.
    pub operating_point: Trim,
}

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

/// Step for central differences in states and controls.
const STEP: f64 = 1e-5;

/// Linearises the averaged field about a trim by central differences.
pub fn linearize(avg: &Averaged, trim: &Trim) -> StateSpace {
    let x0 = trim.state;
    let c0 = trim.controls;
    // Central differences (the one helper), steps relative to the state and absolute in the controls.
    let state = |x: &[f64]| Ok(avg.rhs(&std::array::from_fn(|i| x[i]), &c0).to_vec());
    let control = |c: &[f64]| Ok(avg.rhs(&x0, &std::array::from_fn(|i| c[i])).to_vec());
    let ja = central_jacobian(state, &x0, |_, v| STEP * (1.0 + v.abs())).expect("the averaged field is total");
    let jb = central_jacobian(control, &c0, |_, _| STEP).expect("the averaged field is total");
    // θ̇ = q exactly.
    let a = Matrix4::from_fn(|i, m| if i == 2 { f64::from(m == 3) } else { ja[(i, m)] });
    let b = SMatrix::<f64, 4, 3>::from_fn(|i, m| if i == 2 { 0.0 } else { jb[(i, m)] });
    StateSpace {
        a,
        b,
        c: SMatrix::<f64, 3, 4>::identity(),
        d: Matrix3::zeros(),
        states: STATE_NAMES,
        state_units: STATE_UNITS,
        inputs: CONTROL_NAMES,
        outputs: ["u", "w", "theta"],
        operating_point: *trim,
    }
}

/// Names of the six stroke parameters of eq. 4.6, in the column order of eq. 4.7.
pub const STROKE_PARAMETER_NAMES: [&str; 6] = ["omega", "beta", "phi_m", "phi_0", "alpha_m", "alpha_0"];

/// Control-derivative Jacobian of the averaged aerodynamic loads `[X, Z, M]` (N, N, N m) with respect to
/// the six stroke parameters `[ω (rad/s), β, φ_m, φ₀, α_m, α₀ (rad)]` at the trim (eq. 4.7).
pub fn stroke_jacobian(avg: &Averaged, trim: &Trim) -> Result<SMatrix<f64, 3, 6>> {
    let base = *avg.plant().params();
    let loads_at = |m: usize, d: f64| -> Result<[f64; 3]> {
        let mut p = base;
        let mut c: Controls = trim.controls;
        let s = &mut p.stroke;
        match m {
            0 => s.frequency_hz += d / std::f64::consts::TAU,
            1 => s.stroke_plane += d,
            2 => s.flap_amplitude += d,
            3 => c[0] += d,
            4 => c[1] += d,
            _ => c[2] += d,
        }
        let plant = crate::dynamics::Plant::new(p, avg.plant().model())?;
        let l = Averaged::new(plant, crate::averaging::Order::First, avg.nodes())?.loads(&trim.state, &c);
        Ok([l.fx, l.fz, l.my])
    };
    let mut out = SMatrix::<f64, 3, 6>::zeros();
    for m in 0..6 {
        let h = if m == 0 { 1e-4 * base.stroke.omega() } else { STEP };
        // At the edge of β's range (±90°, the hover value) use a one-sided second-order stencil inward.
        let edge = m == 1 && base.stroke.stroke_plane.abs() + h > std::f64::consts::FRAC_PI_2;
        let d: [f64; 3] = if edge {
            let dir = -base.stroke.stroke_plane.signum();
            let (f0, f1, f2) = (loads_at(m, 0.0)?, loads_at(m, dir * h)?, loads_at(m, 2.0 * dir * h)?);
            std::array::from_fn(|i| dir * (-3.0 * f0[i] + 4.0 * f1[i] - f2[i]) / (2.0 * h))
        } else {
            let (fp, fm) = (loads_at(m, h)?, loads_at(m, -h)?);
            std::array::from_fn(|i| (fp[i] - fm[i]) / (2.0 * h))
        };
        out.set_column(m, &d.into());
    }
    Ok(out)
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

/// Singular value decomposition of the DC gain `G(0) = −C A⁻¹ B + D`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DcSvd {
    /// `G(0)` (3×3); serialised row by row.
    #[serde(serialize_with = "serialize_rows")]
    pub gain: Matrix3<f64>,
    /// Output directions (columns, in the order of `sigma`).
    #[serde(serialize_with = "serialize_rows")]
    pub u: Matrix3<f64>,
    /// Singular values, descending.
    pub sigma: [f64; 3],
    /// Input directions (columns, in the order of `sigma`).
    #[serde(serialize_with = "serialize_rows")]
    pub v: Matrix3<f64>,
}

/// SVD of the DC gain (eq. 4.9). Fails if `A` is singular.
pub fn dc_svd(ss: &StateSpace) -> Result<DcSvd> {
    let a_inv = ss.a.try_inverse().ok_or(Error::Numerical("A is singular: no DC gain"))?;
    let g: Matrix3<f64> = -(ss.c * a_inv * ss.b);
    let svd = g.svd(true, true);
    let (u, vt) = (svd.u.ok_or(Error::Numerical("SVD failed"))?, svd.v_t.ok_or(Error::Numerical("SVD failed"))?);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
    let v = vt.transpose();
    Ok(DcSvd {
        gain: g,
        u: Matrix3::from_fn(|i, j| u[(i, idx[j])]),
        sigma: std::array::from_fn(|j| svd.singular_values[idx[j]]),
        v: Matrix3::from_fn(|i, j| v[(i, idx[j])]),
    })
}

impl StateSpace {
    /// Poles of `A`.
    pub fn poles(&self) -> Result<Vec<Pole>> {
        poles(&self.a)
    }

    /// `A x + B u` for deviations `x`, `u`.
    pub fn rhs(&self, x: &State, u: &Controls) -> State {
        std::array::from_fn(|i| {
            (0..4).map(|j| self.a[(i, j)] * x[j]).sum::<f64>() + (0..3).map(|j| self.b[(i, j)] * u[j]).sum::<f64>()
        })
    }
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
