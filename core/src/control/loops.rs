//! Closed-loop analysis of an LQ servo: loop maps at the plant input and at the measured state, their
//! sensitivities, the reference-to-output, reference-to-control and input-disturbance-to-output maps,
//! their singular values over frequency (Figs. 5.2–5.9), crossovers, bandwidth and settling time.
//!
//! At the input, the loop is `L_i = K_fb P_x` (3×3) with `P_x = (sI − A)⁻¹ B` and the whole controller
//! `K_fb(s) = K_x − K_z C / s` (from the measured state to `−u`). The servo feeds back the full state, so
//! "at the output" is not unique: we break it at the tracked outputs `y = [u, w, θ]`, keeping the pitch-rate
//! feedback `K_q q` closed inside: `L_o = G_q K_y` with `G_q = C (sI − A + B K_q e_qᵀ)⁻¹ B` and
//! `K_y(s) = K_{x,y} − K_z / s` (3×3). `T_o` in the sense of the thesis's bandwidth discussion ("the
//! closed-loop map from reference to output") is `T_ry`.

use super::servo::ServoDesign;
use crate::analysis::numeric::dynamic;
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

type C64 = Complex<f64>;

/// Singular values of one map over the frequency grid.
#[derive(Debug, Clone, Serialize)]
pub struct MapSigma {
    /// Short name (`L_i`, `S_o`, `T_ry`, ...).
    pub name: &'static str,
    /// What it is.
    pub description: &'static str,
    /// Largest singular value at each frequency.
    pub sigma_max: Vec<f64>,
    /// Smallest singular value at each frequency.
    pub sigma_min: Vec<f64>,
}

/// Every map of Figs. 5.2–5.9 on one frequency grid.
#[derive(Debug, Clone, Serialize)]
pub struct LoopMaps {
    /// Frequencies (rad/s).
    pub frequencies: Vec<f64>,
    /// The maps, in the order of the figures.
    pub maps: Vec<MapSigma>,
}

/// Logarithmic grid of `n` points from `lo` to `hi` (rad/s).
pub fn log_grid(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.log10(), hi.log10());
    (0..n).map(|k| 10f64.powf(a + (b - a) * k as f64 / (n - 1).max(1) as f64)).collect()
}

struct Frequency {
    l_i: DMatrix<C64>,
    l_o: DMatrix<C64>,
    t_ry: DMatrix<C64>,
    t_ru: DMatrix<C64>,
    t_di: DMatrix<C64>,
}

fn cplx(m: &DMatrix<f64>) -> DMatrix<C64> {
    m.map(|v| C64::new(v, 0.0))
}

fn inv(m: DMatrix<C64>) -> DMatrix<C64> {
    m.try_inverse().unwrap_or_else(|| DMatrix::from_element(1, 1, C64::new(f64::NAN, 0.0)))
}

/// A design's matrices as the frequency responses use them, converted once per design rather than at
/// every frequency (a crossover search evaluates a map at about 190 frequencies).
struct Realisation {
    a: DMatrix<C64>,
    b: DMatrix<C64>,
    c: DMatrix<C64>,
    /// `K_x`, and `K_z C` (the integrators' gains on the measured state).
    kx: DMatrix<C64>,
    kz_c: DMatrix<C64>,
    /// `K_{x,y}` and `K_z` of the output loop.
    kxy: DMatrix<C64>,
    kz: DMatrix<C64>,
    /// `A` with the pitch-rate feedback closed.
    a_q: DMatrix<C64>,
    acl: DMatrix<C64>,
    br: DMatrix<C64>,
    bau: DMatrix<C64>,
    caug: DMatrix<C64>,
    kall: DMatrix<C64>,
}

impl Realisation {
    fn of(d: &ServoDesign) -> Realisation {
        let (a, b, c) = (dynamic(&d.plant.a), dynamic(&d.plant.b), dynamic(&d.plant.c));
        let kx = dynamic(&d.k.fixed_columns::<4>(0).into_owned());
        let kz = dynamic(&d.k.fixed_columns::<3>(4).into_owned());
        let mut a_q = a.clone();
        for i in 0..4 {
            for j in 0..3 {
                a_q[(i, 3)] -= b[(i, j)] * d.k[(j, 3)];
            }
        }
        let (acl, br) = d.closed_loop();
        let mut caug = DMatrix::<f64>::zeros(3, 7);
        caug.view_mut((0, 0), (3, 4)).copy_from(&c);
        Realisation {
            kz_c: cplx(&(&kz * &c)),
            kxy: cplx(&kx.columns(0, 3).into_owned()),
            kz: cplx(&kz),
            kx: cplx(&kx),
            a: cplx(&a),
            b: cplx(&b),
            c: cplx(&c),
            a_q: cplx(&a_q),
            acl: cplx(&acl),
            br: cplx(&br),
            bau: cplx(&dynamic(&d.b_aug)),
            caug: cplx(&caug),
            kall: cplx(&dynamic(&d.k)),
        }
    }

    /// `L_i(jω) = K_fb P_x`.
    fn l_i(&self, s: C64) -> DMatrix<C64> {
        let px = inv(DMatrix::<C64>::identity(4, 4) * s - &self.a) * &self.b;
        let kfb = &self.kx - &self.kz_c / s;
        &kfb * &px
    }

    /// `L_o(jω) = G_q K_y`: the output loop at `y` with the q feedback closed.
    fn l_o(&self, s: C64) -> DMatrix<C64> {
        let g_q = &self.c * inv(DMatrix::<C64>::identity(4, 4) * s - &self.a_q) * &self.b;
        g_q * (&self.kxy - &self.kz / s)
    }

    /// `(T_ry, T_ru, T_di)` at `s`.
    fn closed(&self, s: C64) -> (DMatrix<C64>, DMatrix<C64>, DMatrix<C64>) {
        let res = inv(DMatrix::<C64>::identity(7, 7) * s - &self.acl);
        let t_ry = &self.caug * &res * &self.br;
        let t_ru = -(&self.kall * &res * &self.br);
        let t_di = &self.caug * &res * &self.bau;
        (t_ry, t_ru, t_di)
    }

    fn at(&self, w: f64) -> Frequency {
        let s = C64::new(0.0, w);
        let (t_ry, t_ru, t_di) = self.closed(s);
        Frequency { l_i: self.l_i(s), l_o: self.l_o(s), t_ry, t_ru, t_di }
    }
}

fn sigma(m: &DMatrix<C64>) -> (f64, f64) {
    if m.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
        return (f64::NAN, f64::NAN);
    }
    let sv = m.clone().singular_values();
    let max = sv.iter().cloned().fold(0.0f64, f64::max);
    let min = sv.iter().cloned().fold(f64::INFINITY, f64::min);
    (max, min)
}

fn sensitivity(l: &DMatrix<C64>) -> (DMatrix<C64>, DMatrix<C64>) {
    let n = l.nrows();
    let eye = DMatrix::<C64>::identity(n, n);
    let s = inv(&eye + l);
    let t = &eye - &s;
    (s, t)
}

/// Singular values of every map of Figs. 5.2–5.9 on `freqs`.
pub fn loop_maps(d: &ServoDesign, freqs: &[f64]) -> LoopMaps {
    const NAMES: [(&str, &str); 9] = [
        ("L_o", "loop broken at the outputs [u, w, theta], q feedback closed (Fig. 5.2)"),
        ("L_i", "loop broken at the plant input (Fig. 5.3)"),
        ("S_o", "sensitivity at the outputs (Fig. 5.4)"),
        ("S_i", "sensitivity at the plant input (Fig. 5.5)"),
        ("T_o", "complementary sensitivity at the outputs (Fig. 5.6)"),
        ("T_i", "complementary sensitivity at the plant input (Fig. 5.7)"),
        ("KS", "reference to control, T_ru (Fig. 5.8)"),
        ("T_di_y", "input disturbance to output (Fig. 5.9)"),
        ("T_ry", "reference to output [u, w, theta]"),
    ];
    let mut maps: Vec<MapSigma> = NAMES
        .iter()
        .map(|&(name, description)| MapSigma { name, description, sigma_max: Vec::new(), sigma_min: Vec::new() })
        .collect();
    let r = Realisation::of(d);
    for &w in freqs {
        let f = r.at(w);
        let (s_o, t_o) = sensitivity(&f.l_o);
        let (s_i, t_i) = sensitivity(&f.l_i);
        for (m, mat) in maps.iter_mut().zip([&f.l_o, &f.l_i, &s_o, &s_i, &t_o, &t_i, &f.t_ru, &f.t_di, &f.t_ry]) {
            let (hi, lo) = sigma(mat);
            m.sigma_max.push(hi);
            m.sigma_min.push(lo);
        }
    }
    LoopMaps { frequencies: freqs.to_vec(), maps }
}

/// The highest frequency at which `g(ω)` crosses `level` from above, refined by bisection in `log ω`.
fn last_crossing(g: impl Fn(f64) -> f64, level: f64) -> Option<f64> {
    let grid = log_grid(1e-2, 1e5, 141);
    // Each grid value once (a singular value decomposition of the loop at that frequency).
    let values: Vec<f64> = grid.iter().map(|&w| g(w)).collect();
    let mut found = None;
    for k in 1..grid.len() {
        if values[k - 1] >= level && values[k] < level {
            found = Some((grid[k - 1], grid[k]));
        }
    }
    let (mut lo, mut hi) = found?;
    for _ in 0..50 {
        let mid = (lo * hi).sqrt();
        if g(mid) >= level {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some((lo * hi).sqrt())
}

/// Crossover of `σ_max(L_i)` (rad/s): Table 5.1's "L_u ω_c".
pub fn input_crossover(d: &ServoDesign) -> Option<f64> {
    let r = Realisation::of(d);
    last_crossing(|w| sigma(&r.l_i(C64::new(0.0, w))).0, 1.0)
}

/// Crossover of `σ_max(L_o)` (rad/s).
pub fn output_crossover(d: &ServoDesign) -> Option<f64> {
    let r = Realisation::of(d);
    last_crossing(|w| sigma(&r.l_o(C64::new(0.0, w))).0, 1.0)
}

/// Bandwidth of the complementary sensitivity at the outputs: where `σ_max(T_o)` falls below `1/√2`.
pub fn output_bandwidth(d: &ServoDesign) -> Option<f64> {
    let r = Realisation::of(d);
    last_crossing(
        |w| {
            let (_, t) = sensitivity(&r.l_o(C64::new(0.0, w)));
            sigma(&t).0
        },
        std::f64::consts::FRAC_1_SQRT_2,
    )
}

/// Bandwidth of the reference-to-output map: where `σ_max(T_ry)` falls below `1/√2` (rad/s).
pub fn closed_loop_bandwidth(d: &ServoDesign) -> Option<f64> {
    let r = Realisation::of(d);
    last_crossing(|w| sigma(&r.closed(C64::new(0.0, w)).0).0, std::f64::consts::FRAC_1_SQRT_2)
}

/// 2 % settling time (s) of the unit step responses `r_i → y_i`, the largest over the three channels,
/// from the exact discretisation of the linear closed loop (2 ms steps, 30 s horizon; `None` if a
/// response has not settled by then).
pub fn settling_time(d: &ServoDesign) -> Option<f64> {
    let (acl, br) = d.closed_loop();
    let dt = 2e-3;
    let mut big = DMatrix::<f64>::zeros(10, 10);
    big.view_mut((0, 0), (7, 7)).copy_from(&(&acl * dt));
    big.view_mut((0, 7), (7, 3)).copy_from(&(&br * dt));
    let e = big.exp();
    let phi = e.view((0, 0), (7, 7)).into_owned();
    let gam = e.view((0, 7), (7, 3)).into_owned();
    let steps = 15_000;
    let mut worst = 0.0f64;
    for ch in 0..3 {
        let mut x = nalgebra::DVector::<f64>::zeros(7);
        let mut r = nalgebra::DVector::<f64>::zeros(3);
        r[ch] = 1.0;
        let mut last_out = 0usize;
        for k in 1..=steps {
            x = &phi * &x + &gam * &r;
            let y = x[ch];
            if !y.is_finite() {
                return None;
            }
            if (y - 1.0).abs() > 0.02 {
                last_out = k;
            }
        }
        if last_out == steps {
            return None;
        }
        worst = worst.max(last_out as f64 * dt);
    }
    Some(worst)
}
