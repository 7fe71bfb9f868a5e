//! A discrete-time LQ servo on the beat-to-beat map (beyond the thesis): the state is sampled once per
//! wing beat at a fixed phase (mid-downstroke), the stroke controls are updated once per beat and held
//! over it, so the wing-beat ripple never enters the loop.
//!
//! Plant: `δx_{k+1} = Φ δx_k + Γ δu_k` ([`crate::analysis::beatmap::BeatMap`]), tracked outputs the beat means of
//! `[u, w, θ]`, `δȳ_k = C̄ δx_k + D̄ δu_k`. Integrators of the tracking error, one per output,
//! `z_{k+1} = z_k + T (r − δȳ_k)`, give the augmented system
//!
//! ```text
//! X_{k+1} = [Φ 0; −T C̄ I] X_k + [Γ; −T D̄] δu_k,   X = [δx; z],   δu_k = −K X_k,
//! ```
//!
//! and `K` minimises `Σ (X_kᵀ Q_d X_k + δu_kᵀ R_d δu_k)` with `Q_d = T Q`, `R_d = T R`: the continuous
//! servo's weights ([`super::Weights`]) applied to the sampled cost, so one set of weights means the
//! same trade-off in both designs.

use super::dare::solve_dare;
use super::servo::Weights;
use crate::analysis::beatmap::BeatMap;
use crate::analysis::numeric::{exponents_of, sort_multipliers, Pole};
use crate::error::Result;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// A discrete LQ servo on the beat map.
#[derive(Debug, Clone, Serialize)]
pub struct BeatServo {
    /// The weights (continuous-time meaning; scaled by `T` for the sampled cost).
    pub weights: Weights,
    /// The beat map it was designed on.
    pub map: BeatMap,
    /// `K = [K_x, K_z]` (3×7); `δu = −K [δx; z]`. Serialised row by row.
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub k: nalgebra::SMatrix<f64, 3, 7>,
    /// The fourth row, on the flap amplitude, when the map carries it; `δφ_m = −k_amplitude [δx; z]`.
    pub k_amplitude: Option<[f64; 7]>,
    /// Relative residual of the discrete Riccati equation.
    pub riccati_residual: f64,
    /// Eigenvalues of the augmented closed loop (per beat), as `(re, im)`, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    /// The same as exponents `ln μ / T` (1/s), sorted as poles.
    pub exponents: Vec<Pole>,
}

/// The augmented per-beat matrices `(A_d, B_d)` of the module docs; `B_d` has a fourth column when the
/// map carries the flap amplitude.
pub fn augment(map: &BeatMap) -> (DMatrix<f64>, DMatrix<f64>) {
    let t = map.period;
    let mut a = DMatrix::<f64>::identity(7, 7);
    let mut b = DMatrix::<f64>::zeros(7, if map.amplitude.is_some() { 4 } else { 3 });
    if let Some((g, dm)) = &map.amplitude {
        for i in 0..4 {
            b[(i, 3)] = g[i];
        }
        for i in 0..3 {
            b[(4 + i, 3)] = -t * dm[i];
        }
    }
    for i in 0..4 {
        for j in 0..4 {
            a[(i, j)] = map.phi[(i, j)];
        }
        for j in 0..3 {
            b[(i, j)] = map.gamma[(i, j)];
        }
    }
    for i in 0..3 {
        for j in 0..4 {
            a[(4 + i, j)] = -t * map.c_mean[(i, j)];
        }
        a[(4 + i, 4 + i)] = 1.0;
        for j in 0..3 {
            b[(4 + i, j)] = -t * map.d_mean[(i, j)];
        }
    }
    (a, b)
}

/// Designs the beat-synchronous servo on `map` with `w`; a map that carries the flap amplitude gets a
/// fourth input, weighted like `α_m` (`R[1]`).
pub fn design_beat_servo(map: &BeatMap, w: &Weights) -> Result<BeatServo> {
    w.validate()?;
    let (a, b) = augment(map);
    let t = map.period;
    let m = b.ncols();
    let q = DMatrix::from_diagonal(&DVector::from_iterator(7, w.q.iter().map(|v| v * t)));
    let r_of = |i: usize| if i < 3 { w.r[i] } else { w.r[1] };
    let r = DMatrix::from_diagonal(&DVector::from_iterator(m, (0..m).map(|i| r_of(i) * t)));
    let sol = solve_dare(&a, &b, &q, &r)?;
    let k = nalgebra::SMatrix::<f64, 3, 7>::from_fn(|i, j| sol.k[(i, j)]);
    let k_amplitude = (m == 4).then(|| std::array::from_fn(|j| sol.k[(3, j)]));
    let mut multipliers = sol.closed_loop.clone();
    sort_multipliers(&mut multipliers);
    let exponents = exponents_of(&multipliers, t);
    Ok(BeatServo {
        weights: *w,
        map: map.clone(),
        k,
        k_amplitude,
        riccati_residual: sol.residual,
        multipliers,
        exponents,
    })
}

impl BeatServo {
    /// The amplitude correction `δφ_m = −k_amplitude [δx; z]` (zero without the fourth input).
    #[inline]
    pub fn amplitude_control(&self, dx: &[f64; 4], z: &[f64; 3]) -> f64 {
        self.k_amplitude
            .map_or(0.0, |k| -(0..4).map(|j| k[j] * dx[j]).sum::<f64>() - (0..3).map(|j| k[4 + j] * z[j]).sum::<f64>())
    }

    /// The correction `δu = −K_x δx − K_z z`.
    #[inline]
    pub fn control(&self, dx: &[f64; 4], z: &[f64; 3]) -> [f64; 3] {
        super::servo::servo_law(&self.k, dx, z)
    }
}
