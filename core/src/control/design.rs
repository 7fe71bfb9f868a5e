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

use super::loops::input_crossover;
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
        // Converged: the values agree, or the simplex has shrunk to a point.
        let size = simplex[1..]
            .iter()
            .flat_map(|p| p.0.iter().zip(&simplex[0].0).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        if (simplex[N].1 - simplex[0].1).abs() < 1e-12 || size < 1e-9 {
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

/// Scales `R` until the input crossover is `target` (rad/s): a secant search in `log ρ` carried to the
/// last bits (`|ln(ω_c/target)| < 1e-11`), so that the design is a function of the weights and not of the
/// search's path; refused if it ends more than 0.5 % away.
pub fn match_crossover(ss: &StateSpace, w: &Weights, target: f64) -> Result<ServoDesign> {
    if !(target.is_finite() && target > 0.0) {
        return Err(Error::Unreachable(format!("input crossover {target} rad/s must be finite and > 0")));
    }
    let wc = |lr: f64| -> Result<(ServoDesign, f64)> {
        let d = design_servo(ss, &scaled(w, lr))?;
        let c = input_crossover(&d).ok_or_else(|| Error::Unreachable("no input crossover".into()))?;
        Ok((d, (c / target).ln()))
    };
    let (mut x0, mut x1) = (0.0, 0.3);
    let (mut d0, mut g0) = wc(x0)?;
    let (mut d1, mut g1) = wc(x1)?;
    for _ in 0..60 {
        if g1.abs() < 1e-11 || x1 == x0 {
            break;
        }
        let slope = if (g1 - g0).abs() > 1e-14 { (g1 - g0) / (x1 - x0) } else { -1.15 };
        let next = (x1 - g1 / slope).clamp(x1 - 3.0, x1 + 3.0);
        if !(-12.0..12.0).contains(&next) {
            break;
        }
        let (dn, gn) = wc(next)?;
        (x0, d0, g0) = (x1, d1, g1);
        (x1, d1, g1) = (next, dn, gn);
    }
    // The better of the last two points (the search may stop on a step that lost ground).
    let (d, g) = if g0.abs() < g1.abs() { (d0, g0) } else { (d1, g1) };
    if g.abs() < 5e-3 {
        return Ok(d);
    }
    Err(Error::Unreachable(format!("no control weighting reaches an input crossover of {target} rad/s")))
}

/// Default settling-time bound of the search (s).
pub const SETTLING_BOUND: f64 = 3.2;

/// The smallest decay rate `−Re p` of the closed-loop poles (1/s).
fn slowest_decay(d: &ServoDesign) -> f64 {
    d.closed_loop_poles.iter().map(|p| -p.re).fold(f64::INFINITY, f64::min)
}

/// The settling time the search holds to its bound: the time the envelope of the slowest closed-loop mode
/// takes to fall to 2 %, `ln 50 / σ` with `σ` the smallest decay rate (infinite for a loop that does not
/// decay). Unlike the 2 % settling time of the simulated step response, which jumps where a peak of the
/// response crosses the band, it moves continuously with the weights.
pub fn envelope_settling_time(d: &ServoDesign) -> f64 {
    let sigma = slowest_decay(d);
    if sigma > 0.0 {
        50f64.ln() / sigma
    } else {
        f64::INFINITY
    }
}

/// Weight of the tie-break in the search's objective, per 1/s of the slowest decay rate (counted up to
/// 10/s): among designs of equal minimum damping (it caps at 1 where every pole is real), the one that
/// settles fastest.
const TIE_BREAK: f64 = 1e-3;

/// What the weight search minimises: minus the minimum damping (capped at 1), minus the tie-break, plus
/// an exact penalty on an envelope settling time beyond `bound`. Continuous in the weights, so that its
/// optimum moves continuously with the model.
fn objective(d: &ServoDesign, bound: f64) -> f64 {
    -d.min_damping().min(1.0) - TIE_BREAK * slowest_decay(d).min(10.0)
        + 10.0 * (envelope_settling_time(d) - bound).max(0.0)
}

/// The best-damped design at `target` input crossover whose envelope settling time
/// ([`envelope_settling_time`]) is within [`SETTLING_BOUND`], over the pitch and integrator weights, the
/// others those of `start`. Fails if its minimum damping stays below `min_damping`.
pub fn design_for_crossover(ss: &StateSpace, start: &Weights, target: f64, min_damping: f64) -> Result<ServoDesign> {
    let d = best_for_crossover(ss, start, target)?;
    if d.min_damping() < min_damping {
        return Err(Error::Unreachable(format!(
            "at an input crossover of {target} rad/s the best minimum damping found is {:.3} < {min_damping}",
            d.min_damping()
        )));
    }
    Ok(d)
}

/// The weights searched (`Q`'s pitch and three integrator entries), in `log₁₀`.
const SEARCHED: [usize; 4] = [2, 4, 5, 6];

/// The global grid of the search: every combination of these `log₁₀` weights.
const GRID: [f64; 5] = [-1.0, 0.5, 2.0, 3.5, 5.0];

/// How many of the best grid points a local search starts from.
const STARTS: usize = 4;

/// [`design_for_crossover`] without the final damping check: the best design found, whatever its damping.
///
/// A global search, then a local polish: the objective (`objective`) on the 5⁴ grid of `GRID` weights
/// (on the machine's cores; the values do not depend on how many), Nelder–Mead from the `STARTS` best
/// grid points, and again from the best of those with a finer simplex. Every step is deterministic and
/// ties go to the earlier point, so one model gives one design.
pub fn best_for_crossover(ss: &StateSpace, start: &Weights, target: f64) -> Result<ServoDesign> {
    start.validate()?;
    let base = match_crossover(ss, start, target)?;
    let weights_at = |x: &[f64; 4]| {
        let mut w = base.weights;
        for (k, &i) in SEARCHED.iter().enumerate() {
            w.q[i] = 10f64.powf(x[k].clamp(-6.0, 8.0));
        }
        w
    };
    let cost = |x: &[f64; 4]| match match_crossover(ss, &weights_at(x), target) {
        Ok(d) => objective(&d, SETTLING_BOUND),
        Err(_) => 1e4,
    };
    let n = GRID.len();
    let grid: Vec<[f64; 4]> = (0..n.pow(4)).map(|k| std::array::from_fn(|j| GRID[(k / n.pow(j as u32)) % n])).collect();
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get());
    let values = crate::parallel::map(&grid, threads, cost, &|_, _| {});
    let mut order: Vec<usize> = (0..grid.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]).then(a.cmp(&b)));
    let mut best = (grid[order[0]], values[order[0]]);
    for &k in order.iter().take(STARTS) {
        let found = nelder_mead(cost, grid[k], 0.5, 120);
        if found.1 < best.1 {
            best = found;
        }
    }
    let polished = nelder_mead(cost, best.0, 0.02, 300);
    if polished.1 < best.1 {
        best = polished;
    }
    match_crossover(ss, &weights_at(&best.0), target)
}
