//! The classical RK4 step every stepper takes, and adaptive Dormand–Prince 5(4) to check it.
//!
//! Simulations of the time-periodic model use a whole number of RK4 steps per wing beat, so step boundaries
//! fall on the same wing phases in every beat ([`crate::integrate::stepper`]).

use crate::error::{Error, Result};
use crate::model::grid_field::GridField;

/// One classical RK4 step of `ẋ = f(t, x)`.
#[inline]
pub fn rk4_step<const N: usize>(f: &impl Fn(f64, &[f64; N]) -> [f64; N], t: f64, x: &[f64; N], h: f64) -> [f64; N] {
    rk4_step_on(f, t, x, h, None)
}

/// [`rk4_step`] of a [`GridField`], its three stage times' half-step indices (start, middle, end) given for a
/// step on the grid. Always inlined, so that a caller compiled for wider vector instructions (the batch
/// lanes) steps with them.
#[inline(always)]
pub fn rk4_step_on<const N: usize>(
    f: &impl GridField<N>,
    t: f64,
    x: &[f64; N],
    h: f64,
    halves: Option<[usize; 3]>,
) -> [f64; N] {
    let [a, m, b] = halves.map_or([None; 3], |i| i.map(Some));
    // Loops rather than `array::from_fn`, whose closures the compiler may keep out of line (and so out of
    // a caller's wider vector instructions).
    let along = |k: &[f64; N], by: f64| {
        let mut y = *x;
        for i in 0..N {
            y[i] = x[i] + by * k[i];
        }
        y
    };
    let k1 = f.at(t, a, x);
    let k2 = f.at(t + 0.5 * h, m, &along(&k1, 0.5 * h));
    let k3 = f.at(t + 0.5 * h, m, &along(&k2, 0.5 * h));
    let k4 = f.at(t + h, b, &along(&k3, h));
    let mut next = *x;
    for i in 0..N {
        next[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    next
}

/// Tolerances and limits of the adaptive integrator.
#[derive(Debug, Clone, Copy)]
pub struct Tolerance {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step (s).
    pub max_step: f64,
    /// Most steps before giving up.
    pub max_steps: usize,
}

/// Adaptive Dormand–Prince 5(4) from `t0` to `t1`; returns the state at `t1` and the steps taken.
pub fn dopri5<const N: usize>(
    f: &impl Fn(f64, &[f64; N]) -> [f64; N],
    t0: f64,
    x0: &[f64; N],
    t1: f64,
    tol: Tolerance,
) -> Result<([f64; N], usize)> {
    const C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];
    const A: [[f64; 6]; 7] = [
        [0.0; 6],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0, 0.0],
        [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0],
    ];
    const B5: [f64; 7] = [35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0, 0.0];
    const B4: [f64; 7] =
        [5179.0 / 57600.0, 0.0, 7571.0 / 16695.0, 393.0 / 640.0, -92097.0 / 339200.0, 187.0 / 2100.0, 1.0 / 40.0];
    let mut t = t0;
    let mut x = *x0;
    let mut h = (tol.max_step).min((t1 - t0).abs()).max(1e-12);
    let mut steps = 0;
    let mut k = [[0.0; N]; 7];
    while t < t1 {
        if steps >= tol.max_steps {
            return Err(Error::BadSetting {
                name: "max_steps",
                value: steps as f64,
                expected: "dopri5 needed more steps",
            });
        }
        h = h.min(t1 - t);
        k[0] = f(t, &x);
        for s in 1..7 {
            let xs: [f64; N] = std::array::from_fn(|i| x[i] + h * (0..s).map(|j| A[s][j] * k[j][i]).sum::<f64>());
            k[s] = f(t + C[s] * h, &xs);
        }
        let x5: [f64; N] = std::array::from_fn(|i| x[i] + h * (0..7).map(|j| B5[j] * k[j][i]).sum::<f64>());
        let err = (0..N)
            .map(|i| {
                let e = h * (0..7).map(|j| (B5[j] - B4[j]) * k[j][i]).sum::<f64>();
                let sc = tol.atol + tol.rtol * x[i].abs().max(x5[i].abs());
                (e / sc).powi(2)
            })
            .sum::<f64>()
            / N as f64;
        let err = err.sqrt();
        if !err.is_finite() {
            return Err(Error::Diverged { time: t, state: x.to_vec() });
        }
        if err <= 1.0 {
            t += h;
            x = x5;
            steps += 1;
        }
        let factor = if err == 0.0 { 5.0 } else { (0.9 * err.powf(-0.2)).clamp(0.2, 5.0) };
        h = (h * factor).min(tol.max_step);
    }
    Ok((x, steps))
}
