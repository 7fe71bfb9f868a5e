//! The one closed-loop runner: any plant (`Flown`) under any control law ([`Law`]) on the RK4 grid,
//! recording samples, saturation and the final mean the same way for every model and fidelity.
//!
//! At each grid point the law observes the state and returns the command held over the step ([`Law::update`]) (the
//! continuous servo updated per stage recomputes it at every stage instead: `PerStage` makes its
//! integrators states of the integrated system). Saturation counts a step whose command at its start is
//! on a limit. A run that leaves the model's domain, or pitches more than 90° from the operating point,
//! stops and reports when and where.

use crate::analysis::averaging::Averaged;
use crate::analysis::linearize::StateSpace;
use crate::analysis::trim::Trim;
use crate::control::ServoDesign;
use crate::error::Result;
use crate::flight::controller::AMPLITUDE_LIMITS;
use crate::flight::fidelity::Fidelity;
use crate::flight::law::{Continuous, Law};
use crate::flight::scenario::{
    integrator_rate, servo_command, upright, validate, ClosedLoopRun, ClosedLoopSample, ControlUpdate, FinalMean,
    Saturation, Scenario,
};
use crate::integrate::stepper::{Grid, Stepper};
use crate::model::dynamics::{Plant, State};
use crate::model::params::Controls;
use crate::model::phase::PhaseCache;
use crate::model::wind::Air;

/// What a closed loop flies: a vector field of `N` states (the body's first) under the held command, and
/// what follows the amplitude servo's commanded flap amplitude.
pub(crate) trait Flown<const N: usize> {
    /// Wing-beat period (s).
    fn period(&self) -> f64;
    /// Which model integrates.
    fn fidelity(&self) -> Fidelity {
        Fidelity::Periodic
    }
    /// The commanded flap amplitude `φ_m` (rad) from now on; an error ends the run.
    fn set_amplitude(&mut self, _a: f64) -> Result<()> {
        Err(crate::Error::Setting { name: "feedback", expected: "a flap amplitude servo on a periodic model" })
    }
    /// A step starts at `t`: the time-varying wind it holds is sampled now ([`Plant::with_wind`]).
    fn start_step(&mut self, _t: f64) {}
    /// `ẋ = f(t, x)` under the held command `u`; `half` is the stage's half-step index within the beat
    /// ([`crate::model::grid_field::GridField`]).
    fn rhs(&self, t: f64, half: Option<usize>, x: &[f64; N], u: &Controls) -> [f64; N];
    /// Called with every kept sample (for outputs beyond the state).
    fn sampled(&mut self, _t: f64, _x: &[f64; N], _u: &Controls) {}
}

/// Model 1 or 2, time-periodic, through the phase cache of its grid, in the plant's time-varying wind held
/// over each step; the amplitude servo changes the stroke's `φ_m`, so the plant flown is rebuilt when it does.
pub(crate) struct Stroked<'a> {
    plant: &'a Plant,
    flown: Option<(f64, Plant)>,
    /// The grid step, and the kinematics per phase of the stroke flown.
    h: f64,
    cache: PhaseCache,
    /// The wind held over the current step.
    air: Air,
}

impl<'a> Stroked<'a> {
    /// `plant` on the grid of `steps_per_beat`.
    pub(crate) fn new(plant: &'a Plant, steps_per_beat: usize) -> Self {
        let h = plant.period() / steps_per_beat as f64;
        Stroked { plant, flown: None, h, cache: PhaseCache::new(), air: Air::STILL }
    }
}

impl Flown<4> for Stroked<'_> {
    fn period(&self) -> f64 {
        self.plant.period()
    }
    fn set_amplitude(&mut self, a: f64) -> Result<()> {
        if self.flown.as_ref().is_none_or(|(b, _)| *b != a) {
            self.flown = Some((a, self.plant.with_flap_amplitude(a)?));
        }
        Ok(())
    }
    fn start_step(&mut self, t: f64) {
        self.air = self.plant.wind_held_at(t);
    }
    #[inline]
    fn rhs(&self, t: f64, half: Option<usize>, x: &State, u: &Controls) -> State {
        self.flown.as_ref().map_or(self.plant, |(_, p)| p).rhs_cached_in(&self.cache, self.h, t, half, x, u, self.air)
    }
}

/// The averaged model.
struct AveragedField<'a>(&'a Averaged);

impl Flown<4> for AveragedField<'_> {
    fn period(&self) -> f64 {
        self.0.plant().period()
    }
    fn fidelity(&self) -> Fidelity {
        Fidelity::Averaged
    }
    #[inline]
    fn rhs(&self, _t: f64, _half: Option<usize>, x: &State, u: &Controls) -> State {
        self.0.rhs(x, u)
    }
}

/// The linearisation, in absolute state and controls.
struct LinearField<'a> {
    ss: &'a StateSpace,
    period: f64,
}

impl Flown<4> for LinearField<'_> {
    fn period(&self) -> f64 {
        self.period
    }
    fn fidelity(&self) -> Fidelity {
        Fidelity::Linear
    }
    #[inline]
    fn rhs(&self, _t: f64, _half: Option<usize>, x: &State, u: &Controls) -> State {
        let op = &self.ss.operating_point;
        let dx: State = std::array::from_fn(|i| x[i] - op.state[i]);
        let du: Controls = std::array::from_fn(|i| u[i] - op.controls[i]);
        self.ss.rhs(&dx, &du)
    }
}

/// A body plant closed by the continuous servo updated at every RK4 stage: the state `[x, z]`, the command
/// recomputed from it at every stage (the held one is ignored), the integrators integrated with the plant.
pub(crate) struct PerStage<P> {
    plant: P,
    servo: Continuous,
}

impl<P: Flown<4>> Flown<7> for PerStage<P> {
    fn period(&self) -> f64 {
        self.plant.period()
    }
    fn fidelity(&self) -> Fidelity {
        self.plant.fidelity()
    }
    fn start_step(&mut self, t: f64) {
        self.plant.start_step(t);
    }
    #[inline]
    fn rhs(&self, t: f64, half: Option<usize>, x: &[f64; 7], _held: &Controls) -> [f64; 7] {
        let c = &self.servo;
        let (xs, z) = ([x[0], x[1], x[2], x[3]], [x[4], x[5], x[6]]);
        let (u, _) = servo_command(&c.design, &c.limits, &xs, &z);
        let f = self.plant.rhs(t, half, &xs, &u);
        let zdot = integrator_rate(&c.design, &c.limits, &c.references, &xs, &z);
        [f[0], f[1], f[2], f[3], zdot[0], zdot[1], zdot[2]]
    }
}

/// `n` grid steps of `plant` under `law` from `x0` (steps per beat and decimation from `s`); samples are
/// deviations from `op`. Returns the run and the last state.
pub(crate) fn run<const N: usize>(
    plant: &mut impl Flown<N>,
    law: &mut Law,
    op: &Trim,
    x0: &[f64; N],
    s: &Scenario,
    n: usize,
) -> Result<(ClosedLoopRun, [f64; N])> {
    let period = plant.period();
    let grid = Grid::new(period, s.steps_per_beat);
    let h = grid.h();
    let mut samples = crate::integrate::sampled::reserve(n / s.decimate + 2)?;
    let sample = |t: f64, x: &[f64; N], u: &Controls, d_phi_m: Option<f64>| ClosedLoopSample {
        t,
        x: std::array::from_fn(|i| x[i] - op.state[i]),
        u: std::array::from_fn(|i| u[i] - op.controls[i]),
        r: s.references,
        d_phi_m,
    };
    let limits = *law.limits();
    let mut sat = [Saturation::default(); 3];
    let mut diverged = None;
    let mut stepper = Stepper::at(grid, 0, *x0);
    let hover_amplitude = law.amplitude();
    let mut amp_sat = hover_amplitude.map(|_| Saturation::default());
    let mut tail = FinalMean::new(n, s.steps_per_beat, period);
    for k in 0..n {
        let x = *stepper.state();
        let (u, _) = law.update(k as u64, &x, h);
        let a = law.amplitude();
        if let Some(a) = a {
            if let Err(e) = plant.set_amplitude(a) {
                diverged = Some(e);
                break;
            }
            if let Some(s) = amp_sat.as_mut() {
                s.record(a <= AMPLITUDE_LIMITS.0 || a >= AMPLITUDE_LIMITS.1, grid.time(k as u64), h);
            }
        }
        let d_phi_m = a.zip(hover_amplitude).map(|(a, b)| a - b);
        if k == 0 {
            samples.push(sample(0.0, &x, &u, d_phi_m));
            plant.sampled(0.0, &x, &u);
        }
        let t1 = grid.time(k as u64 + 1);
        plant.start_step(grid.time(k as u64));
        let stepped = stepper.step_on(&crate::model::grid_field::staged(|t, half, y| plant.rhs(t, half, y, &u)));
        let next = match upright(stepped, op.state[2], t1) {
            Ok(next) => next,
            Err(e) => {
                diverged = Some(e);
                break;
            }
        };
        limits.record(&mut sat, &u, grid.time(k as u64), h);
        tail.add(k + 1, &std::array::from_fn::<f64, 4, _>(|i| next[i] - op.state[i]));
        if (k + 1) % s.decimate == 0 || k + 1 == n {
            let (u, _) = law.output(&next);
            samples.push(sample(t1, &next, &u, d_phi_m));
            plant.sampled(t1, &next, &u);
        }
    }
    let end = *stepper.state();
    if diverged.is_none() {
        law.finish(n as u64, &end);
    }
    let final_mean = if diverged.is_none() { tail.mean() } else { None };
    let run = ClosedLoopRun {
        fidelity: plant.fidelity(),
        samples,
        diverged,
        saturation: sat,
        amplitude_saturation: amp_sat,
        limits,
        final_mean,
        final_window_start: grid.time(tail.from() as u64),
    };
    Ok((run, end))
}

/// [`run`] of a body plant from the body state `x0`: the continuous servo updated per stage flies it as
/// [`PerStage`] from zero integrators.
pub(crate) fn run_body(
    plant: impl Flown<4>,
    law: &mut Law,
    op: &Trim,
    x0: &State,
    s: &Scenario,
    n: usize,
) -> Result<ClosedLoopRun> {
    match law {
        Law::Continuous(c) if c.update == ControlUpdate::Stage => {
            let mut p = PerStage { plant, servo: c.clone() };
            let x = [x0[0], x0[1], x0[2], x0[3], 0.0, 0.0, 0.0];
            Ok(run(&mut p, law, op, &x, s, n)?.0)
        }
        _ => Ok(run(&mut { plant }, law, op, x0, s, n)?.0),
    }
}

/// Runs one closed-loop scenario of the continuous servo `controller` (section 5.1, Figs. 5.10–5.31).
/// `plant` is the model flown (its averaged field and time-periodic field), `plant_linear` its
/// linearisation (for [`Fidelity::Linear`]). The periodic model starts on its orbit through the operating
/// point ([`Averaged::periodic_start`]) unless the scenario says where; the others start at the operating
/// point.
pub fn run_closed_loop(
    fidelity: Fidelity,
    plant: &Averaged,
    plant_linear: &StateSpace,
    controller: &ServoDesign,
    s: &Scenario,
) -> Result<ClosedLoopRun> {
    let period = plant.plant().period();
    let n = validate(s, period)?;
    let op = controller.plant.operating_point;
    let x0 = match (fidelity, s.start) {
        (Fidelity::Periodic, Some(x)) => {
            crate::model::dynamics::validate_state(&x)?;
            x
        }
        (Fidelity::Periodic, None) => plant.periodic_start(&op.state, &op.controls)?,
        _ => op.state,
    };
    let mut law = Law::Continuous(Continuous {
        design: controller.clone(),
        limits: s.limits,
        references: s.references,
        update: s.update,
        z: [0.0; 3],
    });
    // The averaged and linear models are autonomous and smooth: they take a tenth of the periodic steps,
    // and keep a tenth as many, so all fidelities sample the same instants when both counts divide by 10.
    let coarse =
        fidelity != Fidelity::Periodic && s.steps_per_beat % 10 == 0 && s.decimate % 10 == 0 && s.steps_per_beat >= 40;
    let (n, s) = if coarse {
        (n / 10, Scenario { steps_per_beat: s.steps_per_beat / 10, decimate: s.decimate / 10, ..*s })
    } else {
        (n, *s)
    };
    match fidelity {
        Fidelity::Periodic => run_body(Stroked::new(plant.plant(), s.steps_per_beat), &mut law, &op, &x0, &s, n),
        Fidelity::Averaged => run_body(AveragedField(plant), &mut law, &op, &x0, &s, n),
        Fidelity::Linear => run_body(LinearField { ss: plant_linear, period }, &mut law, &op, &x0, &s, n),
    }
}

/// One wing beat of the continuous servo (per-stage update) on the time-periodic model from the stacked
/// state `[x; z]` at `t = 0`: the closed-loop beat map whose Jacobian gives the closed-loop Floquet
/// multipliers ([`crate::flight::hover::closed_loop_floquet`]). Returns the beat's run, sampled every
/// `decimate` steps, and the stacked state at its end.
pub fn closed_loop_beat(
    plant: &Plant,
    controller: &ServoDesign,
    limits: &crate::flight::scenario::ControlLimits,
    x: &[f64; 7],
    steps_per_beat: usize,
    decimate: usize,
) -> Result<(ClosedLoopRun, [f64; 7])> {
    let servo = Continuous {
        design: controller.clone(),
        limits: *limits,
        references: [0.0; 3],
        update: ControlUpdate::Stage,
        z: [0.0; 3],
    };
    let mut p = PerStage { plant: Stroked::new(plant, steps_per_beat), servo: servo.clone() };
    let s = Scenario { steps_per_beat, decimate, limits: *limits, ..Scenario::step([0.0; 3], plant.period()) };
    let op = controller.plant.operating_point;
    let (run, end) = run(&mut p, &mut Law::Continuous(servo), &op, x, &s, steps_per_beat)?;
    match run.diverged {
        Some(e) => Err(e),
        None => Ok((run, end)),
    }
}
