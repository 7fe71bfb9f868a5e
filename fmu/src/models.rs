//! The pieces the FMUs are made of, free of any FMI detail: the configuration read from the variables,
//! the plant on its grid ([`PlantSim`]) and the servo (core's control law); [`crate::units`] puts them
//! together per FMU.
//!
//! The plant of every FMU is a model behind [`Periodic`] (Models 1–2, Model 3 driven by its torque input or
//! with its inner loop), integrated with RK4 on a fixed grid `h = T / steps_per_beat` locked to the wing
//! phase (`t = k h`), exactly as `hawkmoth simulate` and `hawkmoth scenario` do. A communication point between
//! grid points is reached by a partial RK4 step from the last grid point; the grid does not move.

use crate::variables::*;
use hawkmoth::analysis::trim::Trim;
use hawkmoth::control::Weights;
use hawkmoth::flight::hover::Feedback;
use hawkmoth::flight::law::Law;
use hawkmoth::flight::scenario::{ControlLimits, ControlUpdate};
use hawkmoth::integrate::stepper::{Grid, Stepper};
use hawkmoth::model::dual::{Dual, Real};
use hawkmoth::model::dynamics::{Model, State};
use hawkmoth::model::model3::Actuator;
use hawkmoth::model::params::Params;
use hawkmoth::model::wind::Air;
use hawkmoth::{
    integrate::stepper::AnyStepper,
    model::periodic::{Periodic, Tangent, Wing},
};
use std::sync::Arc;

/// What an FMU is built from, read from its variables at the end of initialisation: a vehicle's
/// configuration, or the wind FMU's.
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::large_enum_variant)] // one per instance; boxing would buy nothing
pub enum Setup {
    /// The plants, the controller, the closed loop.
    Vehicle(Config),
    /// `HawkmothWind`.
    Wind(WindSetup),
}

impl Setup {
    /// Reads and validates the setup of FMU `kind` from the variable values (`get` by value reference).
    pub fn read(kind: ModelKind, get: impl Fn(Vr) -> f64) -> Result<Setup, String> {
        match kind {
            ModelKind::Wind => WindSetup::read(get).map(Setup::Wind),
            _ => Config::read(kind, get).map(Setup::Vehicle),
        }
    }
}

/// The wind FMU's parameters: core's wind description and how long a turbulence record to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct WindSetup {
    /// Steady wind, gusts (an amplitude of zero: none), turbulence (an intensity of zero: none).
    pub spec: hawkmoth::model::wind::WindSpec,
    /// Seconds of turbulence generated.
    pub record: f64,
}

impl WindSetup {
    fn read(get: impl Fn(Vr) -> f64) -> Result<WindSetup, String> {
        use hawkmoth::model::wind::{Axis, Dryden, Gust, WindSpec};
        let p = |i: u32| get(VR_WIND_PARAM.offset(i));
        let gust = |axis, first: u32| {
            (p(first) != 0.0).then(|| Gust { axis, amplitude: p(first), start: p(first + 1), duration: p(first + 2) })
        };
        let seed = get(VR_TURBULENCE_SEED);
        if !(seed.is_finite() && seed >= 0.0) {
            return Err(format!("turbulence_seed must be a whole number >= 0, got {seed}"));
        }
        let turbulence =
            (p(8) != 0.0).then(|| Dryden { intensity: p(8), scale: p(9), speed: p(10), seed: seed as u64 });
        let spec = WindSpec {
            horizontal: p(0),
            vertical: p(1),
            gusts: [gust(Axis::Horizontal, 2), gust(Axis::Vertical, 5)].into_iter().flatten().collect(),
            turbulence,
        };
        spec.validate().map_err(|e| e.to_string())?;
        Ok(WindSetup { spec, record: p(11) })
    }
}

/// Parameters read from the variables at the end of initialisation.
#[derive(Debug, Clone, PartialEq)]
pub struct Config {
    /// Equations of motion of the plant.
    pub model: Model,
    /// Model the servo is designed on.
    pub controller_model: Model,
    /// RK4 steps per beat.
    pub steps_per_beat: u32,
    /// Vehicle and stroke.
    pub params: Params,
    /// LQ weights.
    pub weights: Weights,
    /// About the exact periodic hover (else the averaged trim).
    pub periodic: bool,
    /// Feedback of the servo about the exact hover.
    pub feedback: Feedback,
    /// Model 3 (closed-loop and driven-plant FMUs): the Model 2 vehicle with its flap driven through this
    /// resonant drive; `model` is then Model 2, its body.
    pub drive: Option<Actuator>,
    /// The flap is driven by the hinge-torque input about the hover feedforward (the driven-plant FMU), not
    /// by the inner flap loop.
    pub torque_input: bool,
}

fn model_of(v: f64, name: &str) -> Result<Model, String> {
    match v as i64 {
        1 => Ok(Model::M1),
        2 => Ok(Model::M2),
        other => Err(format!(
            "{name} must be 1 or 2{}, got {other}",
            if name == "model" { " (3: closed-loop FMU)" } else { "" }
        )),
    }
}

impl Config {
    /// Reads and validates the configuration from the variable values (`get` by value reference).
    pub fn read(kind: ModelKind, get: impl Fn(Vr) -> f64) -> Result<Config, String> {
        let torque_input = kind == ModelKind::DrivenPlant;
        let model3 = torque_input || get(VR_MODEL) as i64 == 3;
        if model3 && kind == ModelKind::Plant {
            return Err("model 3 (the motor-driven wing) takes the hinge torque as its input: use HawkmothDrivenPlant (or the closed-loop FMU with model = 3); this plant FMU's inputs are the stroke controls".into());
        }
        if model3 && kind == ModelKind::Controller {
            return Err("the controller FMU designs on Model 1 or 2; Model 3's outer loop is designed on Model 2: use model = 2".into());
        }
        let model = if model3 { Model::M2 } else { model_of(get(VR_MODEL), "model")? };
        let controller_model = match kind {
            ModelKind::ClosedLoop if get(VR_CONTROLLER_MODEL) != 0.0 => {
                model_of(get(VR_CONTROLLER_MODEL), "controller_model")?
            }
            _ => model,
        };
        let spb = get(VR_STEPS);
        hawkmoth::model::limits::check_steps_per_beat(spb as usize).map_err(|e| e.to_string())?;
        let mut params = Params::default();
        for (i, (name, core, _)) in VEHICLE.iter().enumerate() {
            let v = get(VR_VEHICLE.offset(i as u32));
            let v = if vehicle_spec(i).0.degrees { v.to_degrees() } else { v };
            params.set(core, v).map_err(|e| format!("{name}: {e}"))?;
        }
        let w: Vec<f64> = (0..10).map(|i| get(VR_WEIGHTS.offset(i))).collect();
        let weights = match kind {
            ModelKind::Plant | ModelKind::DrivenPlant => Weights::default(),
            _ => Weights::from_slices(&w[..7], &w[7..]).map_err(|e| e.to_string())?,
        };
        let periodic = match if torque_input { 2 } else { get(VR_TRIM) as i64 } {
            1 => false,
            2 => true,
            other => return Err(format!("trim must be 1 (averaged) or 2 (exact periodic hover), got {other}")),
        };
        let feedback = match kind {
            ModelKind::Plant => Feedback::Continuous,
            ModelKind::DrivenPlant => Feedback::BeatMap,
            _ => match get(VR_FEEDBACK) as i64 {
                1 => Feedback::Continuous,
                2 => Feedback::BeatMean,
                3 => Feedback::BeatMap,
                4 => {
                    return Err("feedback 4 (the flap amplitude as a fourth control) needs the plant's flap amplitude as an input, which these FMUs do not have: use 1, 2 or 3".into())
                }
                other => return Err(format!("feedback must be 1, 2 or 3, got {other}")),
            },
        };
        if model3 && (!periodic || feedback == Feedback::Continuous || controller_model != Model::M2) {
            return Err("model 3 flies from its exact hover (trim = 2) with a sampled outer loop (feedback 2 or 3) designed on Model 2 (controller_model 0 or 2)".into());
        }
        let drive = if !model3 {
            None
        } else if torque_input {
            Some(Actuator::resonant(&params, get(VR_ROTOR_RATIO), get(VR_QUALITY)).map_err(|e| e.to_string())?)
        } else {
            Some(Actuator::default_for(&params).map_err(|e| e.to_string())?)
        };
        Ok(Config {
            model,
            controller_model,
            steps_per_beat: spb as u32,
            params,
            weights,
            periodic,
            feedback,
            drive,
            torque_input,
        })
    }
}

/// The time-periodic vehicle on its grid, with inertial position: any model, through the state and inputs
/// it declares ([`Periodic`]).
#[derive(Debug, Clone)]
pub struct PlantSim {
    model: Arc<dyn Periodic>,
    /// Whether the model's inputs are the driven plant's `[d_hinge_torque, α_m, α₀]` (else the stroke
    /// controls `[φ₀, α_m, α₀]`).
    driven: bool,
    /// Hover trim of this configuration.
    pub trim: Trim,
    /// The grid and the state at its current point: the model's state, then `[x_e, z_e]` (stepped in place,
    /// no allocation per step).
    grid: AnyStepper,
    /// The model's inputs applied over the last step.
    pub applied: Vec<f64>,
    /// The wind inputs applied over the last step, on top of the vehicle's own steady wind.
    pub air: Air,
    /// The time and state of an off-grid communication point, reached by a partial step from grid point
    /// `k` (the grid does not move, so the next step stays locked to the wing phase).
    pub at: Option<(f64, Vec<f64>)>,
    /// RK4 steps per wing beat of the grid.
    steps_per_beat: u64,
    /// The beat means of `[u, w, θ, q]`.
    beat: BeatMean,
}

/// The beat means of the body state `[u, w, θ, q]` that the plants output beside the instantaneous values,
/// which ripple at the wing beat. In co-simulation, over the last complete beat of the grid (its points are
/// equally spaced in phase, so the ripple cancels; before the first complete beat, the points so far). In
/// model exchange, over the last beat of the points the importer's integrator accepted
/// (`CompletedIntegratorStep`), by the trapezoidal rule (before a beat is accepted, over what is).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BeatMean {
    sum: [f64; 4],
    count: u64,
    last: Option<[f64; 4]>,
    accepted: std::collections::VecDeque<(f64, [f64; 4])>,
}

impl BeatMean {
    /// Adds grid point `k` (the state after `k` steps of `steps_per_beat` per beat).
    fn add_grid(&mut self, k: u64, steps_per_beat: u64, x: &State) {
        for i in 0..4 {
            self.sum[i] += x[i];
        }
        self.count += 1;
        if k % steps_per_beat == 0 {
            // Only a whole beat's points cancel the ripple; a partial first beat (a later start) is dropped.
            if self.count == steps_per_beat {
                self.last = Some(self.sum.map(|v| v / steps_per_beat as f64));
            }
            (self.sum, self.count) = ([0.0; 4], 0);
        }
    }

    /// Adds a point the importer accepted at `t`, keeping one beat of `period` (and the point before it).
    fn accept(&mut self, t: f64, x: &State, period: f64) {
        if self.accepted.back().is_some_and(|(t0, _)| t < *t0) {
            self.accepted.clear();
        }
        self.accepted.push_back((t, *x));
        while self.accepted.len() > 2 && self.accepted[1].0 <= t - period {
            self.accepted.pop_front();
        }
    }

    /// The mean: co-simulation's last complete beat, else model exchange's accepted beat, else the points so
    /// far, else `now`.
    fn mean(&self, period: f64, now: &State) -> [f64; 4] {
        if let Some(m) = self.last {
            return m;
        }
        if self.accepted.len() >= 2 {
            let (t1, _) = *self.accepted.back().expect("two");
            let from = (t1 - period).max(self.accepted[0].0);
            let at = |t: f64, (ta, xa): &(f64, State), (tb, xb): &(f64, State)| -> State {
                let s = if tb > ta { (t - ta) / (tb - ta) } else { 1.0 };
                std::array::from_fn(|i| xa[i] + s * (xb[i] - xa[i]))
            };
            let mut integral = [0.0; 4];
            // Read on every output get: pairs of neighbours straight from the deque, no allocation.
            for (a, b) in self.accepted.iter().zip(self.accepted.iter().skip(1)) {
                if b.0 <= from {
                    continue;
                }
                let (ta, xa) = if a.0 < from { (from, at(from, a, b)) } else { *a };
                for i in 0..4 {
                    integral[i] += 0.5 * (b.0 - ta) * (xa[i] + b.1[i]);
                }
            }
            let span = t1 - from;
            if span > 0.0 {
                return integral.map(|v| v / span);
            }
        }
        if self.count > 0 {
            return self.sum.map(|v| v / self.count as f64);
        }
        self.accepted.front().map_or(*now, |(_, x)| *x)
    }

    /// Flattened for a serialised state: sum, count, last (NaN: none), then the accepted points.
    fn save(&self, v: &mut Vec<f64>) {
        v.extend(self.sum);
        v.push(self.count as f64);
        v.extend(self.last.unwrap_or([f64::NAN; 4]));
        v.push(self.accepted.len() as f64);
        for (t, x) in &self.accepted {
            v.push(*t);
            v.extend(x);
        }
    }

    /// Restores [`BeatMean::save`] from the front of `d`, checked; the length used.
    fn restore(d: &[f64], steps_per_beat: u64) -> Result<(BeatMean, usize), String> {
        let bad = || "the beat-mean memory is corrupt".to_string();
        if d.len() < 10 {
            return Err(bad());
        }
        let (sum, count, last, n) = (&d[..4], d[4], &d[5..9], d[9]);
        let whole = |v: f64| v.is_finite() && v >= 0.0 && v.fract() == 0.0;
        let fits = whole(count) && count <= steps_per_beat as f64 && whole(n) && n <= 1e6;
        if !(fits && sum.iter().all(|v| v.is_finite())) {
            return Err(bad());
        }
        let last = if last.iter().all(|v| v.is_nan()) {
            None
        } else if last.iter().all(|v| v.is_finite()) {
            Some([last[0], last[1], last[2], last[3]])
        } else {
            return Err(bad());
        };
        let n = n as usize;
        let end = 10 + 5 * n;
        if d.len() < end || !d[10..end].iter().all(|v| v.is_finite()) {
            return Err(bad());
        }
        let accepted = d[10..end].chunks_exact(5).map(|c| (c[0], [c[1], c[2], c[3], c[4]])).collect();
        Ok((BeatMean { sum: [sum[0], sum[1], sum[2], sum[3]], count: count as u64, last, accepted }, end))
    }
}

/// The model's field `model_field(t, x, dx)` with the inertial position riding along (it does not feed
/// back): `y` is the model's state followed by `[x_e, z_e]`.
fn with_position(model_field: impl Fn(f64, &[f64], &mut [f64])) -> impl Fn(f64, &[f64], &mut [f64]) {
    move |t, y, dy| {
        let n = y.len() - 2;
        model_field(t, &y[..n], &mut dy[..n]);
        ride_position(y, &mut dy[n..]);
    }
}

/// The position's rates `[ẋ_e, ż_e]` after the model's (stepped riding along with it).
fn ride_position(y: &[f64], dy: &mut [f64]) {
    [dy[0], dy[1]] = position_rate(y);
}

/// `[ẋ_e, ż_e]`: the body velocity `(u, w)` turned by the pitch angle `θ` into inertial axes.
#[inline]
fn position_rate<T: Real>(y: &[T]) -> [T; 2] {
    let (s, co) = y[2].sin_cos();
    [co * y[0] + s * y[1], -s * y[0] + co * y[1]]
}

/// The state derivatives and the wing, with their exact derivatives along a direction of the state and
/// the inputs ([`PlantSim::directional`]).
#[derive(Debug, Clone)]
pub struct Directional {
    /// The model's state derivatives then the position's, as dual numbers.
    pub field: Vec<Dual>,
    /// The state, seeded.
    pub x: Vec<Dual>,
    /// The inputs, seeded.
    pub u: Vec<Dual>,
    /// The wing and motor torque.
    pub tangent: Tangent,
}

/// Checks a plant state (the model's state, then `[x_e, z_e]`) with core's one check of a state vector.
pub fn check_state(x: &[f64]) -> Result<(), String> {
    hawkmoth::model::dynamics::validate_state_vector(x).map_err(|e| e.to_string())
}

fn domain(e: hawkmoth::Error) -> String {
    format!("the vehicle left the model's domain: {e}")
}

impl PlantSim {
    /// Trims the configuration and starts on the periodic orbit through the trim, at grid step `k0`: the
    /// exact hover orbit (so zero input hovers), or the averaged orbit through the averaged trim.
    pub fn new(cfg: &Config, k0: u64) -> Result<PlantSim, String> {
        use hawkmoth::vehicle::factory::{build, Built, Flap, PlantSpec, Start};
        let spec = PlantSpec {
            params: cfg.params,
            model: cfg.model,
            model3: cfg.drive.map(|a| (a, if cfg.torque_input { Flap::Torque } else { Flap::InnerLoop })),
            start: if cfg.periodic || cfg.drive.is_some() { Start::Exact } else { Start::Averaged },
            speed: 0.0,
            steps_per_beat: cfg.steps_per_beat as usize,
        };
        let Built { plant: model, operating_point: trim, start, hold: inputs } =
            build(&spec).map_err(|e| e.to_string())?;
        let mut x = start;
        x.extend([0.0, 0.0]);
        let grid = Grid::new(model.period(), cfg.steps_per_beat as usize);
        Ok(PlantSim {
            model,
            driven: cfg.torque_input,
            trim,
            grid: AnyStepper::at(grid, k0, x).map_err(|e| e.to_string())?,
            applied: inputs,
            air: Air::STILL,
            at: None,
            steps_per_beat: cfg.steps_per_beat as u64,
            beat: BeatMean::default(),
        })
    }

    /// The beat means of `[u, w, θ, q]` ([`BeatMean`]).
    pub fn beat_mean(&self) -> [f64; 4] {
        self.beat.mean(self.model.period(), &self.body())
    }

    /// Model exchange: the importer accepted its integrator step at `t` (the state it set).
    pub fn accept(&mut self, t: f64) {
        let x = self.body();
        self.beat.accept(t, &x, self.model.period());
    }

    /// Grid step (s).
    pub fn h(&self) -> f64 {
        self.grid.h()
    }

    /// Grid steps taken.
    pub fn k(&self) -> u64 {
        self.grid.k()
    }

    /// The state at the current grid point: the model's state, then `[x_e, z_e]`.
    pub fn x(&self) -> &[f64] {
        self.grid.state()
    }

    /// Moves the grid to point `k`, the state unchanged (an experiment that starts later).
    pub fn start_at(&mut self, k: u64) -> Result<(), String> {
        self.grid = AnyStepper::at(self.grid.grid(), k, self.x().to_vec()).map_err(|e| e.to_string())?;
        Ok(())
    }

    /// The model's inputs for stroke deviations `d` from the hover trim (and, for the driven plant, the
    /// torque deviation `torque`; its `d[0]` is unused).
    pub fn inputs(&self, d: &[f64; 3], torque: f64) -> Vec<f64> {
        let c = self.trim.controls;
        if self.driven {
            vec![torque, c[1] + d[1], c[2] + d[2]]
        } else {
            (0..3).map(|i| c[i] + d[i]).collect()
        }
    }

    /// Body state at the current grid point (where the next step starts).
    pub fn grid_body(&self) -> State {
        let x = self.x();
        [x[0], x[1], x[2], x[3]]
    }

    /// Body state at the current communication point (on the grid, or reached by a partial step).
    pub fn body(&self) -> State {
        let x = self.at.as_ref().map_or(self.x(), |(_, x)| x.as_slice());
        [x[0], x[1], x[2], x[3]]
    }

    /// Holds the inputs `u` and the wind `air` (checked) as the applied ones, before any step.
    pub fn hold(&mut self, u: &[f64], air: Air) -> Result<(), String> {
        self.check(u, air)?;
        self.applied.copy_from_slice(u);
        self.air = air;
        Ok(())
    }

    fn check(&self, u: &[f64], air: Air) -> Result<(), String> {
        self.model.check_inputs(u).map_err(|e| format!("command out of range: {e}"))?;
        air.validate().map_err(|e| format!("wind input out of range: {e}"))
    }

    /// One RK4 step with the model's inputs `u` and the wind `air` held; position rides along (it does
    /// not feed back).
    pub fn step(&mut self, u: &[f64], air: Air) -> Result<(), String> {
        self.check(u, air)?;
        self.grid.step_riding(self.model.as_ref(), u, air, &ride_position).map_err(domain)?;
        self.at = None;
        self.applied.copy_from_slice(u);
        self.air = air;
        let (k, x) = (self.k(), self.grid_body());
        self.beat.add_grid(k, self.steps_per_beat, &x);
        Ok(())
    }

    /// After the grid steps of a communication step, the state at `t_end` itself when it falls between
    /// grid points: a partial step with the inputs `u` and the wind `air` held.
    pub fn settle(&mut self, t_end: f64, u: &[f64], air: Air) -> Result<(), String> {
        if (t_end - self.grid.time()).abs() <= 1e-12 * t_end.abs().max(self.h()) {
            self.at = None;
            return Ok(());
        }
        self.check(u, air)?;
        let x = self.grid.state_at_riding(t_end, self.model.as_ref(), u, air, &ride_position).map_err(domain)?;
        self.at = Some((t_end, x));
        self.applied.copy_from_slice(u);
        self.air = air;
        Ok(())
    }

    /// The time derivative of the state (the model's state then the position) at `t` with the model's
    /// inputs `u` and the wind `air`, into `dx`, at the current time and state (the importer's in model
    /// exchange, the communication point's in co-simulation).
    pub fn derivatives(&self, t: f64, u: &[f64], air: Air, dx: &mut [f64]) -> Result<(), String> {
        self.check(u, air)?;
        let x = self.at.as_ref().map_or(self.x(), |(_, x)| x);
        with_position(|t, x, dx| self.model.rhs(t, x, u, air, dx))(t, x, dx);
        if dx.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err("the model's field is not finite at this state".into())
        }
    }

    /// The field and the wing at `t` with the model's inputs `u` and the wind `air`, and their exact
    /// derivatives along the direction `dx` of the state (the model's then the position), `du` of the
    /// inputs and `dair` of the wind: dual numbers through the model's own equations ([`Periodic::tangent`]),
    /// no difference step.
    pub fn directional(
        &self,
        t: f64,
        (u, du): (&[f64], &[f64]),
        (air, dair): (Air, [f64; 2]),
        dx: &[f64],
    ) -> Result<Directional, String> {
        self.check(u, air)?;
        let x = self.at.as_ref().map_or(self.x(), |(_, x)| x.as_slice());
        let n = x.len() - 2;
        let (x, u) = (Dual::seed(x, dx), Dual::seed(u, du));
        let air = Air { horizontal: Dual::new(air.horizontal, dair[0]), vertical: Dual::new(air.vertical, dair[1]) };
        let mut field = vec![Dual::default(); n + 2];
        let tangent = self
            .model
            .tangent(t, &x[..n], &u, air, &mut field[..n])
            .ok_or_else(|| format!("model {} provides no directional derivatives", self.model.name()))?;
        [field[n], field[n + 1]] = position_rate(&x);
        Ok(Directional { field, x, u, tangent })
    }

    /// The derivative of output `vr` along the direction of [`PlantSim::directional`].
    pub fn output_tangent(&self, vr: Vr, d: &Directional) -> Option<f64> {
        // A beat mean is of states already passed: it depends on no current input or state.
        if vr.index_from(VR_BEAT_MEAN).is_some_and(|i| i < 4) {
            return Some(0.0);
        }
        // The hover torque is the feedforward: a function of time alone.
        let on = self.output_on(vr, &d.x, &d.u, || d.tangent.wing, || d.tangent.motor_torque, || Some(0.0));
        on.map(|v| v.d[0])
    }

    /// Grid steps needed to reach `t_end` (s).
    pub fn steps_to(&self, t_end: f64) -> u64 {
        Stepper::at(self.grid.grid(), self.k(), [0.0; 4]).steps_to(t_end)
    }

    /// The dynamic state for a serialised FMU state: `k`, the state's length and the state, the inputs'
    /// length and the inputs, then the off-grid point's time and state (NaN if none).
    pub fn save(&self) -> Vec<f64> {
        let n = self.x().len();
        let mut v = vec![self.k() as f64, n as f64];
        v.extend(self.x());
        v.push(self.applied.len() as f64);
        v.extend(&self.applied);
        v.extend([self.air.horizontal, self.air.vertical]);
        match &self.at {
            Some((t, x)) => {
                v.push(*t);
                v.extend(x);
            }
            None => v.extend(std::iter::repeat_n(f64::NAN, 1 + n)),
        }
        self.beat.save(&mut v);
        v
    }

    /// Restores [`PlantSim::save`] from the front of `d`; the length it used, or why it does not fit (a
    /// state of another length, not finite or outside the model's domain, inputs out of range).
    pub fn restore(&mut self, d: &[f64]) -> Result<usize, String> {
        let (n, m) = (self.x().len(), self.applied.len());
        let len = 2 + n + 1 + m + 2 + 1 + n;
        if d.len() < len || d[1] != n as f64 || d[2 + n] != m as f64 {
            return Err(format!("the plant's state must have {n} components and {m} inputs"));
        }
        let k = d[0];
        if !(k.is_finite() && k >= 0.0 && k.fract() == 0.0 && k < 2f64.powi(53)) {
            return Err(format!("the step counter {k} is not a whole number of steps"));
        }
        let x = &d[2..2 + n];
        check_state(x).map_err(|e| format!("the plant's state: {e}"))?;
        let u = &d[3 + n..3 + n + m];
        let air = Air::new(d[3 + n + m], d[4 + n + m]);
        self.check(u, air)?;
        let t_at = d[5 + n + m];
        let x_at = &d[6 + n + m..len];
        let at = if t_at.is_nan() {
            None
        } else if t_at.is_finite() {
            check_state(x_at).map_err(|e| format!("the off-grid point: {e}"))?;
            Some((t_at, x_at.to_vec()))
        } else {
            return Err("the off-grid point's time is not finite".into());
        };
        let (beat, used) = BeatMean::restore(&d[len..], self.steps_per_beat)?;
        self.grid = AnyStepper::at(self.grid.grid(), k as u64, x.to_vec()).map_err(|e| e.to_string())?;
        self.applied.copy_from_slice(u);
        self.air = air;
        self.at = at;
        self.beat = beat;
        Ok(len + used)
    }

    /// A plant output by value reference.
    pub fn output(&self, vr: Vr) -> Option<f64> {
        if let Some(i) = vr.index_from(VR_BEAT_MEAN).filter(|i| *i < 4) {
            return Some(self.beat_mean()[i]);
        }
        let (t, x) = self.at.as_ref().map_or((self.grid.time(), self.x()), |(t, x)| (*t, x.as_slice()));
        let n = x.len() - 2;
        let (m, u, air) = (&*self.model, &self.applied, self.air);
        let hover_torque = || {
            let mut zero = u.clone();
            zero[0] = 0.0;
            m.motor_torque(t, &x[..n], &zero)
        };
        self.output_on(vr, x, u, || m.wing(t, &x[..n], u, air), || m.motor_torque(t, &x[..n], u), hover_torque)
    }

    /// Output `vr` from the state `x` (the model's then the position), the applied inputs `u`, and the
    /// wing, motor torque and hover torque at that point, on any scalar.
    fn output_on<T: Real>(
        &self,
        vr: Vr,
        x: &[T],
        u: &[T],
        wing: impl Fn() -> Wing<T>,
        torque: impl Fn() -> Option<T>,
        hover_torque: impl Fn() -> Option<f64>,
    ) -> Option<T> {
        let n = x.len() - 2;
        let c = |i: usize| if self.driven { [T::cst(self.trim.controls[0]), u[1], u[2]][i] } else { u[i] };
        let i = vr.index_from(VR_PLANT_OUT)?;
        Some(match i {
            0..=3 => x[i],
            4 | 5 => x[n + i - 4],
            6 | 7 | 15 => {
                let w = wing();
                [w.phi, w.alpha, w.phi_dot][[6, 7, 15].iter().position(|j| *j == i).expect("listed")]
            }
            8..=10 => {
                let l = wing().loads;
                [l.fx, l.fz, l.my][i - 8]
            }
            11..=13 => c(i - 11),
            14 => T::cst(self.trim.controls[1]),
            16 => torque()?,
            17 if self.driven => T::cst(hover_torque()?),
            _ => return None,
        })
    }
}

/// The servo of the controller and closed-loop FMUs: core's control law for the controller model the
/// configuration names, within the default command limits, its command sampled once per grid step (or
/// communication step) and held.
pub fn servo(cfg: &Config) -> Result<Law, String> {
    use hawkmoth::vehicle::spec::{design_controller, ControllerSpec};
    let spec = ControllerSpec {
        params: cfg.params,
        model: cfg.controller_model,
        weights: cfg.weights,
        feedback: cfg.periodic.then_some(cfg.feedback),
        steps_per_beat: cfg.steps_per_beat as usize,
        crossover: None,
        // The FMUs' servos are designed in the thesis's averaging coordinates.
        averaging: hawkmoth::analysis::averaging::Coordinates::Velocity,
    };
    let e = |e: hawkmoth::Error| e.to_string();
    Law::of(&design_controller(&spec).map_err(e)?, &ControlLimits::default(), [0.0; 3], ControlUpdate::Step).map_err(e)
}
