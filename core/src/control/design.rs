//! Weight search for design families (Tables 5.1, 5.4): for a requested input crossover, the diagonal
//! weights that maximise the smallest closed-loop damping, and a refusal when no weights reach the
//! required minimum damping.
//!
//! The search is two-level. Inside, the control weights are scaled by one factor `ρ` (`R = ρ R₀`) until
//! the crossover of `σ_max(L_i)` meets the request (a secant search in `log ρ`: the crossover falls
//! roughly as `ρ^{-1/2}`). Outside, Nelder–Mead moves the pitch and integrator weights (in `log₁₀`) to
//! maximise the minimum damping while the 2 % settling time stays within a bound (3.2 s by default, the
//! thesis's Table 5.1 settles in 3.0–3.15 s): damping alone is maximised by integrators so slow that the
//! loop never settles, and speed alone by designs sitting on the damping floor.

use super::loops::{input_crossover, settling_time};
use super::servo::{design_servo, ServoDesign, Weights};
use crate::analysis::linearize::StateSpace;
use crate::error::{Error, Result};

/// Minimises `f` from `x0` by Nelder–Mead with initial steps `step`; returns the best point and value.
pub fn nelder_mead<const N: usize>(
    f: impl Fn(&[f64; N]) -> f64,
    x0: [f64; N],
    step: f64,
    iterations: usize,
) -> ([f64; N], f64) {
    let mut simplex: Vec<([f64; N], f64)> = (0..=N)
        .map(|k| {
            let mut x = x0;
            if k > 0 {
                x[k - 1] += step;
            }
            (x, f(&x))
        })
        .collect();
    for _ in 0..iterations {
        simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
        if (simplex[N].1 - simplex[0].1).abs() < 1e-9 {
            break;
        }
        let centroid: [f64; N] = std::array::from_fn(|i| simplex[..N].iter().map(|p| p.0[i]).sum::<f64>() / N as f64);
        let along = |t: f64| -> [f64; N] { std::array::from_fn(|i| centroid[i] + t * (simplex[N].0[i] - centroid[i])) };
        let xr = along(-1.0);
        let fr = f(&xr);
        if fr < simplex[0].1 {
            let xe = along(-2.0);
            let fe = f(&xe);
            simplex[N] = if fe < fr { (xe, fe) } else { (xr, fr) };
        } else if fr < simplex[N - 1].1 {
            simplex[N] = (xr, fr);
        } else {
            let xc = along(0.5);
            let fc = f(&xc);
            if fc < simplex[N].1 {
                simplex[N] = (xc, fc);
            } else {
                let best = simplex[0].0;
                for p in simplex.iter_mut().skip(1) {
                    p.0 = std::array::from_fn(|i| best[i] + 0.5 * (p.0[i] - best[i]));
                    p.1 = f(&p.0);
                }
            }
        }
    }
    simplex.sort_by(|a, b| a.1.total_cmp(&b.1));
    simplex[0]
}

fn scaled(w: &Weights, log_rho: f64) -> Weights {
    let rho = 10f64.powf(log_rho);
    Weights { q: w.q, r: w.r.map(|v| v * rho) }
}

/// Scales `R` until the input crossover is `target` (rad/s, within 0.5 %).
pub fn match_crossover(ss: &StateSpace, w: &Weights, target: f64) -> Result<ServoDesign> {
    if !(target.is_finite() && target > 0.0) {
        return Err(Error::Unreachable(format!("input crossover {target} rad/s must be finite and > 0")));
    }
    let wc = |lr: f64| -> Result<(ServoDesign, f64)> {
        let d = design_servo(ss, &scaled(w, lr))?;
        let c = input_crossover(&d).ok_or_else(|| Error::Unreachable("no input crossover".into()))?;
        Ok((d, c))
    };
    let (mut x0, mut x1) = (0.0, 0.3);
    let (mut d, mut c0) = wc(x0)?;
    let (_, mut c1) = wc(x1)?;
    for _ in 0..40 {
        if (c0 / target - 1.0).abs() < 5e-3 {
            return Ok(d);
        }
        let g0 = (c0 / target).ln();
        let g1 = (c1 / target).ln();
        let slope = if (g1 - g0).abs() > 1e-12 { (g1 - g0) / (x1 - x0) } else { -1.15 };
        let next = (x1 - g1 / slope).clamp(x1 - 3.0, x1 + 3.0);
        if !(-12.0..12.0).contains(&next) {
            break;
        }
        x0 = x1;
        c0 = c1;
        x1 = next;
        let (dn, cn) = wc(x1)?;
        d = dn;
        c1 = cn;
        std::mem::swap(&mut c0, &mut c1);
        std::mem::swap(&mut x0, &mut x1);
    }
    if (c0 / target - 1.0).abs() < 5e-3 {
        return Ok(d);
    }
    Err(Error::Unreachable(format!("no control weighting reaches an input crossover of {target} rad/s")))
}

/// Default settling-time bound of the search (s).
pub const SETTLING_BOUND: f64 = 3.2;

/// The best-damped design at `target` input crossover that settles within [`SETTLING_BOUND`], over the
/// pitch and integrator weights, starting from `start`. Fails if its minimum damping stays below
/// `min_damping`.
pub fn design_for_crossover(ss: &StateSpace, start: &Weights, target: f64, min_damping: f64) -> Result<ServoDesign> {
    let d = best_for_crossover(ss, start, target, min_damping)?;
    if d.min_damping() < min_damping {
        return Err(Error::Unreachable(format!(
            "at an input crossover of {target} rad/s the best minimum damping found is {:.3} < {min_damping}",
            d.min_damping()
        )));
    }
    Ok(d)
}

/// [`design_for_crossover`] without the final damping check: the best design found, whatever its damping.
pub fn best_for_crossover(ss: &StateSpace, start: &Weights, target: f64, min_damping: f64) -> Result<ServoDesign> {
    start.validate()?;
    let base = match_crossover(ss, start, target)?;
    let idx = [2usize, 4, 5, 6];
    let x0: [f64; 4] = idx.map(|i| start.q[i].max(1e-12).log10());
    let weights_at = |x: &[f64; 4]| {
        let mut w = base.weights;
        for (k, &i) in idx.iter().enumerate() {
            w.q[i] = 10f64.powf(x[k].clamp(-6.0, 8.0));
        }
        w
    };
    let score = |d: &ServoDesign| {
        let z = d.min_damping();
        match settling_time(d) {
            Some(ts) => -z.min(1.0) + 10.0 * (ts - SETTLING_BOUND).max(0.0) + 100.0 * (min_damping - z).max(0.0),
            None => 1e3,
        }
    };
    let cost = |x: &[f64; 4]| match match_crossover(ss, &weights_at(x), target) {
        Ok(d) => score(&d),
        Err(_) => 1e4,
    };
    let (best, _) = nelder_mead(cost, x0, 0.5, 60);
    let d = match_crossover(ss, &weights_at(&best), target)?;
    Ok(if score(&d) <= score(&base) { d } else { base })
}
