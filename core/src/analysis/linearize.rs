//! Linearisation of the averaged model about a trim (eqs. 4.1–4.8, 4.15), its poles (Tables 4.2, 4.4)
//! and its singular values at DC (eqs. 4.9–4.14).

use crate::analysis::averaging::Averaged;
use crate::analysis::numeric::{central_jacobian, poles, serialize_rows, Pole};
use crate::analysis::trim::Trim;
use crate::error::{Error, Result};
use crate::model::dynamics::{State, STATE_NAMES, STATE_UNITS};
use crate::model::params::{Controls, CONTROL_NAMES};
use nalgebra::{Matrix3, Matrix4, SMatrix};
use serde::Serialize;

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
    /// `B_d` (4×2): the state's rates per m/s of a steady wind, `[horizontal, vertical]` (earth axes,
    /// horizontal along `+w` at hover, vertical up), the wind's disturbance input beside `B`.
    #[serde(serialize_with = "serialize_rows")]
    pub b_wind: SMatrix<f64, 4, 2>,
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
        b_wind: wind_columns(avg, &x0, &c0),
        c: SMatrix::<f64, 3, 4>::identity(),
        d: Matrix3::zeros(),
        states: STATE_NAMES,
        state_units: STATE_UNITS,
        inputs: CONTROL_NAMES,
        outputs: ["u", "w", "theta"],
        operating_point: *trim,
    }
}

/// `∂ẋ/∂W` of the averaged field at `(x, c)` for a steady wind `W = [horizontal, vertical]` about the
/// plant's own, by central differences of the same averaged model of the vehicle in a wind perturbed by
/// `STEP` m/s (one-sided where the wind is at the edge of its range).
fn wind_columns(avg: &Averaged, x: &State, c: &Controls) -> SMatrix<f64, 4, 2> {
    let base = *avg.plant().params();
    let at = |axis: usize, d: f64| -> Option<State> {
        let mut p = base;
        let v = &mut p.vehicle;
        match axis {
            0 => v.wind_horizontal += d,
            _ => v.wind_vertical += d,
        }
        avg.with_params(p).ok().map(|a| a.rhs(x, c))
    };
    let mut out = SMatrix::<f64, 4, 2>::zeros();
    for axis in 0..2 {
        let col: State = match (at(axis, STEP), at(axis, -STEP)) {
            (Some(p), Some(m)) => std::array::from_fn(|i| (p[i] - m[i]) / (2.0 * STEP)),
            (Some(p), None) => {
                let f0 = avg.rhs(x, c);
                std::array::from_fn(|i| (p[i] - f0[i]) / STEP)
            }
            (None, Some(m)) => {
                let f0 = avg.rhs(x, c);
                std::array::from_fn(|i| (f0[i] - m[i]) / STEP)
            }
            (None, None) => [f64::NAN; 4],
        };
        // θ̇ = q exactly: the wind does not enter it.
        out.set_column(axis, &nalgebra::Vector4::new(col[0], col[1], 0.0, col[3]));
    }
    out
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
        let plant = crate::model::dynamics::Plant::new(p, avg.plant().model())?;
        let l = Averaged::new(plant, crate::analysis::averaging::Order::First, avg.nodes())?.loads(&trim.state, &c);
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
