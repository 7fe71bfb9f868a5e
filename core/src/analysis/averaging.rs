//! Averaging over one wing beat: first order (eqs. 3.10–3.12) and second order (eqs. 3.15–3.17).
//!
//! **First order** replaces the time-periodic field by its mean over a beat,
//! `f̄(x) = (1/T) ∫₀ᵀ f(x, t) dt` (Model 1). For Model 2 the default is the thesis's eq. 3.12: the mass
//! matrix and the generalised forces are averaged separately and `M̄ ẋ = F̄` is solved; the plain mean of
//! the full field `M(t)⁻¹F(x, t)`, which is what averaging theory prescribes in these coordinates, is
//! [`Averaged::with_plain_mean`] (its hover `α_m` is 22.8° against eq. 3.12's 28.3°; `docs/model.md`). The
//! integrand is smooth and periodic, so the trapezoidal rule on `N` equispaced nodes converges faster than
//! any power of `1/N`; the tests show the relative change when `N` doubles.
//!
//! **Momentum coordinates** ([`Coordinates::Momentum`], first order): the same mean taken of the system's
//! momenta instead of the body velocities ([`crate::analysis::momentum_averaging`]); the wings' inertia is
//! then internal and the averaged hover of Model 2 lies within half a degree of the exact orbit's.
//!
//! **Second order** (Sanders, Verhulst & Murdock, eqs. 3.15–3.17, stroboscopic: `c₁ = 0`) adds
//! `g₂(y) = (1/T) ∫₀ᵀ [D f(y,t) u₁(y,t) − D u₁(y,t) g₁(y)] dt` with `u₁ = ∫₀ᵗ (f(y,s) − g₁(y)) ds`.
//! `u₁` is computed spectrally (the exact antiderivative of the trigonometric interpolant of `f` on the
//! nodes), `D f` by central differences at every node.

use crate::analysis::momentum_averaging::FrozenBeat;
use crate::error::{Error, Result};
use crate::model::aero::Loads;
use crate::model::dynamics::{solve_model2, Model, Plant, State};
use crate::model::kinematics::Phase;
use crate::model::params::Controls;
use serde::{Deserialize, Serialize};

/// Default number of quadrature nodes per wing beat for first order: doubling it changes the averaged
/// loads by ~1e-12 relative (see the convergence test).
pub const DEFAULT_NODES: usize = 256;
/// Default nodes for second order, where every node costs a Jacobian (16 extra evaluations).
pub const DEFAULT_NODES_SECOND: usize = 128;

/// Averaging order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Order {
    /// eqs. 3.10–3.12.
    First,
    /// eqs. 3.15–3.17.
    Second,
}

impl Order {
    /// From `1` or `2`.
    pub fn from_number(n: u32) -> Result<Self> {
        match n {
            1 => Ok(Order::First),
            2 => Ok(Order::Second),
            _ => Err(Error::BadSetting { name: "order", value: n as f64, expected: "averaging order must be 1 or 2" }),
        }
    }

    /// `1` or `2`.
    pub fn number(self) -> u32 {
        match self {
            Order::First => 1,
            Order::Second => 2,
        }
    }
}

/// The near-identity transformation `x = y + u₁(y, t)` of second-order averaging, fixed by the constant of
/// integration of `u₁`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Gauge {
    /// `u₁(y, 0) = 0` (the thesis's eqs. 3.15–3.17 with `c₁ = 0`): `y` is the state at mid-downstroke, up to
    /// second order.
    #[default]
    Stroboscopic,
    /// `u₁` of zero mean over the beat: `y` is the beat mean of the state up to second order, so hover is
    /// `y = [0, 0, 90°, 0]`, the definition the exact periodic hover uses. Then
    /// `g₂ = mean(D f · u₁)` (the `D u₁ g₁` term has zero mean), with `D f` exact (dual numbers).
    Mean,
}

/// In which coordinates the field is averaged (the averaged state is handed out as `[u, w, θ, q]` in both).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Coordinates {
    /// The body velocities `[u, w, θ, q]`, as the thesis averages (eqs. 3.10–3.17).
    #[default]
    Velocity,
    /// The system's linear momentum, the beat-mean pitch and the angular momentum about the system's
    /// centre of mass; first order only. The averaged state is the beat mean of `[u, w, θ, q]`.
    Momentum,
}

impl Coordinates {
    /// `"velocity"` or `"momentum"`.
    pub fn name(self) -> &'static str {
        match self {
            Coordinates::Velocity => "velocity",
            Coordinates::Momentum => "momentum",
        }
    }
}

impl std::str::FromStr for Coordinates {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "velocity" => Ok(Coordinates::Velocity),
            "momentum" => Ok(Coordinates::Momentum),
            _ => Err(Error::UnknownName {
                kind: "averaging",
                got: crate::error::echo(s),
                expected: "velocity, momentum".into(),
            }),
        }
    }
}

/// The averaged, autonomous vector field of a plant.
#[derive(Debug, Clone)]
pub struct Averaged {
    plant: Plant,
    order: Order,
    nodes: usize,
    /// Second order only.
    quadrature: Option<SecondOrderQuadrature>,
    /// Model 2 only: average `M⁻¹F` as a whole instead of eq. 3.12.
    plain_mean: bool,
    /// Column means of the antiderivative operator, computed on first use by [`Self::periodic_start`].
    w_mean: std::sync::OnceLock<Vec<f64>>,
    /// The wing's phase at each node (what its kinematics take from the time alone), computed once.
    phases: std::sync::OnceLock<Vec<Phase>>,
    /// Second order's near-identity transformation.
    gauge: Gauge,
    /// Which variables are averaged.
    coordinates: Coordinates,
}

/// The quadrature of second-order averaging for any field of period `T` on `n` nodes.
#[derive(Debug, Clone)]
pub struct SecondOrderQuadrature {
    nodes: usize,
    period: f64,
    /// `W[j][l]`, the spectral antiderivative `u(t_j) = Σ_l W_jl h(t_l)`, row-major.
    w: Vec<f64>,
    /// Mean over `j` of `W[j][l]`.
    w_mean: Vec<f64>,
}

impl SecondOrderQuadrature {
    /// Precomputes the antiderivative operator (O(n²) memory).
    pub fn new(period: f64, nodes: usize) -> Result<Self> {
        check_nodes(nodes)?;
        if !(period.is_finite() && period > 0.0) {
            return Err(Error::BadSetting { name: "period", value: period, expected: "must be finite and > 0" });
        }
        let (w, w_mean) = antiderivative_matrix(nodes, period);
        Ok(SecondOrderQuadrature { nodes, period, w, w_mean })
    }

    /// `(g₁(y), g₂(y))` of the `T`-periodic field `f(t, x)`.
    pub fn terms(&self, f: impl Fn(f64, &State) -> State, y: &State) -> (State, State) {
        let n = self.nodes;
        let mut fs = vec![[0.0; 4]; n];
        let mut jac = vec![[[0.0; 4]; 4]; n];
        for k in 0..n {
            let t = self.period * k as f64 / n as f64;
            fs[k] = f(t, y);
            jac[k] = jacobian(|x| f(t, x), y);
        }
        let g1: State = std::array::from_fn(|i| fs.iter().map(|v| v[i]).sum::<f64>() / n as f64);
        // g2 = mean_j J_j u1_j − (mean_t D u1) g1, with D u1 averaged through the column means of W.
        let mut g2 = [0.0; 4];
        let mut du1_mean = [[0.0; 4]; 4];
        for l in 0..n {
            for i in 0..4 {
                for j in 0..4 {
                    du1_mean[i][j] += self.w_mean[l] * jac[l][i][j];
                }
            }
        }
        for j in 0..n {
            let row = &self.w[j * n..(j + 1) * n];
            let mut u1 = [0.0; 4];
            for (l, wl) in row.iter().enumerate() {
                for i in 0..4 {
                    u1[i] += wl * fs[l][i];
                }
            }
            for i in 0..4 {
                for m in 0..4 {
                    g2[i] += jac[j][i][m] * u1[m] / n as f64;
                }
            }
        }
        for i in 0..4 {
            for m in 0..4 {
                g2[i] -= du1_mean[i][m] * g1[m];
            }
        }
        (g1, g2)
    }
}

impl SecondOrderQuadrature {
    /// `(g₁(y), g₂(y))` in the zero-mean gauge ([`Gauge::Mean`]): `g₂ = mean_j J_j ũ₁_j` with
    /// `ũ₁_j = Σ_l (W_jl − w̄_l) f_l` and `J_j = ∂f/∂x(y, t_j)` from `jac`.
    pub fn terms_mean_gauge(
        &self,
        f: impl Fn(f64, &State) -> State,
        jac: impl Fn(f64, &State) -> [[f64; 4]; 4],
        y: &State,
    ) -> (State, State) {
        let n = self.nodes;
        let times: Vec<f64> = (0..n).map(|k| self.period * k as f64 / n as f64).collect();
        let fs: Vec<State> = times.iter().map(|&t| f(t, y)).collect();
        let g1: State = std::array::from_fn(|i| fs.iter().map(|v| v[i]).sum::<f64>() / n as f64);
        let mut g2 = [0.0; 4];
        for (j, &t) in times.iter().enumerate() {
            let row = &self.w[j * n..(j + 1) * n];
            let mut u1 = [0.0; 4];
            for (l, (wl, wm)) in row.iter().zip(&self.w_mean).enumerate() {
                for i in 0..4 {
                    u1[i] += (wl - wm) * fs[l][i];
                }
            }
            let jj = jac(t, y);
            for i in 0..4 {
                for m in 0..4 {
                    g2[i] += jj[i][m] * u1[m] / n as f64;
                }
            }
        }
        (g1, g2)
    }
}

fn check_nodes(nodes: usize) -> Result<()> {
    if !(8..=1 << 16).contains(&nodes) || nodes % 2 != 0 {
        return Err(Error::BadSetting { name: "nodes", value: nodes as f64, expected: "an even number in 8..=65536" });
    }
    Ok(())
}

impl Averaged {
    /// First- or second-order averaged field with `nodes` quadrature points per beat.
    pub fn new(plant: Plant, order: Order, nodes: usize) -> Result<Self> {
        check_nodes(nodes)?;
        let quadrature = match order {
            Order::First => None,
            Order::Second => Some(SecondOrderQuadrature::new(plant.period(), nodes)?),
        };
        Ok(Averaged {
            plant,
            order,
            nodes,
            quadrature,
            plain_mean: false,
            w_mean: std::sync::OnceLock::new(),
            phases: std::sync::OnceLock::new(),
            gauge: Gauge::Stroboscopic,
            coordinates: Coordinates::Velocity,
        })
    }

    /// First order with the default quadrature.
    pub fn first(plant: Plant) -> Self {
        Self::with_default_nodes(plant, Order::First)
    }

    /// Either order with its default quadrature.
    pub fn with_default_nodes(plant: Plant, order: Order) -> Self {
        let nodes = match order {
            Order::First => DEFAULT_NODES,
            Order::Second => DEFAULT_NODES_SECOND,
        };
        Self::new(plant, order, nodes).expect("default node counts are valid")
    }

    /// The same object with Model 2's first-order field taken as the plain mean of `M⁻¹F`
    /// ([`Self::field_mean`]) instead of eq. 3.12 — for comparison only.
    pub fn with_plain_mean(mut self) -> Self {
        self.plain_mean = true;
        self
    }

    /// The same object with second order's transformation in `gauge` (first order is the same in both).
    pub fn with_gauge(mut self, gauge: Gauge) -> Self {
        self.gauge = gauge;
        self
    }

    /// The same object averaged in `coordinates`; momentum coordinates are first order only.
    pub fn with_coordinates(mut self, coordinates: Coordinates) -> Result<Self> {
        if coordinates == Coordinates::Momentum && self.order != Order::First {
            return Err(Error::Setting { name: "averaging", expected: "momentum averaging is first order only" });
        }
        self.coordinates = coordinates;
        Ok(self)
    }

    /// The same averaged model of another vehicle (`params`): the same order, nodes, gauge, coordinates and
    /// mean.
    pub fn with_params(&self, params: crate::model::params::Params) -> Result<Self> {
        let plant = Plant::new(params, self.plant.model())?;
        let mut out =
            Averaged::new(plant, self.order, self.nodes)?.with_gauge(self.gauge).with_coordinates(self.coordinates)?;
        out.plain_mean = self.plain_mean;
        Ok(out)
    }

    /// Which variables are averaged.
    pub fn coordinates(&self) -> Coordinates {
        self.coordinates
    }

    /// Second order's near-identity transformation.
    pub fn gauge(&self) -> Gauge {
        self.gauge
    }

    /// The underlying time-periodic plant.
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Averaging order.
    pub fn order(&self) -> Order {
        self.order
    }

    /// Quadrature nodes per beat.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    fn node_time(&self, k: usize) -> f64 {
        self.plant.period() * k as f64 / self.nodes as f64
    }

    /// The wing's phase at every node.
    fn node_phases(&self) -> &[Phase] {
        self.phases.get_or_init(|| {
            (0..self.nodes).map(|k| Phase::at(&self.plant.params().stroke, self.node_time(k))).collect()
        })
    }

    /// `g₁(x)`: the beat-averaged field. For Model 2 this is eq. 3.12: the mass matrix and the
    /// generalised forces are averaged separately and `M̄ ẋ = F̄` is solved (see [`Self::field_mean`]
    /// for the plain mean of `M⁻¹F` and why it is not the default).
    pub fn first_order(&self, x: &State, c: &Controls) -> State {
        if self.coordinates == Coordinates::Momentum {
            return self.frozen_beat(x, c).field(&self.plant);
        }
        match self.plant.model() {
            Model::M1 => self.field_mean(x, c),
            Model::M2 if self.plain_mean => self.field_mean(x, c),
            Model::M2 => {
                let (mut m, mut g) = ([0.0; 3], [0.0; 3]);
                for p in self.node_phases() {
                    let (mk, gk) = self.plant.model2_system_at(p, x, c);
                    for i in 0..3 {
                        m[i] += mk[i];
                        g[i] += gk[i];
                    }
                }
                let n = self.nodes as f64;
                solve_model2(self.plant.total_mass(), &m.map(|v| v / n), &g.map(|v| v / n), x[3])
            }
        }
    }

    /// The plain mean of the time-periodic field over a beat, `(1/T)∫ M(t)⁻¹F(x,t) dt`. For Model 1 this
    /// is [`Self::first_order`]. For Model 2 it differs at `O(1/ω)`: the mean of the product of the
    /// oscillating coupling `m14(t)` and the frozen-state pitch acceleration acts as a spurious lift of
    /// ~12 % of the weight, which the periodic model does not feel (its pitch rate oscillates instead);
    /// the beat-mean tracking test shows the periodic model sinking away from this field's trim.
    pub fn field_mean(&self, x: &State, c: &Controls) -> State {
        let mut acc = [0.0; 4];
        for p in self.node_phases() {
            let f = self.plant.rhs_at(p, x, c);
            for i in 0..4 {
                acc[i] += f[i];
            }
        }
        acc.map(|v| v / self.nodes as f64)
    }

    /// Beat-averaged aerodynamic loads `X̄, Z̄, M̄` (the forces of eqs. 4.6–4.7).
    pub fn loads(&self, x: &State, c: &Controls) -> Loads {
        let mut acc = Loads::default();
        for k in 0..self.nodes {
            acc = acc + self.plant.loads(self.node_time(k), x, c);
        }
        let n = self.nodes as f64;
        Loads { fx: acc.fx / n, fz: acc.fz / n, my: acc.my / n }
    }

    /// The averaged field of this object's order.
    pub fn rhs(&self, x: &State, c: &Controls) -> State {
        match self.order {
            Order::First => self.first_order(x, c),
            Order::Second => {
                let (g1, g2) = self.second_order_terms(x, c);
                std::array::from_fn(|i| g1[i] + g2[i])
            }
        }
    }

    /// Where the time-periodic solution whose wing-beat mean is `y` sits at `t = 0` (mid-downstroke):
    /// `y + ũ₁(y, 0)`, with `ũ₁ = u₁ − mean(u₁)` the zero-mean first-order near-identity transformation
    /// `x(t) ≈ y(t) + ũ₁(y, t)`. Starting the periodic model here, rather than at `y`, makes its beat
    /// means follow the averaged model instead of an `O(1/ω)`-offset guiding centre.
    pub fn periodic_start(&self, y: &State, c: &Controls) -> Result<State> {
        if self.coordinates == Coordinates::Momentum {
            // The frozen motion itself, at t = 0.
            let x = self.frozen_beat(y, c).start();
            crate::model::dynamics::validate_state(&x)?;
            return Ok(x);
        }
        // ũ₁(y, 0) = u₁(y, 0) − mean_t u₁ = −mean_t u₁.
        let m = self.mean_u1(y, c);
        let x = std::array::from_fn(|i| y[i] - m[i]);
        crate::model::dynamics::validate_state(&x)?;
        Ok(x)
    }

    /// The beat mean of the time-periodic solution whose averaged state is `y`, to first order in the
    /// near-identity transformation: `y + mean_t u₁(y, t)`. In the mean gauge (and at first order, whose
    /// averaged state is the beat mean) that is `y`; in the stroboscopic gauge, where `u₁(y, 0) = 0` and
    /// `y` is the state at mid-downstroke, it is `y + mean_t u₁`.
    pub fn beat_mean(&self, y: &State, c: &Controls) -> State {
        if self.order == Order::First || self.gauge == Gauge::Mean {
            return *y;
        }
        let m = self.mean_u1(y, c);
        std::array::from_fn(|i| y[i] + m[i])
    }

    /// `mean_t u₁(y, t)` for the `u₁` with `u₁(y, 0) = 0`: `Σ_l w̄_l f(y, t_l)`, with `w̄` the column means of
    /// the spectral antiderivative.
    fn mean_u1(&self, y: &State, c: &Controls) -> State {
        let w_mean = self.antiderivative_means();
        let mut m = [0.0; 4];
        for (wm, p) in w_mean.iter().zip(self.node_phases()) {
            let f = self.plant.rhs_at(p, y, c);
            for i in 0..4 {
                m[i] += wm * f[i];
            }
        }
        m
    }

    /// Column means of the spectral antiderivative on the nodes, computed once.
    fn antiderivative_means(&self) -> &[f64] {
        self.w_mean.get_or_init(|| antiderivative_means(self.nodes, self.plant.period()))
    }

    /// The body's motion over a beat at the frozen momenta whose beat-mean state is `y`.
    fn frozen_beat(&self, y: &State, c: &Controls) -> FrozenBeat {
        FrozenBeat::with_mean(&self.plant, self.node_phases(), self.antiderivative_means(), y, c)
    }

    /// `(g₁, g₂)` at `y` (`g₂ = 0` for a first-order object).
    pub fn second_order_terms(&self, y: &State, c: &Controls) -> (State, State) {
        match &self.quadrature {
            None => (self.first_order(y, c), [0.0; 4]),
            Some(q) if self.gauge == Gauge::Mean => {
                q.terms_mean_gauge(|t, x| self.plant.rhs(t, x, c), |t, x| self.plant.jacobian(t, x, c), y)
            }
            Some(q) => q.terms(|t, x| self.plant.rhs(t, x, c), y),
        }
    }
}

/// Fourth-order central-difference Jacobian of a 4-vector field (stencil `±h, ±2h`); the accuracy
/// matters because second-order averaging is differentiated once more when it is linearised.
pub fn jacobian(f: impl Fn(&State) -> State, x: &State) -> [[f64; 4]; 4] {
    let mut j = [[0.0; 4]; 4];
    for m in 0..4 {
        let h = 1e-3 * (1.0 + x[m].abs());
        let at = |d: f64| {
            let mut y = *x;
            y[m] += d;
            f(&y)
        };
        let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
        for i in 0..4 {
            j[i][m] = (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h);
        }
    }
    j
}

/// The spectral antiderivative on `n` equispaced nodes of a period `T`: for `h` sampled at
/// `t_l = lT/n`, `∫₀^{t_j} (h − h̄) ds = Σ_l W_jl h_l` exactly for trigonometric polynomials of degree
/// `< n/2`. Pairing the `±k` Fourier terms gives
/// `W_jl = (2/(nω)) Σ_{k=1}^{n/2−1} [sin(2πk(j−l)/n) + sin(2πkl/n)] / k`. Also returns the column means.
fn antiderivative_matrix(n: usize, period: f64) -> (Vec<f64>, Vec<f64>) {
    let scale = antiderivative_scale(n, period);
    let s = sine_sums(n);
    let mut w = vec![0.0; n * n];
    for j in 0..n {
        for l in 0..n {
            w[j * n + l] = scale * (s[(j + n - l) % n] + s[l]);
        }
    }
    (w, s.iter().map(|v| scale * v).collect())
}

/// Only the column means of [`antiderivative_matrix`] (all that first order needs), without the `n²` matrix.
fn antiderivative_means(n: usize, period: f64) -> Vec<f64> {
    let scale = antiderivative_scale(n, period);
    sine_sums(n).into_iter().map(|v| scale * v).collect()
}

fn antiderivative_scale(n: usize, period: f64) -> f64 {
    2.0 / (n as f64 * std::f64::consts::TAU / period)
}

/// `s[m] = Σ_{k=1}^{n/2−1} sin(2πkm/n)/k` (it depends only on `m mod n`), with `sin kθ` by the Chebyshev
/// recurrence `sin (k+1)θ = 2 cos θ sin kθ − sin (k−1)θ`: one `sin_cos` per `m` instead of `n/2`.
fn sine_sums(n: usize) -> Vec<f64> {
    (0..n)
        .map(|m| {
            let (s1, c1) = (std::f64::consts::TAU * m as f64 / n as f64).sin_cos();
            let (mut prev, mut cur, mut sum) = (0.0, s1, 0.0);
            for k in 1..n / 2 {
                sum += cur / k as f64;
                let next = 2.0 * c1 * cur - prev;
                prev = cur;
                cur = next;
            }
            sum
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spectral_antiderivative_is_exact_for_trig_polynomials() {
        let n = 32;
        let period = 0.5;
        let (w, w_mean) = antiderivative_matrix(n, period);
        let om = std::f64::consts::TAU / period;
        let h = |t: f64| 2.0 + (3.0 * om * t).cos() - 0.5 * (om * t).sin();
        let exact = |t: f64| (3.0 * om * t).sin() / (3.0 * om) + 0.5 * ((om * t).cos() - 1.0) / om;
        let hs: Vec<f64> = (0..n).map(|l| h(period * l as f64 / n as f64)).collect();
        let mut mean = 0.0;
        for j in 0..n {
            let u: f64 = (0..n).map(|l| w[j * n + l] * hs[l]).sum();
            assert!((u - exact(period * j as f64 / n as f64)).abs() < 1e-14, "node {j}");
            mean += u / n as f64;
        }
        let m2: f64 = (0..n).map(|l| w_mean[l] * hs[l]).sum();
        assert!((mean - m2).abs() < 1e-15);
        assert_eq!(antiderivative_means(n, period), w_mean);
    }

    /// The recurrence agrees with direct sines at the largest node count in use.
    #[test]
    fn sine_sums_match_direct_evaluation() {
        let n = 512;
        for (m, s) in sine_sums(n).iter().enumerate() {
            let direct: f64 =
                (1..n / 2).map(|k| (std::f64::consts::TAU * (k * m) as f64 / n as f64).sin() / k as f64).sum();
            assert!((s - direct).abs() < 1e-12, "m = {m}: {s} vs {direct}");
        }
    }
}
