//! First-order averaging in momentum coordinates ([`crate::model::momentum`]).
//!
//! The slow state is `Z = (P, ϑ, H)`: the momenta and the beat-mean pitch `ϑ`. At frozen `Z` the body's
//! motion over a beat follows algebraically: `q(t) = H/m_eff(t) + q_kin(t)`, the pitch
//! `θ(t) = ϑ + ψ(t)` with `ψ` the zero-mean antiderivative of `q − mean q` (the recoil angle, `O(1)` with
//! heavy wings), and `[u, w](t)` from `P` rotated by `θ(t)`. First-order averaging takes the beat mean of
//! `Ż = (R(θ)ᵀF + M_t g, q, M − r_G × F)` at frozen `Z`.
//!
//! The averaged field is handed to every consumer in the coordinates they already use: `y`, the beat mean
//! of `[u, w, θ, q]` over that frozen motion, so `ẏ = (∂y/∂Z) Ż̄`. The map `Z ↦ y` is affine in `(P, H)`
//! at given `ϑ`, so `Z` follows from `y` by one 2×2 solve; `ẏ_θ = y_q` holds exactly; and `y` is what the
//! exact periodic orbit's hover fixes (beat-mean `u = w = 0`, `θ = 90°`). The map depends on the stroke
//! controls (the wing's motion sets `q_kin` and the recoil), so the controls are taken as parameters, as
//! averaging takes them: a step of the controls moves `y` at once in the periodic model, not here.

use crate::model::dynamics::{Plant, State};
use crate::model::kinematics::Phase;
use crate::model::momentum::MomentumInstant;
use crate::model::params::Controls;

/// The body's motion over one beat at frozen momenta, on the quadrature nodes.
pub(crate) struct FrozenBeat {
    /// The body state at each node.
    pub(crate) states: Vec<State>,
    instants: Vec<MomentumInstant>,
    /// `∂θ_j/∂H`: the recoil's dependence on the angular momentum.
    psi_h: Vec<f64>,
    /// Mean of `1/m_eff` (`∂ȳ_q/∂H`).
    mean_inverse_inertia: f64,
    /// The momenta: `P` (earth axes), `H`.
    p: [f64; 2],
    /// `(sin θ_j, cos θ_j)` at each node, and `Σ_j R(θ_j)`: the field needs both again.
    sin_cos: Vec<(f64, f64)>,
    rotation_sum: [[f64; 2]; 2],
}

/// `Σ_l k[(j − l) mod n] h_l` for `h = a` and `h = b`: the zero-mean antiderivatives of `a` and `b` on the
/// nodes, with `k` the column means of the spectral antiderivative (`averaging::antiderivative_means`). The
/// circular index runs over contiguous slices (the kernel doubled, the integrands reversed), with four
/// partial sums, so the `O(n²)` loop has no modulo and no serial dependency.
fn zero_mean_antiderivatives(kernel: &[f64], a: &[f64], b: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let n = a.len();
    let doubled: Vec<f64> = kernel.iter().chain(kernel).copied().collect();
    let (ra, rb): (Vec<f64>, Vec<f64>) = (a.iter().rev().copied().collect(), b.iter().rev().copied().collect());
    let (mut oa, mut ob) = (vec![0.0; n], vec![0.0; n]);
    for j in 0..n {
        // With l = n − 1 − m, k[(j − l) mod n] = doubled[j + 1 + m].
        let k = &doubled[j + 1..j + 1 + n];
        let (mut sa, mut sb) = ([0.0; 4], [0.0; 4]);
        for ((kc, ac), bc) in k.chunks_exact(4).zip(ra.chunks_exact(4)).zip(rb.chunks_exact(4)) {
            for i in 0..4 {
                sa[i] += kc[i] * ac[i];
                sb[i] += kc[i] * bc[i];
            }
        }
        // The nodes are even in number, not always a multiple of four.
        for m in n - n % 4..n {
            sa[0] += k[m] * ra[m];
            sb[0] += k[m] * rb[m];
        }
        oa[j] = (sa[0] + sa[1]) + (sa[2] + sa[3]);
        ob[j] = (sb[0] + sb[1]) + (sb[2] + sb[3]);
    }
    (oa, ob)
}

fn mean(v: impl Iterator<Item = f64>, n: usize) -> f64 {
    v.sum::<f64>() / n as f64
}

impl FrozenBeat {
    /// The frozen motion whose beat-mean body state is `y`, with controls `c`.
    pub(crate) fn with_mean(plant: &Plant, phases: &[Phase], kernel: &[f64], y: &State, c: &Controls) -> Self {
        let n = phases.len();
        let instants: Vec<MomentumInstant> = phases.iter().map(|p| plant.momentum_instant(p, c)).collect();
        let inv: Vec<f64> = instants.iter().map(|k| k.inverse_inertia).collect();
        let kin: Vec<f64> = instants.iter().map(|k| k.recoil_rate).collect();
        let mean_inverse_inertia = mean(inv.iter().copied(), n);
        // ȳ_q = H mean(1/m_eff) + mean(q_kin).
        let h = (y[3] - mean(kin.iter().copied(), n)) / mean_inverse_inertia;
        let (psi_h, psi_0) = zero_mean_antiderivatives(kernel, &inv, &kin);
        let thetas: Vec<f64> = (0..n).map(|j| y[2] + h * psi_h[j] + psi_0[j]).collect();
        // ȳ_uw M_t = mean(R(θ_j)) P − mean([m13, m23] q + 2 M_w ṙ): solve for P.
        let mt = plant.moving_mass();
        let sin_cos: Vec<(f64, f64)> = thetas.iter().map(|th| th.sin_cos()).collect();
        let (mut r, mut kin_mean) = ([[0.0; 2]; 2], [0.0; 2]);
        for (k, &(s, co)) in instants.iter().zip(&sin_cos) {
            let q = h * k.inverse_inertia + k.recoil_rate;
            r[0][0] += co;
            r[0][1] -= s;
            r[1][0] += s;
            r[1][1] += co;
            kin_mean[0] += k.m13 * q + k.relative_momentum[0];
            kin_mean[1] += k.m23 * q + k.relative_momentum[1];
        }
        let rhs = [mt * y[0] + kin_mean[0] / n as f64, mt * y[1] + kin_mean[1] / n as f64];
        let rotation_sum = r;
        let r = r.map(|row| row.map(|v| v / n as f64));
        let det = r[0][0] * r[1][1] - r[0][1] * r[1][0];
        let p = [(r[1][1] * rhs[0] - r[0][1] * rhs[1]) / det, (r[0][0] * rhs[1] - r[1][0] * rhs[0]) / det];
        let states = instants.iter().zip(&thetas).map(|(k, &th)| plant.state_from_momentum(k, p, th, h)).collect();
        FrozenBeat { states, instants, psi_h, mean_inverse_inertia, p, sin_cos, rotation_sum }
    }

    /// `ẏ`: the beat mean of the momenta's rates mapped to the beat-mean body state.
    pub(crate) fn field(&self, plant: &Plant) -> State {
        let n = self.states.len() as f64;
        let mt = plant.moving_mass();
        let (mut p_dot, mut h_dot, mut q_mean) = ([0.0; 2], 0.0, 0.0);
        // ∂ȳ_uw/∂ϑ = mean R'(θ_j) P / M_t and ∂ȳ_uw/∂H = (mean R'(θ_j) ψ_H,j P − mean [m13, m23]/m_eff) / M_t.
        let (mut d_theta, mut d_h) = ([0.0; 2], [0.0; 2]);
        let r = self.rotation_sum;
        for (((k, x), psi_h), &(s, c)) in self.instants.iter().zip(&self.states).zip(&self.psi_h).zip(&self.sin_cos) {
            let (pd, hd, _) = plant.momentum_rates(k, x);
            p_dot[0] += pd[0];
            p_dot[1] += pd[1];
            h_dot += hd;
            q_mean += x[3];
            // R'(θ) P = [[−s, −c], [c, −s]] P.
            let rp = [-s * self.p[0] - c * self.p[1], c * self.p[0] - s * self.p[1]];
            for i in 0..2 {
                d_theta[i] += rp[i];
                d_h[i] += rp[i] * psi_h;
            }
            d_h[0] -= k.m13 * k.inverse_inertia;
            d_h[1] -= k.m23 * k.inverse_inertia;
        }
        let (p_dot, h_dot, q_mean) = (p_dot.map(|v| v / n), h_dot / n, q_mean / n);
        let uw: [f64; 2] = std::array::from_fn(|i| {
            ((r[i][0] * p_dot[0] + r[i][1] * p_dot[1]) + d_theta[i] * q_mean + d_h[i] * h_dot) / (n * mt)
        });
        [uw[0], uw[1], q_mean, self.mean_inverse_inertia * h_dot]
    }

    /// The body state at the first node (`t = 0`).
    pub(crate) fn start(&self) -> State {
        self.states[0]
    }
}

#[cfg(test)]
mod tests {
    use super::zero_mean_antiderivatives;

    /// The sliced sums equal the circular convolution written out, for node counts with and without a
    /// remainder of four.
    #[test]
    fn the_sliced_convolution_is_the_circular_one() {
        for n in [8usize, 10, 30, 256] {
            let k: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
            let a: Vec<f64> = (0..n).map(|i| 1.0 + (i as f64 * 0.3).cos()).collect();
            let b: Vec<f64> = (0..n).map(|i| (i * i) as f64 * 1e-3).collect();
            let (oa, ob) = zero_mean_antiderivatives(&k, &a, &b);
            for j in 0..n {
                let da: f64 = (0..n).map(|l| k[(j + n - l) % n] * a[l]).sum();
                let db: f64 = (0..n).map(|l| k[(j + n - l) % n] * b[l]).sum();
                assert!((oa[j] - da).abs() < 1e-12 && (ob[j] - db).abs() < 1e-12, "n {n}, j {j}");
            }
        }
    }
}
