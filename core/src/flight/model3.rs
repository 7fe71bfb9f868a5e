//! Model 3 at work: what the drive must deliver in hover, Model 3's own hover orbit with the inner loop
//! closed, and the hierarchical closed loop (the outer beat-synchronous LQ servo of [`crate::flight::hover`] over the
//! inner flap loop).

use crate::analysis::beatmap;
use crate::analysis::numeric::central_jacobian;
use crate::control::flap_loop::{FlapLoop, State8};
use crate::error::Result;
use crate::flight::hover::{Autopilot, HoverController};
use crate::flight::law::Law;
use crate::flight::run::{run, Flown};
use crate::flight::scenario::{ClosedLoopRun, Scenario};
use crate::integrate::stepper::Stepper;
use crate::model::kinematics::wing_angles;
use crate::model::model3::{Actuator, Plant3, State3};
use crate::model::params::{Controls, Params};
use crate::model::wind::Air;
use serde::Serialize;

/// Torque and power of the flapping drive over one hover beat.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DrivePower {
    /// Largest motor torque magnitude over the beat, per wing (N m): the largest grid sample, refined
    /// between its neighbours (golden section on the continuous stroke).
    pub peak_torque: f64,
    /// Largest motor torque magnitude on the grid's samples alone, per wing (N m).
    pub peak_sampled_torque: f64,
    /// RMS motor torque, per wing (N m).
    pub rms_torque: f64,
    /// Mean mechanical power of both drives, `2⟨τ φ̇⟩` (W): what the air and the losses absorb.
    pub mean_power: f64,
    /// Mean of the positive part, `2⟨max(τ φ̇, 0)⟩` (W): what a drive that cannot recover energy supplies.
    pub positive_power: f64,
    /// Mean mechanical power of both wings' pitch actuators, `2⟨τ_α α̇⟩` (W), holding the prescribed `α(t)`.
    pub pitch_power: f64,
    /// Its positive part, `2⟨max(τ_α α̇, 0)⟩` (W).
    pub pitch_positive_power: f64,
    /// Net power of flap drives and pitch actuators, `mean_power + pitch_power` (W).
    pub net_power: f64,
}

/// What a motor must deliver to hold Model 2's exact hover stroke (the stiff-actuator limit of Model 3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DriveReport {
    /// The drive with its spring.
    pub actuator: Actuator,
    /// The wing's own flap inertia (kg m²).
    pub wing_flap_inertia: f64,
    /// The same drive with the spring removed.
    pub without_spring: DrivePower,
    /// The drive as given.
    pub with_spring: DrivePower,
    /// Positive power the spring saves (W).
    pub spring_saves: f64,
    /// Hover controls `[φ₀, α_m, α₀]` (rad) of the stroke flown.
    pub hover_controls: Controls,
}

/// The drive's torque and power along Model 2's exact hover orbit, where `φ` follows eq. 2.24 exactly:
/// inverse dynamics of Model 3's flap row at every grid point of one beat.
pub fn hover_drive(params: &Params, actuator: &Actuator, steps_per_beat: usize) -> Result<DriveReport> {
    let h = beatmap::hover(
        &crate::model::dynamics::Plant::new(*params, crate::model::dynamics::Model::M2)?,
        steps_per_beat,
    )?;
    hover_drive_from(params, actuator, &h)
}

/// [`hover_drive`] along a Model 2 exact hover the caller already has (its grid is the hover's).
pub fn hover_drive_from(params: &Params, actuator: &Actuator, h: &beatmap::ExactHover) -> Result<DriveReport> {
    let with = Plant3::new(*params, *actuator)?;
    let without = Plant3::new(*params, Actuator { stiffness: 0.0, ..*actuator })?;
    let steps_per_beat = h.map.steps_per_beat;
    let c = h.controls;
    let stroke = with.body().stroke(&c);
    let field = |t: f64, y: &[f64; 4]| with.body().rhs(t, y, &c);
    let mut stepper = Stepper::new(with.period(), steps_per_beat, h.map.start);
    let grid = stepper.grid();
    let mut states = Vec::with_capacity(steps_per_beat);
    for _ in 0..steps_per_beat {
        states.push(*stepper.state());
        stepper.step(&field)?;
    }
    // The flap torque and the pitch actuator's torque at `t` on the orbit (state from the grid point at or
    // before it), with the flap rate and the pitch rate, for the drive `p`.
    let at = |p: &Plant3, t: f64| -> Result<DriveSample> {
        // Before the beat's start is the end of the previous beat of the same periodic orbit.
        let t = if t < 0.0 { t + with.period() } else { t };
        // (A grid time's own point, whatever the last bit of `t / h`.)
        let j = ((t / grid.h() + 1e-9).floor().max(0.0) as usize).min(steps_per_beat - 1);
        let x = Stepper::at(grid, j as u64, states[j]).state_at(t, &field)?;
        let a = wing_angles(&stroke, t);
        let x6: State3 = [x[0], x[1], x[2], x[3], a.phi, a.phi_dot];
        let (tau, acc) = p.torque_for(t, &x6, a.phi_ddot, &c)?;
        Ok(DriveSample {
            tau,
            phi_dot: a.phi_dot,
            pitch: p.pitch_torque(t, &x6, a.phi_ddot, &acc, &c),
            alpha_dot: a.alpha_dot,
        })
    };
    let power = |p: &Plant3| -> Result<DrivePower> {
        let tr: Vec<_> = (0..steps_per_beat).map(|k| at(p, grid.time(k as u64))).collect::<Result<_>>()?;
        let n = tr.len() as f64;
        let mean = |g: fn(&DriveSample) -> f64| 2.0 * tr.iter().map(g).sum::<f64>() / n;
        let (k, peak_sampled_torque) =
            tr.iter().map(|p| p.tau.abs()).enumerate().fold((0, 0.0), |m, (k, v)| if v > m.1 { (k, v) } else { m });
        let (mean_power, pitch_power) = (mean(|p| p.tau * p.phi_dot), mean(|p| p.pitch * p.alpha_dot));
        let peak = |t: f64| at(p, t).map(|v| v.tau.abs());
        Ok(DrivePower {
            peak_torque: golden_max(&peak, grid.time(k as u64) - grid.h(), grid.time(k as u64) + grid.h())?
                .max(peak_sampled_torque),
            peak_sampled_torque,
            rms_torque: (tr.iter().map(|p| p.tau * p.tau).sum::<f64>() / n).sqrt(),
            mean_power,
            positive_power: mean(|p| (p.tau * p.phi_dot).max(0.0)),
            pitch_power,
            pitch_positive_power: mean(|p| (p.pitch * p.alpha_dot).max(0.0)),
            net_power: mean_power + pitch_power,
        })
    };
    let (with_spring, without_spring) = (power(&with)?, power(&without)?);
    Ok(DriveReport {
        actuator: *actuator,
        wing_flap_inertia: crate::model::model3::wing_flap_inertia(params),
        without_spring,
        with_spring,
        spring_saves: without_spring.positive_power - with_spring.positive_power,
        hover_controls: c,
    })
}

/// One instant of the hover stroke's inverse dynamics, per wing: the flap drive's torque and the flap rate,
/// the pitch actuator's torque and the pitch rate.
struct DriveSample {
    tau: f64,
    phi_dot: f64,
    pitch: f64,
    alpha_dot: f64,
}

/// The largest value of a unimodal `g` on `[a, b]` by golden-section search to `1e-9` of the interval.
fn golden_max(g: &dyn Fn(f64) -> Result<f64>, a: f64, b: f64) -> Result<f64> {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (a, b);
    let (mut x1, mut x2) = (hi - r * (hi - lo), lo + r * (hi - lo));
    let (mut g1, mut g2) = (g(x1)?, g(x2)?);
    while hi - lo > 1e-9 * (b - a) {
        if g1 > g2 {
            hi = x2;
            (x2, g2) = (x1, g1);
            x1 = hi - r * (hi - lo);
            g1 = g(x1)?;
        } else {
            lo = x1;
            (x1, g1) = (x2, g2);
            x2 = lo + r * (hi - lo);
            g2 = g(x2)?;
        }
    }
    Ok(g1.max(g2))
}

/// One beat of Model 3 with the inner loop closed, from `x0` at `t = 0`; returns the end state and the
/// beat-mean state (trapezoidal over the grid).
pub fn beat8(plant: &Plant3, lp: &FlapLoop, c: &Controls, x0: &State8, steps: usize) -> Result<(State8, State8)> {
    beat8_with(plant, lp, c, x0, steps, |_| {})
}

/// [`beat8`], showing every grid state after the start to `visit`.
fn beat8_with(
    plant: &Plant3,
    lp: &FlapLoop,
    c: &Controls,
    x0: &State8,
    steps: usize,
    visit: impl FnMut(&State8),
) -> Result<(State8, State8)> {
    crate::integrate::stepper::one_beat(
        plant.period(),
        steps,
        x0,
        &|t: f64, x: &State8| lp.rhs(plant, t, x, c, Air::STILL),
        visit,
    )
}

/// Model 3's hover: the periodic orbit of the inner-loop-closed vehicle whose beat means are
/// `u = w = 0`, `θ = 90°`, and its Floquet multipliers (outer loop open).
#[derive(Debug, Clone, Serialize)]
pub struct Hover3 {
    /// Controls `[φ₀, α_m, α₀]` (rad).
    pub controls: Controls,
    /// Orbit state at `t = 0`.
    pub start: State8,
    /// Beat-mean state.
    pub beat_mean: State8,
    /// Eigenvalues of the one-beat map, `(re, im)`, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    /// Peak-to-peak pitch rate over the beat (rad/s).
    pub q_ripple: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Solves for [`Hover3`] by Newton on the orbit and the three controls together (11 unknowns: the beat
/// map's fixed point and the three beat means), from Model 2's exact hover.
pub fn hover3(plant: &Plant3, lp: &FlapLoop, steps_per_beat: usize) -> Result<Hover3> {
    crate::model::limits::check_steps_per_beat(steps_per_beat)?;
    hover3_from(plant, lp, &beatmap::hover(plant.body(), steps_per_beat)?)
}

/// [`hover3`] from a Model 2 exact hover of `plant`'s body the caller already has (a hover controller's,
/// say); its grid is the hover's.
pub fn hover3_from(plant: &Plant3, lp: &FlapLoop, h2: &beatmap::ExactHover) -> Result<Hover3> {
    let steps_per_beat = h2.map.steps_per_beat;
    let s = h2.map.start;
    let a = wing_angles(&plant.body().stroke(&h2.controls), 0.0);
    let mut z: Vec<f64> = vec![s[0], s[1], s[2], s[3], a.phi, a.phi_dot, 0.0, 0.0];
    z.extend_from_slice(&h2.controls);
    let residual = |z: &[f64]| -> Result<Vec<f64>> {
        let x0: State8 = std::array::from_fn(|i| z[i]);
        let c = [z[8], z[9], z[10]];
        let (end, mean) = beat8(plant, lp, &c, &x0, steps_per_beat)?;
        let mut r: Vec<f64> = (0..8).map(|i| end[i] - x0[i]).collect();
        r.extend_from_slice(&[mean[0], mean[1], mean[2] - std::f64::consts::FRAC_PI_2]);
        Ok(r)
    };
    // Steps relative to each unknown's scale: the internal-model states are ~1e-5 of the angles.
    let scale = |j: usize, v: f64| if j == 6 || j == 7 { 1e-9 } else { 1e-6 * v.abs().max(1e-2) };
    let jacobian = |z: &[f64]| central_jacobian(residual, z, scale);
    let o = crate::analysis::shooting::Newton {
        max_iterations: 20,
        tolerance: 1e-11,
        accept: 1e-11,
        chord: false,
        jacobian_at_solution: false,
        singular: "Model 3's hover Jacobian is singular",
        not_converged: "Newton for Model 3's hover did not converge in 20 iterations",
    };
    let sol = crate::analysis::shooting::newton(&residual, &jacobian, crate::analysis::shooting::Root::Zero, z, &o)?;
    let z = sol.z;
    let c = [z[8], z[9], z[10]];
    let x0: State8 = std::array::from_fn(|i| z[i]);
    let (mut q_min, mut q_max) = (x0[3], x0[3]);
    let (_, mean) = beat8_with(plant, lp, &c, &x0, steps_per_beat, |x| {
        (q_min, q_max) = (q_min.min(x[3]), q_max.max(x[3]));
    })?;
    let beat = |v: &[f64]| -> Result<Vec<f64>> {
        let x: State8 = std::array::from_fn(|i| v[i]);
        Ok(beat8(plant, lp, &c, &x, steps_per_beat)?.0.to_vec())
    };
    let mono = central_jacobian(beat, &x0, scale)?;
    let mut multipliers = crate::analysis::numeric::eigenvalues(&mono)?;
    crate::analysis::numeric::sort_multipliers(&mut multipliers);
    let q_ripple = q_max - q_min;
    Ok(Hover3 { controls: c, start: x0, beat_mean: mean, multipliers, q_ripple, iterations: sol.iterations })
}

/// The hierarchical closed loop (Fig. 5.32): `controller`'s sampled outer law (designed on Model 2, which
/// is Model 3 with a perfect inner loop) observes the body state on the grid and commands `φ₀`, `α_m`,
/// `α₀`; `φ₀` becomes the inner loop's reference offset. Starts on `start`, an inner-loop-closed state
/// (Model 3's hover orbit: [`hover3`]). Samples are deviations from the controller's operating point; the
/// second result is the motor torque per wing at each kept sample (N m).
pub fn fly3(
    plant: &Plant3,
    lp: &FlapLoop,
    controller: &HoverController,
    start: &State8,
    s: &Scenario,
) -> Result<(ClosedLoopRun, Vec<f64>)> {
    let n = crate::flight::scenario::validate(s, plant.period())?;
    let mut law = Law::Sampled(Autopilot::new(controller, &s.limits, s.references)?);
    let (run, torques, _) = run3(plant, lp, &mut law, &controller.operating_point(), start, s, n)?;
    Ok((run, torques))
}

/// Model 3 with its inner loop as the sampled runner flies it: the amplitude servo's command becomes the
/// inner loop's reference amplitude; the motor torque is recorded at every kept sample.
struct Driven<'a> {
    plant: &'a Plant3,
    lp: FlapLoop,
    torques: Vec<f64>,
    /// The wind held over the current step.
    air: Air,
}

impl Flown<8> for Driven<'_> {
    fn period(&self) -> f64 {
        self.plant.period()
    }
    fn set_amplitude(&mut self, a: f64) -> Result<()> {
        self.lp.amplitude = a;
        Ok(())
    }
    fn start_step(&mut self, t: f64) {
        self.air = self.plant.body().wind_held_at(t);
    }
    fn rhs(&self, t: f64, _half: Option<usize>, x: &State8, u: &Controls) -> State8 {
        self.lp.rhs(self.plant, t, x, u, self.air)
    }
    fn sampled(&mut self, t: f64, x: &State8, u: &Controls) {
        self.torques.push(self.lp.torque(t, x, u[0]));
    }
}

/// `n` grid steps of the hierarchical loop from `start`: the run, the torques at its samples, the last state.
fn run3(
    plant: &Plant3,
    lp: &FlapLoop,
    law: &mut Law,
    op: &crate::analysis::trim::Trim,
    start: &State8,
    s: &Scenario,
    n: usize,
) -> Result<(ClosedLoopRun, Vec<f64>, State8)> {
    let torques = crate::integrate::sampled::reserve(n / s.decimate + 2)?;
    let mut flown = Driven { plant, lp: *lp, torques, air: Air::STILL };
    let (run, end) = run(&mut flown, law, op, start, s, n)?;
    Ok((run, flown.torques, end))
}

/// Floquet multipliers of the hierarchical closed loop in hover: the stacked beat map on Model 3's state
/// with the inner loop, `[u, w, θ, q, φ, φ̇, ξ₁, ξ₂]`, plus the outer servo's state, at its fixed point (no
/// command limits). The outer servo must be sampled (beat map or beat mean).
pub fn closed_loop_floquet3(
    plant: &Plant3,
    lp: &FlapLoop,
    controller: &HoverController,
    hover: &Hover3,
) -> Result<ClosedLoopFloquet3> {
    let n = controller.hover.map.steps_per_beat;
    let period = plant.period();
    let wide = crate::flight::scenario::ControlLimits { lower: [-10.0; 3], upper: [10.0; 3] };
    let flight = Scenario { steps_per_beat: n, decimate: n, limits: wide, ..Scenario::step([0.0; 3], period) };
    let template = Autopilot::new(controller, &wide, [0.0; 3])?;
    let op = controller.operating_point();
    let map = |v: &[f64]| -> Result<Vec<f64>> {
        let mut ap = template.clone();
        ap.set_core_state(&v[8..]);
        ap.start_interval();
        let x0: State8 = std::array::from_fn(|i| v[i]);
        let mut law = Law::Sampled(ap);
        let (run, _, end) = run3(plant, lp, &mut law, &op, &x0, &flight, n)?;
        if let Some(e) = run.diverged {
            return Err(e);
        }
        let mut out = end.to_vec();
        out.extend(law.core_state());
        Ok(out)
    };
    let mut v = hover.start.to_vec();
    v.extend(template.core_state());
    let (v, multipliers) = crate::flight::hover::fixed_point_multipliers(&map, v)?;
    let spectral_radius = multipliers.first().map_or(0.0, |m| m.0.hypot(m.1));
    Ok(ClosedLoopFloquet3 {
        dimension: v.len(),
        multipliers,
        spectral_radius,
        orbit_start: std::array::from_fn(|i| v[i]),
    })
}

/// The hierarchical closed loop's Floquet multipliers at hover.
#[derive(Debug, Clone, Serialize)]
pub struct ClosedLoopFloquet3 {
    /// Dimension of the stacked beat map.
    pub dimension: usize,
    /// Multipliers `(re, im)`, largest modulus first.
    pub multipliers: Vec<(f64, f64)>,
    /// Largest modulus: below 1 the closed loop is asymptotically stable.
    pub spectral_radius: f64,
    /// Model 3's state (with the inner loop) at mid-downstroke on the closed-loop orbit.
    pub orbit_start: State8,
}

/// The stiff-drive limit: the first-harmonic amplitude (relative) and phase (deg) error of `φ` against
/// its reference over one beat of the orbit from `x0` at controls `c`.
pub fn tracking_error(plant: &Plant3, lp: &FlapLoop, c: &Controls, x0: &State8, steps: usize) -> Result<(f64, f64)> {
    let mut s = Stepper::new(plant.period(), steps, *x0);
    let (mut re, mut im, mut rre, mut rim) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..steps {
        let t = s.time();
        let (sn, cs) = (lp.omega * t).sin_cos();
        let phi = s.state()[4];
        let r = lp.reference(t, c[0])[0];
        re += phi * cs;
        im += phi * sn;
        rre += r * cs;
        rim += r * sn;
        s.step(&|t, x| lp.rhs(plant, t, x, c, Air::STILL))?;
    }
    let (a, ar) = (re.hypot(im), rre.hypot(rim));
    let dphase = (im.atan2(re) - rim.atan2(rre)).to_degrees();
    let dphase = (dphase + 180.0).rem_euclid(360.0) - 180.0;
    Ok(((a - ar) / ar, dphase))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::{Model, Plant};

    /// The energy balance of the hover stroke: what the flap drives and the pitch actuators put in over a
    /// beat is what the air takes out at the wings' centres of pressure plus the drive's loss, `2B⟨φ̇²⟩`,
    /// less gravity's work, `g⟨P_z⟩` (the orbit's beat mean is hover in body axes; in earth axes it drifts a
    /// little); the kinetic energies and the spring's energy return each beat. An independent check of the
    /// pitch torque, which enters only through its power.
    #[test]
    fn the_drives_and_pitch_actuators_supply_what_the_air_and_the_loss_take() {
        let params = Params::default();
        let m2 = Plant::new(params, Model::M2).unwrap();
        let act = Actuator::default_for(&params).unwrap();
        // The balance holds for the continuous orbit; on the RK4 grid it closes as the step shrinks.
        let mut gaps = Vec::new();
        for n in [100, 200, 400] {
            let h = beatmap::hover(&m2, n).unwrap();
            let r = hover_drive_from(&params, &act, &h).unwrap();
            let stroke = m2.stroke(&h.controls);
            let mut stepper = Stepper::new(m2.period(), n, h.map.start);
            let (mut air, mut loss, mut gravity) = (0.0, 0.0, 0.0);
            for _ in 0..n {
                let (t, x) = (stepper.time(), *stepper.state());
                let a = wing_angles(&stroke, t);
                let f = m2.frame(&a);
                let (force, _) = m2.wing.right_wing_force(x[0], x[1], x[3], &f, &a).unwrap();
                let (ux, uz) = m2.wing.chord_plane_velocity(x[0], x[1], x[3], &f, &a);
                // F lies in the chord plane (x', z_sp); the air takes −F·V from each wing.
                air -= 2.0 * (force.dot(&f.ex1) * ux + force.dot(&f.ez) * uz) / n as f64;
                loss += 2.0 * act.damping * a.phi_dot * a.phi_dot / n as f64;
                gravity += params.vehicle.gravity * m2.momentum(t, &x, &h.controls).0[1] / n as f64;
                stepper.step(&|t, y| m2.rhs(t, y, &h.controls)).unwrap();
            }
            let p = r.without_spring;
            let input = p.mean_power + p.pitch_power;
            println!(
                "{n} steps: input {input:.7} W (flap {:.7}, pitch {:.7}); air {air:.7} W + loss {loss:.7} W - gravity {gravity:.3e} W",
                p.mean_power, p.pitch_power
            );
            assert_eq!(p.net_power, input);
            assert!((r.with_spring.net_power - input).abs() < 1e-12, "the spring stores, it does not dissipate");
            gaps.push((input - air - loss + gravity).abs() / input);
        }
        println!("relative gaps {gaps:?}");
        assert!(gaps[2] < 1e-5 && gaps[1] / gaps[2] > 10.0, "{gaps:?}");
    }
}
