//! Models 1 and 2 in momentum coordinates: the system's linear momentum `P` (earth axes `x_e`, `z_e`) and
//! its angular momentum `H` about the system's centre of mass (body plus both wings), beside the pitch
//! angle `θ`.
//!
//! In these coordinates the wings' inertia is an internal force: `Ṗ = R(θ)ᵀ F + M_t g` and
//! `Ḣ = M − r_G × F` carry only the external loads (aerodynamic force `F` and moment `M` about the body's
//! C.G. in body axes, gravity through the system's centre of mass `r_G`), with no coefficient that grows
//! with the flapping frequency. The body velocities follow algebraically from `(P, θ, H)` and the wing's
//! prescribed motion at that instant:
//!
//! - `q = (H − h₀ + 2M_w (m13 ṙx + m23 ṙz)/M_t) / m_eff`, with `m_eff = m33 − (m13² + m23²)/M_t`, `h₀` the
//!   angular momentum of the wings' motion relative to the body about its C.G. and `ṙ` the wing C.G.'s
//!   velocity relative to the body (`m13`, `m23`, `m33` are Model 2's mass-matrix entries, eq. 2.29);
//! - `[u, w] = (R(θ) P − [m13, m23] q − 2M_w ṙ) / M_t`.
//!
//! So `q = H / m_eff + q_kin(t)`: the recoil rate `q_kin` is set by the wing's motion alone. Model 1 is the
//! limit of massless wings: `m13 = m23 = q_kin = 0`, `m_eff = I_y`, `M_t = M_b`.

use crate::model::aero::Loads;
use crate::model::dynamics::{Model, Plant, State};
use crate::model::frames::WingFrame;
use crate::model::kinematics::{wing_angles_at, Phase, WingAngles};
use crate::model::params::Controls;

/// What the momentum equations take from the wing's motion at one instant, for given stroke controls.
#[derive(Debug, Clone, Copy)]
pub struct MomentumInstant {
    /// The stroke's angles and frames (for the aerodynamic loads).
    pub(crate) angles: WingAngles,
    pub(crate) frame: WingFrame,
    /// `m13`, `m23` of the mass matrix (two wings).
    pub m13: f64,
    /// See `m13`.
    pub m23: f64,
    /// `1 / m_eff`: the pitch rate per unit of angular momentum (1/(kg m²)).
    pub inverse_inertia: f64,
    /// The recoil rate `q_kin` (rad/s): the pitch rate at zero angular momentum.
    pub recoil_rate: f64,
    /// `2 M_w ṙ` (x and z), the wings' linear momentum relative to the body (kg m/s).
    pub relative_momentum: [f64; 2],
}

/// Earth → body rotation in the pitch plane, `p_b = R(θ) P`: `[[cos θ, −sin θ], [sin θ, cos θ]]` applied to
/// `v` (so gravity `(0, g)` in earth axes reads `(−g sin θ, g cos θ)` in body axes, as eq. 2.6).
#[inline]
pub fn to_body(theta: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// Body → earth, `R(θ)ᵀ`.
#[inline]
pub fn to_earth(theta: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * v[0] + s * v[1], -s * v[0] + c * v[1]]
}

impl Plant {
    /// The mass that moves with the body: body plus both wings for Model 2, the body alone for Model 1
    /// (whose wings are massless).
    pub fn moving_mass(&self) -> f64 {
        let v = &self.params().vehicle;
        match self.model() {
            Model::M1 => v.body_mass,
            Model::M2 => v.body_mass + 2.0 * v.wing_mass,
        }
    }

    /// The wing's motion at phase `p` with stroke controls `c`, as the momentum equations use it.
    pub fn momentum_instant(&self, p: &Phase, c: &Controls) -> MomentumInstant {
        let v = &self.params().vehicle;
        let angles = wing_angles_at(&self.params().stroke, c, p);
        let frame = self.frame(&angles);
        if self.model() == Model::M1 {
            return MomentumInstant {
                angles,
                frame,
                m13: 0.0,
                m23: 0.0,
                inverse_inertia: 1.0 / v.body_inertia_y,
                recoil_rate: 0.0,
                relative_momentum: [0.0; 2],
            };
        }
        let mw2 = 2.0 * v.wing_mass;
        let mt = self.moving_mass();
        let wm = self.wing_motion(0.0, &angles, &frame);
        let (m13, m23, m33) = self.mass_terms(&frame);
        // The wings' angular momentum about the body C.G. from their motion relative to the body.
        let omega_rel = frame.ez * angles.phi_dot + frame.ey1 * angles.alpha_dot;
        let h0 = mw2 * wm.r.cross(&wm.r_dot_rel).y + 2.0 * self.wing_inertia_times(&frame, &omega_rel).y;
        let rel = [mw2 * wm.r_dot_rel.x, mw2 * wm.r_dot_rel.z];
        let m_eff = m33 - (m13 * m13 + m23 * m23) / mt;
        MomentumInstant {
            angles,
            frame,
            m13,
            m23,
            inverse_inertia: 1.0 / m_eff,
            recoil_rate: (-h0 + (m13 * rel[0] + m23 * rel[1]) / mt) / m_eff,
            relative_momentum: rel,
        }
    }

    /// The body state at an instant from the momenta: `P` in earth axes, `θ`, `H` about the system's
    /// centre of mass.
    pub fn state_from_momentum(&self, k: &MomentumInstant, p: [f64; 2], theta: f64, h: f64) -> State {
        let mt = self.moving_mass();
        let q = h * k.inverse_inertia + k.recoil_rate;
        let pb = to_body(theta, p);
        [(pb[0] - k.m13 * q - k.relative_momentum[0]) / mt, (pb[1] - k.m23 * q - k.relative_momentum[1]) / mt, theta, q]
    }

    /// `(Ṗ, Ḣ)` in state `x` at the instant `k`: the external loads only. Also returns the aerodynamic
    /// loads (body axes).
    pub fn momentum_rates(&self, k: &MomentumInstant, x: &State) -> ([f64; 2], f64, Loads) {
        let v = &self.params().vehicle;
        let mt = self.moving_mass();
        let l = self.loads_at(x, &k.angles, &k.frame);
        let f = to_earth(x[2], [l.fx, l.fz]);
        let p_dot = [f[0], f[1] + mt * v.gravity];
        // Gravity acts at the system's centre of mass; the aerodynamic force at the body's C.G. has the arm
        // −r_G = −(2M_w/M_t) r about it, and (r_G × F)_y = (m13 X + m23 Z)/M_t.
        let h_dot = l.my - (k.m13 * l.fx + k.m23 * l.fz) / mt;
        (p_dot, h_dot, l)
    }
}

#[cfg(test)]
mod tests {
    use crate::model::dynamics::{Model, Plant};
    use crate::model::kinematics::Phase;
    use crate::model::params::Params;

    fn plant() -> Plant {
        Plant::new(Params::default(), Model::M2).unwrap()
    }

    /// The inverse map agrees with the momentum the plant computes from a state (`Plant::momentum`).
    #[test]
    fn state_from_momentum_inverts_the_momentum() {
        let p = plant();
        let c = p.params().stroke.controls();
        for (i, x) in [[0.1, -0.2, 1.4, 0.7], [-0.3, 0.05, 1.9, -2.0], [0.0, 0.0, 1.56, 0.0]].iter().enumerate() {
            let t = p.period() * (0.13 + 0.29 * i as f64);
            let (pe, h) = p.momentum(t, x, &c);
            let k = p.momentum_instant(&Phase::at(&p.params().stroke, t), &c);
            let back = p.state_from_momentum(&k, pe, x[2], h);
            for j in 0..4 {
                assert!((back[j] - x[j]).abs() < 1e-12, "{x:?} -> {back:?}");
            }
        }
    }

    /// Along Model 2's field the momenta change at the rates of the external loads alone: the central
    /// difference of `P`, `H` along the flow matches `momentum_rates` (to the difference's `O(h²)`).
    #[test]
    fn momentum_rates_are_the_derivative_along_model_2() {
        let p = plant();
        let c = p.params().stroke.controls();
        let x = [0.05, -0.1, 1.6, 0.4];
        for i in 0..7 {
            let t = p.period() * i as f64 / 7.0;
            let f = p.rhs(t, &x, &c);
            let h = 1e-6 * p.period();
            let at = |s: f64| p.momentum(t + s, &std::array::from_fn(|j| x[j] + s * f[j]), &c);
            let ((pp, hp), (pm, hm)) = (at(h), at(-h));
            let k = p.momentum_instant(&Phase::at(&p.params().stroke, t), &c);
            let (p_dot, h_dot, _) = p.momentum_rates(&k, &x);
            let scale = p.moving_mass() * p.params().vehicle.gravity;
            for j in 0..2 {
                let d = (pp[j] - pm[j]) / (2.0 * h);
                assert!((d - p_dot[j]).abs() < 1e-6 * scale, "P{j} at {t}: {d} vs {}", p_dot[j]);
            }
            let d = (hp - hm) / (2.0 * h);
            assert!((d - h_dot).abs() < 1e-6 * scale * 0.05, "H at {t}: {d} vs {h_dot}");
        }
    }
}
