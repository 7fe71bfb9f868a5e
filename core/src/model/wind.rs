//! The air the vehicle flies in: a velocity of the air in earth axes, uniform over the vehicle, as a
//! function of time. `horizontal` is along `x_e`, the direction of `+w` at hover (the body's `z_b` points
//! along `x_e` when `θ = 90°`); `vertical` is positive up (against `z_e`, which points down).
//!
//! Three models, each a deterministic function of its parameters (and a seed):
//! - steady wind;
//! - discrete gusts, the `1 − cos` shape of given amplitude, start and duration, per axis;
//! - continuous turbulence with the Dryden spectra of MIL-F-8785C (low-altitude form), horizontal
//!   `Φ_u(Ω) = σ² (2L/πV) / (1 + (LΩ/V)²)` and vertical
//!   `Φ_w(Ω) = σ² (L/πV) (1 + 3(LΩ/V)²) / (1 + (LΩ/V)²)²`, one-sided in the temporal frequency `Ω` (rad/s),
//!   each of variance `σ²`. The spectra are spatial ones carried past the vehicle at a reference speed `V`:
//!   a hovering vehicle has no airspeed of its own, so `V` is a parameter (the speed of the mean wind that
//!   carries the frozen turbulence, Taylor's hypothesis). The two axes are independent.
//!
//! The turbulence is white noise through the spectra's shaping filters, discretised exactly (the filter's
//! transition and the covariance its noise accumulates over a sample interval), sampled every
//! [`TURBULENCE_STEP`] and linearly interpolated between samples, so its value at any time depends on the
//! seed and the time only, not on who asks or how often.

use crate::error::{Error, Result};
use nalgebra::{Matrix2, Vector2};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::rand_core::SeedableRng;
use serde::{Deserialize, Serialize};

/// Sample interval of the turbulence (s): 1/4000 of a second, a hundredth of the hawkmoth's beat at 40 Hz.
pub const TURBULENCE_STEP: f64 = 2.5e-4;
/// The longest turbulence record (s) a wind generates.
pub const MAX_TURBULENCE_SECONDS: f64 = 3600.0;

/// A wind an adapter holds over one call of a model's field, on top of whatever wind the model carries:
/// `[horizontal, vertical (up)]` in m/s, the axes of this module. A co-simulation's wind input, a service
/// session's wind at a step. On dual numbers it is a direction of a Jacobian-vector product like any input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Air<T = f64> {
    /// Along `x_e` (`+w` at hover), m/s.
    pub horizontal: T,
    /// Up, m/s.
    pub vertical: T,
}

impl Air {
    /// No wind beyond the model's own.
    pub const STILL: Air = Air { horizontal: 0.0, vertical: 0.0 };

    /// `[horizontal, vertical]` as the air to add.
    pub fn new(horizontal: f64, vertical: f64) -> Air {
        Air { horizontal, vertical }
    }

    /// Checks both components: finite and within the ±20 m/s of every wind's speed.
    pub fn validate(&self) -> Result<()> {
        let speed = "must be finite with |value| <= 20 m/s";
        check("wind_horizontal", self.horizontal, self.horizontal.abs() <= MAX_SPEED, speed)?;
        check("wind_vertical", self.vertical, self.vertical.abs() <= MAX_SPEED, speed)
    }
}

impl<T: crate::model::dual::Real> Air<T> {
    /// Exactly zero, derivative parts included: the still-air field then runs unchanged.
    pub fn is_still(&self) -> bool {
        self.horizontal.is_zero() && self.vertical.is_zero()
    }
}

/// The largest speed of any wind component (m/s): 40 times the hawkmoth's flight envelope.
pub const MAX_SPEED: f64 = 20.0;

/// Which axis of the air's velocity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Along `x_e` (`+w` at hover).
    Horizontal,
    /// Up.
    Vertical,
}

/// A `1 − cos` gust: `A/2 (1 − cos(2π (t − t₀)/d))` for `t₀ ≤ t ≤ t₀ + d`, zero otherwise.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gust {
    /// Which component.
    pub axis: Axis,
    /// Peak speed (m/s).
    pub amplitude: f64,
    /// Start (s).
    pub start: f64,
    /// Duration (s).
    pub duration: f64,
}

impl Gust {
    fn speed(&self, t: f64) -> f64 {
        let s = (t - self.start) / self.duration;
        if (0.0..=1.0).contains(&s) {
            0.5 * self.amplitude * (1.0 - (std::f64::consts::TAU * s).cos())
        } else {
            0.0
        }
    }
}

/// Dryden turbulence, both axes with the same intensity and scale.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Dryden {
    /// RMS speed `σ` of each component (m/s).
    pub intensity: f64,
    /// Scale length `L` (m).
    pub scale: f64,
    /// Reference speed `V` carrying the frozen turbulence past the vehicle (m/s).
    pub speed: f64,
    /// Seed of the white noise.
    pub seed: u64,
}

impl Dryden {
    /// The one-sided power spectral density of `axis` at temporal frequency `omega` (rad/s), (m/s)² s/rad.
    pub fn psd(&self, axis: Axis, omega: f64) -> f64 {
        let (s2, l, v) = (self.intensity * self.intensity, self.scale, self.speed);
        let x = (l * omega / v).powi(2);
        match axis {
            Axis::Horizontal => s2 * 2.0 * l / (std::f64::consts::PI * v) / (1.0 + x),
            Axis::Vertical => s2 * l / (std::f64::consts::PI * v) * (1.0 + 3.0 * x) / ((1.0 + x) * (1.0 + x)),
        }
    }
}

/// The wind, described: steady components, gusts, turbulence.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WindSpec {
    /// Steady horizontal component (m/s).
    pub horizontal: f64,
    /// Steady vertical component (m/s, up).
    pub vertical: f64,
    /// Discrete gusts.
    pub gusts: Vec<Gust>,
    /// Continuous turbulence.
    pub turbulence: Option<Dryden>,
}

/// A wind ready to be evaluated: the description and its turbulence record.
#[derive(Debug, Clone)]
pub struct Wind {
    spec: WindSpec,
    /// Turbulence samples `[horizontal, vertical]` every [`TURBULENCE_STEP`] from `t = 0`.
    record: Vec<[f64; 2]>,
}

fn check(name: &'static str, value: f64, ok: bool, expected: &'static str) -> Result<()> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(Error::BadSetting { name, value, expected })
    }
}

impl WindSpec {
    /// Still air.
    pub fn still() -> Self {
        WindSpec::default()
    }

    /// A steady wind.
    pub fn steady(horizontal: f64, vertical: f64) -> Self {
        WindSpec { horizontal, vertical, ..WindSpec::default() }
    }

    /// Whether the air is still.
    pub fn is_still(&self) -> bool {
        self.horizontal == 0.0 && self.vertical == 0.0 && self.gusts.is_empty() && self.turbulence.is_none()
    }

    /// Whether the wind does not change with time.
    pub fn is_steady(&self) -> bool {
        self.gusts.is_empty() && self.turbulence.is_none()
    }

    /// Checks every number: speeds within ±20 m/s (40 times the hawkmoth's envelope), gust times finite,
    /// durations and turbulence scales positive.
    pub fn validate(&self) -> Result<()> {
        const MAX: f64 = MAX_SPEED;
        let speed = "must be finite with |value| <= 20 m/s";
        check("wind.horizontal", self.horizontal, self.horizontal.abs() <= MAX, speed)?;
        check("wind.vertical", self.vertical, self.vertical.abs() <= MAX, speed)?;
        for g in &self.gusts {
            check("gust.amplitude", g.amplitude, g.amplitude.abs() <= MAX, speed)?;
            check("gust.start", g.start, g.start >= 0.0, "must be finite and >= 0 s")?;
            check("gust.duration", g.duration, g.duration > 0.0, "must be finite and > 0 s")?;
        }
        if let Some(d) = &self.turbulence {
            check("turbulence.intensity", d.intensity, (0.0..=MAX).contains(&d.intensity), "must be in 0..=20 m/s")?;
            check("turbulence.scale", d.scale, d.scale > 0.0 && d.scale <= 1e4, "must be in (0, 10000] m")?;
            check("turbulence.speed", d.speed, d.speed > 0.0 && d.speed <= 100.0, "must be in (0, 100] m/s")?;
        }
        Ok(())
    }

    /// The wind over `[0, duration]` s (the turbulence record is generated for that long; later times hold
    /// its last value).
    pub fn build(&self, duration: f64) -> Result<Wind> {
        self.validate()?;
        check(
            "duration",
            duration,
            (0.0..=MAX_TURBULENCE_SECONDS).contains(&duration),
            "a wind is generated for 0 to 3600 s",
        )?;
        let record = match &self.turbulence {
            Some(d) => turbulence_record(d, duration),
            None => Vec::new(),
        };
        Ok(Wind { spec: self.clone(), record })
    }
}

impl Wind {
    /// Still air.
    pub fn still() -> Self {
        Wind { spec: WindSpec::still(), record: Vec::new() }
    }

    /// The description.
    pub fn spec(&self) -> &WindSpec {
        &self.spec
    }

    /// The air's velocity `[horizontal, vertical (up)]` (m/s) at time `t` (s).
    pub fn at(&self, t: f64) -> [f64; 2] {
        let mut v = [self.spec.horizontal, self.spec.vertical];
        for g in &self.spec.gusts {
            let i = match g.axis {
                Axis::Horizontal => 0,
                Axis::Vertical => 1,
            };
            v[i] += g.speed(t);
        }
        if let Some(last) = self.record.len().checked_sub(1) {
            let s = (t / TURBULENCE_STEP).max(0.0);
            let k = (s.floor() as usize).min(last);
            let (a, b) = (self.record[k], self.record[(k + 1).min(last)]);
            let f = (s - k as f64).clamp(0.0, 1.0);
            v[0] += a[0] + f * (b[0] - a[0]);
            v[1] += a[1] + f * (b[1] - a[1]);
        }
        v
    }
}

/// The turbulence at `0, Δ, 2Δ, …` up to `duration`, from the shaping filters' exact discretisation,
/// started in their stationary distribution.
fn turbulence_record(d: &Dryden, duration: f64) -> Vec<[f64; 2]> {
    let n = (duration / TURBULENCE_STEP).ceil() as usize + 2;
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(d.seed);
    let mut normal = move || -> f64 { StandardNormal.sample(&mut rng) };
    let tau = d.scale / d.speed;
    let dt = TURBULENCE_STEP;
    // Horizontal: H(s) = σ √(2L/V) / (1 + τ s), a first-order filter of stationary variance σ².
    let a = (-dt / tau).exp();
    let q = d.intensity * (1.0 - a * a).max(0.0).sqrt();
    let mut xu = d.intensity * normal();
    // Vertical: H(s) = σ √(L/V) (1 + √3 τ s) / (1 + τ s)², in controllable form driven by unit white noise.
    let (phi, chol, c) = vertical_filter(d, dt);
    let stationary = vertical_stationary(d);
    let mut xw = stationary * Vector2::new(normal(), normal());
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push([xu, (c.transpose() * xw)[0]]);
        xu = a * xu + q * normal();
        xw = phi * xw + chol * Vector2::new(normal(), normal());
    }
    out
}

/// The vertical filter's state space `ẋ = A x + B η`, `y = Cᵀ x` with `η` of unit intensity, discretised
/// over `dt`: the transition `e^{A dt}`, a Cholesky factor of the noise covariance accumulated over `dt`
/// (Van Loan's method), and `C`.
fn vertical_filter(d: &Dryden, dt: f64) -> (Matrix2<f64>, Matrix2<f64>, Vector2<f64>) {
    let (a, b, c) = vertical_state_space(d);
    // Van Loan: exp([[−A, BBᵀ], [0, Aᵀ]] dt) = [[·, Φ⁻¹Q], [0, Φᵀ]].
    let mut m = nalgebra::Matrix4::<f64>::zeros();
    let bb = b * b.transpose();
    for i in 0..2 {
        for j in 0..2 {
            m[(i, j)] = -a[(i, j)] * dt;
            m[(i, j + 2)] = bb[(i, j)] * dt;
            m[(i + 2, j + 2)] = a[(j, i)] * dt;
        }
    }
    let e = m.exp();
    let phi_t = e.fixed_view::<2, 2>(2, 2).into_owned();
    let phi = phi_t.transpose();
    let q = phi * e.fixed_view::<2, 2>(0, 2).into_owned();
    let q = (q + q.transpose()) * 0.5;
    let chol = q.cholesky().map_or(Matrix2::zeros(), |c| c.l());
    (phi, chol, c)
}

/// `(A, B, C)` of the vertical Dryden filter in controllable canonical form:
/// `H(s) = k (1 + √3 τ s) / (1 + τ s)² = (k/τ²)(1 + √3 τ s) / (s² + 2s/τ + 1/τ²)`, `k = σ √(L/V)`.
fn vertical_state_space(d: &Dryden) -> (Matrix2<f64>, Vector2<f64>, Vector2<f64>) {
    let tau = d.scale / d.speed;
    let k = d.intensity * (d.scale / d.speed).sqrt();
    let a = Matrix2::new(0.0, 1.0, -1.0 / (tau * tau), -2.0 / tau);
    let b = Vector2::new(0.0, 1.0);
    let g = k / (tau * tau);
    (a, b, Vector2::new(g, g * 3f64.sqrt() * tau))
}

/// A square root of the vertical filter's stationary state covariance `P` (`A P + P Aᵀ + BBᵀ = 0`), so that
/// the record starts stationary.
fn vertical_stationary(d: &Dryden) -> Matrix2<f64> {
    let (a, _, _) = vertical_state_space(d);
    // For A = [[0, 1], [−a0, −a1]], B = [0, 1]: P = diag(1/(2 a0 a1), 1/(2 a1)).
    let (a0, a1) = (-a[(1, 0)], -a[(1, 1)]);
    Matrix2::new((1.0 / (2.0 * a0 * a1)).sqrt(), 0.0, 0.0, (1.0 / (2.0 * a1)).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dryden(seed: u64) -> Dryden {
        Dryden { intensity: 0.3, scale: 2.0, speed: 1.0, seed }
    }

    #[test]
    fn a_gust_is_one_minus_cosine_and_steady_wind_adds() {
        let spec = WindSpec {
            horizontal: 0.1,
            vertical: -0.05,
            gusts: vec![Gust { axis: Axis::Vertical, amplitude: 0.4, start: 1.0, duration: 0.5 }],
            turbulence: None,
        };
        let w = spec.build(3.0).unwrap();
        assert_eq!(w.at(0.5), [0.1, -0.05]);
        assert!((w.at(1.25)[1] - (-0.05 + 0.4)).abs() < 1e-15);
        assert!((w.at(1.125)[1] - (-0.05 + 0.2)).abs() < 1e-12);
        assert_eq!(w.at(2.0), [0.1, -0.05]);
    }

    #[test]
    fn bad_winds_are_refused() {
        for bad in [
            WindSpec::steady(f64::NAN, 0.0),
            WindSpec::steady(0.0, 25.0),
            WindSpec {
                gusts: vec![Gust { axis: Axis::Horizontal, amplitude: 0.1, start: 0.0, duration: 0.0 }],
                ..WindSpec::default()
            },
            WindSpec { turbulence: Some(Dryden { scale: -1.0, ..dryden(1) }), ..WindSpec::default() },
        ] {
            assert!(bad.build(1.0).is_err(), "{bad:?}");
        }
        assert!(WindSpec::steady(0.1, 0.0).build(1e5).is_err());
    }

    /// The same seed gives the same record; another seed another.
    #[test]
    fn turbulence_is_a_function_of_its_seed() {
        let spec = |seed| WindSpec { turbulence: Some(dryden(seed)), ..WindSpec::default() };
        let (a, b, c) = (spec(7).build(2.0).unwrap(), spec(7).build(2.0).unwrap(), spec(8).build(2.0).unwrap());
        assert_eq!(a.record, b.record);
        assert_ne!(a.record, c.record);
        // Interpolation: between samples, on the chord.
        let t = 10.5 * TURBULENCE_STEP;
        let (p, q) = (a.record[10], a.record[11]);
        assert!((a.at(t)[0] - 0.5 * (p[0] + q[0])).abs() < 1e-15);
    }

    /// Variance and spectrum of a long record against the analytical Dryden PSD, for each axis. A scale of
    /// 0.2 m carried at 1 m/s (correlation time 0.2 s) over 600 s: the sample variance has a relative
    /// standard error near 3 %, held within 10 % of σ²; Welch's estimate (Hann windows of 2¹⁴ samples, 4.1 s,
    /// half overlapping, 292 segments: a relative standard error near 6 %) within 25 % of the PSD at
    /// frequencies below, at and above the knee `V/L` = 5 rad/s.
    #[test]
    fn the_turbulence_has_the_dryden_variance_and_spectrum() {
        let d = Dryden { intensity: 0.3, scale: 0.2, speed: 1.0, seed: 42 };
        let seconds = 600.0;
        let w = WindSpec { turbulence: Some(d), ..WindSpec::default() }.build(seconds).unwrap();
        let n = 1 << 14;
        let fs = 1.0 / TURBULENCE_STEP;
        for (axis, i) in [(Axis::Horizontal, 0), (Axis::Vertical, 1)] {
            let x: Vec<f64> = w.record.iter().map(|v| v[i]).collect();
            let var = x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64;
            println!("{axis:?}: variance {var:.5} against {:.5}", d.intensity * d.intensity);
            assert!((var / (d.intensity * d.intensity) - 1.0).abs() < 0.10, "{axis:?}: variance {var}");
            // Welch at a few bins (a direct DFT at each: no FFT needed for a handful of frequencies).
            let window: Vec<f64> =
                (0..n).map(|k| 0.5 - 0.5 * (std::f64::consts::TAU * k as f64 / n as f64).cos()).collect();
            let u: f64 = window.iter().map(|v| v * v).sum();
            let segments: Vec<usize> = (0..).map(|s| s * n / 2).take_while(|&s| s + n <= x.len()).collect();
            for bin in [2usize, 4, 8, 32] {
                let omega = std::f64::consts::TAU * bin as f64 * fs / n as f64;
                let mut p = 0.0;
                for &s in &segments {
                    let (mut re, mut im) = (0.0, 0.0);
                    for k in 0..n {
                        let (sn, cs) = (std::f64::consts::TAU * (bin * k) as f64 / n as f64).sin_cos();
                        re += window[k] * x[s + k] * cs;
                        im -= window[k] * x[s + k] * sn;
                    }
                    p += re * re + im * im;
                }
                // One-sided PSD per rad/s: 2 |X|² / (fs U) per Hz, divided by 2π.
                let estimate = 2.0 * p / segments.len() as f64 / (fs * u) / std::f64::consts::TAU;
                let exact = d.psd(axis, omega);
                println!("{axis:?} at {omega:.2} rad/s: Welch {estimate:.4e}, Dryden {exact:.4e}");
                assert!((estimate / exact - 1.0).abs() < 0.25, "{axis:?} at {omega:.2} rad/s: {estimate} vs {exact}");
            }
        }
    }
}
