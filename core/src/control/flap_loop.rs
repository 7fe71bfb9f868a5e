//! The inner loop of the thesis's hierarchical controller (section 5.4, Fig. 5.32): the drive makes the flap
//! angle track `φ_r = φ₀ − φ_m sin ωt` (eq. 2.24), with `φ₀` from the outer LQ servo.
//!
//! Law, per wing: `τ = τ_ff − k_p e − k_d ė − k₁ ξ₁ − k₂ ξ₂` with `e = φ − φ_r`, the feedforward of the
//! drive's own linear dynamics `τ_ff = I φ̈_r + B φ̇_r + K φ_r` (`I` the wing's flap inertia plus `J`), and the
//! resonant internal model `ξ̇₁ = ξ₂`, `ξ̇₂ = −ω² ξ₁ + e`, i.e. `1/(s² + ω²)` on the error: everything the
//! feedforward misses at the flapping frequency (the aerodynamic hinge moment, the body coupling) is
//! rejected in steady state. With the error dynamics `I ë + B ė + K e = v` the closed loop's characteristic
//! polynomial is `(I s² + (B + k_d) s + K + k_p)(s² + ω²) + k₂ s + k₁`; the gains place all four roots at
//! `−λ` (λ the loop's bandwidth), which gives them in closed form.

use crate::error::{Error, Result};
use crate::model::model3::{Plant3, State3};
use crate::model::params::Controls;
use crate::model::wind::Air;
use serde::Serialize;

/// Model 3 with its inner loop closed: `[u, w, θ, q, φ, φ̇, ξ₁, ξ₂]`.
pub type State8 = [f64; 8];

/// `[k_p, k_d, k₁, k₂]` as `{k_p, k_d, k_1, k_2}`: a reader needs no order.
fn gains_by_name<S: serde::Serializer>(g: &[f64; 4], s: S) -> std::result::Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let mut m = s.serialize_map(Some(4))?;
    for (name, v) in ["k_p", "k_d", "k_1", "k_2"].iter().zip(g) {
        m.serialize_entry(name, v)?;
    }
    m.end()
}

/// The flap-angle tracking loop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FlapLoop {
    /// The closed loop's fourfold root `−λ` (rad/s).
    pub bandwidth: f64,
    /// `[k_p, k_d, k₁, k₂]` (N m/rad, N m s/rad, N m/(rad s²), N m/(rad s)), written out by name.
    #[serde(serialize_with = "gains_by_name")]
    pub gains: [f64; 4],
    /// The flap inertia the design and the feedforward assume, per wing (kg m²).
    pub inertia: f64,
    /// Flapping frequency `ω` (rad/s).
    pub omega: f64,
    /// Flap amplitude of the reference, `φ_m` (rad).
    pub amplitude: f64,
    damping: f64,
    stiffness: f64,
}

impl FlapLoop {
    /// The default inner-loop bandwidth as a multiple of the flapping frequency `ω`.
    pub const DEFAULT_BANDWIDTH_RATIO: f64 = 2.0;

    /// The loop at the default bandwidth, `2ω`.
    pub fn design_default(plant: &Plant3) -> Result<FlapLoop> {
        Self::design(plant, Self::DEFAULT_BANDWIDTH_RATIO * plant.params().stroke.omega())
    }

    /// Places the loop's roots at `−bandwidth` for `plant`'s wing and drive, tracking its stroke's
    /// amplitude and frequency.
    pub fn design(plant: &Plant3, bandwidth: f64) -> Result<FlapLoop> {
        if !(bandwidth.is_finite() && bandwidth > 0.0) {
            return Err(Error::OutOfRange {
                name: "inner_bandwidth",
                value: bandwidth,
                expected: "must be finite and > 0 (rad/s)",
            });
        }
        let p = plant.params();
        let act = plant.actuator();
        let i = crate::model::model3::wing_flap_inertia(p) + act.inertia;
        let w = p.stroke.omega();
        let l = bandwidth;
        let kd = 4.0 * l * i - act.damping;
        let kp = 6.0 * l * l * i - i * w * w - act.stiffness;
        let k2 = 4.0 * l * l * l * i - 4.0 * l * i * w * w;
        let k1 = l.powi(4) * i - (6.0 * l * l * i - i * w * w) * w * w;
        Ok(FlapLoop {
            bandwidth,
            gains: [kp, kd, k1, k2],
            inertia: i,
            omega: w,
            amplitude: p.stroke.flap_amplitude,
            damping: act.damping,
            stiffness: act.stiffness,
        })
    }

    /// `(φ_r, φ̇_r, φ̈_r)` at `t` for the offset `phi0`.
    #[inline]
    pub fn reference(&self, t: f64, phi0: f64) -> [f64; 3] {
        let (s, c) = (self.omega * t).sin_cos();
        let (a, w) = (self.amplitude, self.omega);
        [phi0 - a * s, -a * w * c, a * w * w * s]
    }

    /// The motor torque per wing (N m) in state `x` with internal-model state `xi`.
    #[inline]
    pub fn torque(&self, t: f64, x: &State8, phi0: f64) -> f64 {
        let [r, rd, rdd] = self.reference(t, phi0);
        let (e, ed) = (x[4] - r, x[5] - rd);
        let [kp, kd, k1, k2] = self.gains;
        let ff = self.inertia * rdd + self.damping * rd + self.stiffness * r;
        ff - kp * e - kd * ed - k1 * x[6] - k2 * x[7]
    }

    /// Model 3 with this loop closed, at controls `c` (`φ₀` the reference offset, `α_m`, `α₀` the pitch),
    /// in the wind `air` held on top of the plant's own.
    #[inline]
    pub fn rhs(&self, plant: &Plant3, t: f64, x: &State8, c: &Controls, air: Air) -> State8 {
        let tau = self.torque(t, x, c[0]);
        let x6: State3 = [x[0], x[1], x[2], x[3], x[4], x[5]];
        let d = plant.rhs_in(t, &x6, tau, c, air);
        let e = x[4] - self.reference(t, c[0])[0];
        [d[0], d[1], d[2], d[3], d[4], d[5], x[7], -self.omega * self.omega * x[6] + e]
    }
}

/// Model 3 with its inner loop closed, as adapters step it: `[u, w, θ, q, φ, φ̇, ξ₁, ξ₂]`, inputs the stroke
/// controls `[φ₀, α_m, α₀]` (`φ₀` the flap reference's offset).
#[derive(Debug, Clone)]
pub struct Closed {
    /// The plant.
    pub plant: Plant3,
    /// Its inner loop.
    pub inner: FlapLoop,
}

/// The state of [`Closed`].
pub const STATE_SIGNALS: [crate::model::periodic::Signal; 8] = {
    use crate::model::model3::STATE_SIGNALS as S;
    [
        S[0],
        S[1],
        S[2],
        S[3],
        S[4],
        S[5],
        crate::model::periodic::Signal {
            name: "xi_1",
            unit: "rad.s2",
            description: "inner loop's internal model, first state",
        },
        crate::model::periodic::Signal {
            name: "xi_2",
            unit: "rad.s",
            description: "inner loop's internal model, second state",
        },
    ]
};

impl crate::model::periodic::Periodic for Closed {
    fn name(&self) -> &'static str {
        "m3"
    }
    fn states(&self) -> &'static [crate::model::periodic::Signal] {
        &STATE_SIGNALS
    }
    fn inputs(&self) -> &'static [crate::model::periodic::Signal] {
        &crate::model::dynamics::STROKE_SIGNALS
    }
    fn period(&self) -> f64 {
        self.plant.period()
    }
    fn check_inputs(&self, u: &[f64]) -> Result<()> {
        crate::model::periodic::check_count("inputs", u, 3)?;
        crate::model::params::validate_controls(&[u[0], u[1], u[2]])
    }
    #[inline]
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], air: Air, dx: &mut [f64]) {
        let x8: State8 = std::array::from_fn(|i| x[i]);
        dx.copy_from_slice(&self.inner.rhs(&self.plant, t, &x8, &[u[0], u[1], u[2]], air));
    }
    fn wing(&self, t: f64, x: &[f64], u: &[f64], air: Air) -> crate::model::periodic::Wing {
        self.plant.wing_in(t, &[x[0], x[1], x[2], x[3], x[4], x[5]], &[u[0], u[1], u[2]], air)
    }
    fn motor_torque(&self, t: f64, x: &[f64], u: &[f64]) -> Option<f64> {
        Some(self.inner.torque(t, &std::array::from_fn(|i| x[i]), u[0]))
    }
}
