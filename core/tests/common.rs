//! Shared helpers for the integration tests.
#![allow(dead_code)]

use hawkmoth::analysis::averaging::Averaged;
use hawkmoth::analysis::linearize::{linearize, StateSpace};
use hawkmoth::analysis::trim::{trim, Trim};
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;

pub fn plant(model: Model) -> Plant {
    Plant::new(Params::default(), model).unwrap()
}

pub fn hover(model: Model) -> (Averaged, Trim, StateSpace) {
    let avg = Averaged::first(plant(model));
    let t = trim(&avg, 0.0).unwrap();
    let ss = linearize(&avg, &t);
    (avg, t, ss)
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// An independent shooting solver and periodic trim, kept to check the library's (`beatmap::orbit`,
/// `beatmap::exact_hover`) against: Newton with a monodromy matrix of its own on every iterate, and the
/// hover trim by Newton on whole orbits with a finite-difference Jacobian in the controls.
pub mod independent {
    use hawkmoth::analysis::floquet::PeriodicOrbit;
    use hawkmoth::analysis::numeric::Pole;
    use hawkmoth::model::dynamics::{validate_state, Plant, State};
    use hawkmoth::model::params::Controls;
    use hawkmoth::{Error, Result};
    use nalgebra::Matrix4;

    fn flow(plant: &Plant, c: &Controls, x0: &State, steps: usize, each: impl FnMut(&State)) -> Result<State> {
        hawkmoth::analysis::beatmap::beat_with(plant, c, x0, steps, each).map(|(end, _)| end)
    }

    fn monodromy(plant: &Plant, c: &Controls, x: &State, steps: usize) -> Result<Matrix4<f64>> {
        let mut m = Matrix4::zeros();
        for j in 0..4 {
            let d = 1e-6 * (1.0 + x[j].abs());
            let (mut xp, mut xm) = (*x, *x);
            xp[j] += d;
            xm[j] -= d;
            let (fp, fm) = (flow(plant, c, &xp, steps, |_| {})?, flow(plant, c, &xm, steps, |_| {})?);
            for i in 0..4 {
                m[(i, j)] = (fp[i] - fm[i]) / (2.0 * d);
            }
        }
        Ok(m)
    }

    /// Shoots for `x(T) = x(0)` from `guess` with Newton's method (RK4, `steps_per_beat` steps per beat).
    pub fn periodic_orbit(plant: &Plant, c: &Controls, guess: &State, steps_per_beat: usize) -> Result<PeriodicOrbit> {
        validate_state(guess)?;
        hawkmoth::model::limits::check_steps_per_beat(steps_per_beat)?;
        let mut x = *guess;
        for _ in 0..30 {
            let fx = flow(plant, c, &x, steps_per_beat, |_| {})?;
            let r: [f64; 4] = std::array::from_fn(|i| fx[i] - x[i]);
            let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !norm.is_finite() {
                return Err(Error::Diverged { time: plant.period(), state: fx.to_vec() });
            }
            let m = monodromy(plant, c, &x, steps_per_beat)?;
            if norm < 1e-11 {
                let mut sum = [0.0; 4];
                let (mut q_lo, mut q_hi) = (f64::MAX, f64::MIN);
                flow(plant, c, &x, steps_per_beat, |y| {
                    (0..4).for_each(|i| sum[i] += y[i]);
                    q_lo = q_lo.min(y[3]);
                    q_hi = q_hi.max(y[3]);
                })?;
                let beat_mean = sum.map(|s| s / steps_per_beat as f64);
                let t = plant.period();
                let ev = m.complex_eigenvalues();
                let multipliers: Vec<(f64, f64)> = ev.iter().map(|z| (z.re, z.im)).collect();
                let mut exponents: Vec<Pole> =
                    ev.iter().map(|z| Pole::new(z.norm().ln() / t, z.im.atan2(z.re) / t)).collect();
                hawkmoth::analysis::numeric::sort_poles(&mut exponents);
                return Ok(PeriodicOrbit {
                    start: x,
                    beat_mean,
                    q_ripple: q_hi - q_lo,
                    multipliers,
                    exponents,
                    residual: norm,
                });
            }
            let step = (m - Matrix4::identity())
                .lu()
                .solve(&nalgebra::Vector4::new(-r[0], -r[1], -r[2], -r[3]))
                .ok_or(Error::Numerical("monodromy has a multiplier at 1: no isolated periodic orbit"))?;
            for i in 0..4 {
                x[i] += step[i];
            }
        }
        Err(Error::Numerical("shooting for the periodic orbit did not converge in 30 Newton steps"))
    }

    /// Hover on the exact periodic orbit: the controls `(φ₀, α_m, α₀)` whose periodic orbit has beat-mean
    /// `u = w = 0` and `θ = θ_target`, by Newton on the shooting solution (finite-difference Jacobian),
    /// starting from `start` (e.g. the averaged trim). The counterpart of the averaged trim that does not
    /// rely on averaging.
    pub fn periodic_trim(
        plant: &Plant,
        start: &Controls,
        guess: &State,
        theta: f64,
        steps_per_beat: usize,
    ) -> Result<(Controls, PeriodicOrbit)> {
        hawkmoth::model::params::validate_controls(start)?;
        let mut c = *start;
        let mut x = *guess;
        let eval = |c: &Controls, x: &State| -> Result<(PeriodicOrbit, [f64; 3])> {
            let o = periodic_orbit(plant, c, x, steps_per_beat)?;
            let r = [o.beat_mean[0], o.beat_mean[1], o.beat_mean[2] - theta];
            Ok((o, r))
        };
        let mut residual = f64::INFINITY;
        for _ in 0..20 {
            let (o, r) = eval(&c, &x)?;
            x = o.start;
            residual = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if residual < 1e-10 {
                return Ok((c, o));
            }
            let mut j = nalgebra::Matrix3::zeros();
            for m in 0..3 {
                let h = 1e-6;
                let (mut cp, mut cm) = (c, c);
                cp[m] += h;
                cm[m] -= h;
                let (_, rp) = eval(&cp, &x)?;
                let (_, rm) = eval(&cm, &x)?;
                for i in 0..3 {
                    j[(i, m)] = (rp[i] - rm[i]) / (2.0 * h);
                }
            }
            let d = j
                .lu()
                .solve(&nalgebra::Vector3::new(-r[0], -r[1], -r[2]))
                .ok_or(Error::Numerical("singular periodic-trim Jacobian"))?;
            c = std::array::from_fn(|i| c[i] + d[i]);
            hawkmoth::model::params::validate_controls(&c)?;
        }
        Err(Error::TrimNotConverged { iterations: 20, residual })
    }
}
