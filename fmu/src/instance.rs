//! One FMU instance, independent of the FMI version: the state machine, the variable values, logging and
//! the communication steps; what each FMU computes is [`crate::units`]. The C-ABI layers of [`crate::ffi`]
//! are thin over it.

use crate::models::{PlantSim, Setup};
use crate::units::{Io, Sim};
use crate::variables::*;

/// Most RK4 grid steps one doStep integrates: 333 s of flight at the default 3000 steps per second, about
/// 0.7 s of work for Model 2 and 1.3 s for Model 3's closed loop (from the core benchmarks' 1 s runs).
pub const MAX_GRID_STEPS_PER_DO_STEP: u64 = 1_000_000;

// The latest start time is core's MAX_TIME: at 1e8 s the time's rounding moves the wing phase by under
// 3e-6 rad; at 1e12 s it would be 0.02 rad.
use hawkmoth::model::limits::MAX_TIME;
use hawkmoth::model::wind::Air;

/// Instance states (FMI 2.0 §4.2.4; FMI 3.0 co-simulation has the same ones that matter here).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// After instantiation or reset.
    Instantiated,
    /// Between Enter- and ExitInitializationMode.
    Initialization,
    /// Stepping (co-simulation).
    StepMode,
    /// Model exchange: at an event instant (after initialisation, or EnterEventMode).
    EventMode,
    /// Model exchange: the importer integrates the continuous states.
    ContinuousTimeMode,
    /// After Terminate.
    Terminated,
    /// After a failed step; only get, reset and free are allowed.
    Error,
}

/// The states of an initialised instance that computes: co-simulation's step mode and model exchange's two.
const RUNNING: [Phase; 3] = [Phase::StepMode, Phase::EventMode, Phase::ContinuousTimeMode];

impl Phase {
    /// Every phase, in the order of their byte in a serialised state.
    const ALL: [Phase; 7] = [
        Phase::Instantiated,
        Phase::Initialization,
        Phase::StepMode,
        Phase::Terminated,
        Phase::Error,
        Phase::EventMode,
        Phase::ContinuousTimeMode,
    ];
}

/// A model-exchange call with nothing to compute: the FMI state machine decides whether it is allowed and
/// which state follows (FMI 2.0 §3.2.3, FMI 3.0 §3.2). The model has no events and no discrete states.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExchangeCall {
    /// EnterEventMode: from continuous-time or event mode, into event mode.
    EnterEventMode,
    /// NewDiscreteStates / UpdateDiscreteStates: in event mode.
    UpdateDiscreteStates,
    /// EnterContinuousTimeMode: from event mode.
    EnterContinuousTimeMode,
    /// CompletedIntegratorStep: in continuous-time mode.
    CompletedIntegratorStep,
    /// GetEventIndicators (none) and GetNominalsOfContinuousStates: wherever the states can be read.
    Query,
}

impl ExchangeCall {
    /// The states it is allowed in and the state it leaves the instance in (`None`: unchanged).
    fn rule(self) -> (&'static [Phase], Option<Phase>) {
        use Phase::*;
        match self {
            ExchangeCall::EnterEventMode => (&[EventMode, ContinuousTimeMode], Some(EventMode)),
            ExchangeCall::UpdateDiscreteStates => (&[EventMode], None),
            ExchangeCall::EnterContinuousTimeMode => (&[EventMode], Some(ContinuousTimeMode)),
            ExchangeCall::CompletedIntegratorStep => (&[ContinuousTimeMode], None),
            ExchangeCall::Query => (&[Initialization, EventMode, ContinuousTimeMode, Terminated, Error], None),
        }
    }
}

/// Result of an operation, mapped to fmi2Status / fmi3Status by the C layers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// OK.
    Ok,
    /// Warning.
    Warning,
    /// Error.
    Error,
}

/// Severity and category of a log message.
pub type Logger = Box<dyn Fn(Status, &str, &str) + Send>;

/// A saved instance (FMUstate).
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The FMU the state was taken from: another kind's state is refused.
    kind: ModelKind,
    phase: Phase,
    values: Vec<f64>,
    time: f64,
    sim: Option<Sim>,
}

/// One instance.
pub struct Instance {
    /// Which model.
    pub kind: ModelKind,
    /// Instance name, for messages.
    pub name: String,
    /// State machine.
    pub phase: Phase,
    /// Debug logging on.
    pub logging: bool,
    log: Logger,
    vars: Vec<Var>,
    values: Vec<f64>,
    start_time: f64,
    time: f64,
    sim: Option<Sim>,
    /// What `sim` was built from, so ExitInitializationMode does not trim and design twice when
    /// outputs were already read during initialisation with the same parameters.
    built_with: Option<(Setup, f64)>,
    /// Whether the late-update warning was logged.
    warned: bool,
    /// Whether a servo command was on its limit at the last communication point.
    saturated: bool,
    /// Whether the saturation warning was logged.
    warned_saturation: bool,
    /// Instantiated for model exchange (the importer integrates the continuous states).
    pub exchange: bool,
    /// The FMI version of the C layer that instantiated it (2 or 3): a saved state is restored only into
    /// an instance of the same version, kind and interface.
    pub fmi_version: u8,
}

/// Value slots of a model: one per value reference up to the largest its table uses (references are
/// small integers, unique across types), so every table lookup has a slot and nothing can index past it.
fn slots(vars: &[Var]) -> usize {
    vars.iter().map(|v| v.vr.slot() + 1).max().unwrap_or(0)
}
/// Saved-state format tag (bumped on any layout change).
const STATE_TAG: &[u8; 8] = b"HMFMU\x00\x07\x00";
/// Bytes before the values of a serialised state: tag, kind, FMI version, interface, phase, has-sim flag,
/// configuration fingerprint.
const HEADER: usize = 8 + 5 + 8;

impl Instance {
    /// A new instance with every variable at its start value.
    pub fn new(kind: ModelKind, name: &str, log: Logger) -> Instance {
        let vars = kind.variables();
        let mut inst = Instance {
            kind,
            name: name.to_string(),
            phase: Phase::Instantiated,
            logging: false,
            log,
            vars,
            values: Vec::new(),
            start_time: 0.0,
            time: 0.0,
            sim: None,
            built_with: None,
            warned: false,
            saturated: false,
            warned_saturation: false,
            exchange: false,
            fmi_version: 2,
        };
        inst.reset_values();
        inst
    }

    fn reset_values(&mut self) {
        self.values = vec![f64::NAN; slots(&self.vars)];
        for v in &self.vars {
            if let Some(s) = v.start {
                self.values[v.vr.slot()] = s;
            }
        }
    }

    /// Logs an error and returns [`Status::Error`].
    pub fn error(&self, msg: &str) -> Status {
        (self.log)(Status::Error, "logStatusError", msg);
        Status::Error
    }

    /// Logs a debug message if logging is on.
    pub fn debug(&self, msg: &str) {
        if self.logging {
            (self.log)(Status::Ok, "logCalls", msg);
        }
    }

    /// Refuses a call not allowed in the current state.
    pub fn require(&self, call: &str, allowed: &[Phase]) -> Result<(), Status> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(self.error(&format!("{call}: illegal call sequence (instance is in state {:?})", self.phase)))
        }
    }

    fn var(&self, vr: Vr, ty: Type) -> Result<&Var, String> {
        match self.vars.iter().find(|v| v.vr == vr) {
            Some(v) if v.ty == ty => Ok(v),
            Some(v) => Err(format!("value reference {vr} ({}) is not of type {ty:?}", v.name)),
            None => Err(format!("unknown value reference {vr}")),
        }
    }

    fn config(&self) -> Result<Setup, String> {
        Setup::read(self.kind, |vr| self.value(vr))
    }

    fn build(&mut self) -> Result<(), String> {
        let cfg = self.config()?;
        let start = self.start_time;
        if self.sim.is_some() && self.built_with.as_ref() == Some(&(cfg.clone(), start)) {
            return Ok(());
        }
        self.sim = Some(Sim::build(self.kind, &cfg, start, &self.io())?);
        self.built_with = Some((cfg, start));
        Ok(())
    }

    /// fmiSetupExperiment / the start time of fmi3EnterInitializationMode.
    pub fn setup(&mut self, start_time: f64) -> Status {
        if let Err(s) = self.require("SetupExperiment", &[Phase::Instantiated]) {
            return s;
        }
        if !(0.0..=MAX_TIME).contains(&start_time) {
            return self.error(&format!(
                "start time must be in [0, {MAX_TIME:e}] s (the wing phase is computed from the time, and loses precision beyond), got {start_time}"
            ));
        }
        self.start_time = start_time;
        self.time = start_time;
        Status::Ok
    }

    /// EnterInitializationMode.
    pub fn enter_initialization(&mut self) -> Status {
        if let Err(s) = self.require("EnterInitializationMode", &[Phase::Instantiated]) {
            return s;
        }
        self.phase = Phase::Initialization;
        Status::Ok
    }

    /// ExitInitializationMode: reads the parameters, trims, designs the servo.
    pub fn exit_initialization(&mut self) -> Status {
        if let Err(s) = self.require("ExitInitializationMode", &[Phase::Initialization]) {
            return s;
        }
        match self.build() {
            Ok(()) => {
                // Model exchange starts at an event instant (FMI 2.0 §3.2.3), its beat means at the start.
                self.phase = if self.exchange { Phase::EventMode } else { Phase::StepMode };
                if let (true, Some(Sim::Plant(p))) = (self.exchange, self.sim.as_mut()) {
                    p.accept(self.time);
                }
                self.debug("initialised");
                Status::Ok
            }
            Err(e) => {
                self.phase = Phase::Error;
                self.error(&format!("initialisation failed: {e}"))
            }
        }
    }

    /// Terminate.
    pub fn terminate(&mut self) -> Status {
        let allowed = [Phase::StepMode, Phase::EventMode, Phase::ContinuousTimeMode, Phase::Initialization];
        if let Err(s) = self.require("Terminate", &allowed) {
            return s;
        }
        self.phase = Phase::Terminated;
        Status::Ok
    }

    /// Reset: back to the state after instantiation, with start values.
    pub fn reset(&mut self) -> Status {
        self.phase = Phase::Instantiated;
        self.reset_values();
        self.sim = None;
        self.warned = false;
        self.saturated = false;
        self.warned_saturation = false;
        self.built_with = None;
        self.start_time = 0.0;
        self.time = 0.0;
        Status::Ok
    }

    /// Sets a Real (or an Integer, `ty`), checking type, causality and state.
    pub fn set(&mut self, vr: Vr, value: f64, ty: Type) -> Status {
        let v = match self.var(vr, ty) {
            Ok(v) => v.clone(),
            Err(e) => return self.error(&e),
        };
        let allowed: &[Phase] = match v.causality {
            Causality::Parameter => &[Phase::Instantiated, Phase::Initialization],
            Causality::Input => &[
                Phase::Instantiated,
                Phase::Initialization,
                Phase::StepMode,
                Phase::EventMode,
                Phase::ContinuousTimeMode,
            ],
            Causality::Output | Causality::Local => {
                return self.error(&format!("{} is computed and cannot be set", v.name))
            }
        };
        if !allowed.contains(&self.phase) {
            return self
                .error(&format!("set {}: illegal call sequence (instance is in state {:?})", v.name, self.phase));
        }
        if !value.is_finite() {
            return self.error(&format!("{} must be finite, got {value}", v.name));
        }
        self.values[vr.slot()] = value;
        Status::Ok
    }

    /// Gets a Real or an Integer.
    pub fn get(&mut self, vr: Vr, ty: Type) -> Result<f64, Status> {
        let v = match self.var(vr, ty) {
            Ok(v) => v.clone(),
            Err(e) => return Err(self.error(&e)),
        };
        if self.phase == Phase::Instantiated {
            return Err(
                self.error(&format!("get {}: illegal call sequence (instance is in state Instantiated)", v.name))
            );
        }
        if !matches!(v.causality, Causality::Output | Causality::Local) {
            return Ok(self.values[vr.slot()]);
        }
        if self.sim.is_none() {
            // Outputs during initialisation: computed from the current parameters.
            if let Err(e) = self.build() {
                return Err(self.error(&format!("cannot compute {} yet: {e}", v.name)));
            }
        }
        if let Some(i) = v.derivative_of.and_then(|_| vr.index_from(VR_DER)) {
            let mut d = vec![0.0; continuous_states(self.kind).len()];
            return match self.derivatives(&mut d) {
                Status::Ok => d.get(i).copied().ok_or_else(|| self.error(&format!("{} has no state", v.name))),
                s => Err(s),
            };
        }
        if self.exchange {
            // In model exchange the outputs see the inputs as set now (nothing steps to apply them).
            let (d, torque, air) = self.input_values();
            if let Some(Sim::Plant(p)) = self.sim.as_mut() {
                if let Err(e) = p.hold(&p.inputs(&d, torque), air) {
                    return Err(self.error(&format!("get {}: {e}", v.name)));
                }
            }
        }
        let (io, k) = (self.io(), self.grid_index());
        let out = self.sim.as_ref().and_then(|sim| sim.output(vr, k, &io));
        out.ok_or_else(|| self.error(&format!("{} has no value", v.name)))
    }

    /// The value in slot `vr`, NaN for a reference this model does not have.
    fn value(&self, vr: Vr) -> f64 {
        self.values.get(vr.slot()).copied().unwrap_or(f64::NAN)
    }

    /// What the variables hold for the simulation: references, measurements, plant inputs, the grid.
    fn io(&self) -> Io {
        let (stroke, torque, air) = self.input_values();
        let per_grid = self.value(VR_STEPS) * self.value(VR_FREQUENCY);
        Io { refs: self.refs(), meas: self.meas(), stroke, torque, air, per_grid }
    }

    fn refs(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.value(VR_REFS.offset(i as u32)))
    }

    fn meas(&self) -> [f64; 4] {
        std::array::from_fn(|i| self.value(VR_MEAS.offset(i as u32)))
    }

    /// The controller's RK4 grid step (s): one beat of its configuration over its steps per beat.
    fn grid_step(&self) -> f64 {
        let beat = 1.0 / self.value(VR_FREQUENCY);
        beat / self.value(VR_STEPS)
    }

    /// The grid point of the current communication time (the controller FMU's phase in the beat).
    fn grid_index(&self) -> u64 {
        (self.time / self.grid_step()).round().max(0.0) as u64
    }

    /// The plant of a model-exchange instance in one of the states `allowed`.
    fn exchange_plant(&mut self, call: &str, allowed: &[Phase]) -> Result<&mut PlantSim, Status> {
        if !self.exchange {
            return Err(self.error(&format!("{call}: this instance was instantiated for co-simulation")));
        }
        self.require(call, allowed)?;
        self.plant_now(call)
    }

    /// The plant, built: in co-simulation its state is the communication point's, in model exchange the
    /// one the importer set.
    fn plant_now(&mut self, call: &str) -> Result<&mut PlantSim, Status> {
        let allowed = [RUNNING.as_slice(), &[Phase::Initialization, Phase::Terminated, Phase::Error]].concat();
        self.require(call, &allowed)?;
        if self.sim.is_none() {
            if let Err(e) = self.build() {
                return Err(self.error(&format!("{call}: {e}")));
            }
        }
        match self.sim.as_mut() {
            Some(Sim::Plant(p)) => Ok(p),
            _ => Err(Status::Error),
        }
    }

    /// A model-exchange call with nothing to compute (event and mode switches, queries): checked against
    /// the state machine, which it then moves.
    pub fn exchange_call(&mut self, call: &str, what: ExchangeCall) -> Status {
        let (allowed, next) = what.rule();
        let t = self.time;
        match self.exchange_plant(call, allowed) {
            Ok(p) => {
                if what == ExchangeCall::CompletedIntegratorStep {
                    // The accepted point enters the beat means.
                    p.accept(t);
                }
                if let Some(p) = next {
                    self.phase = p;
                }
                Status::Ok
            }
            Err(s) => s,
        }
    }

    /// SetTime (model exchange): in event or continuous-time mode, within the times co-simulation may
    /// start at.
    pub fn set_time(&mut self, t: f64) -> Status {
        if !(0.0..=MAX_TIME).contains(&t) {
            return self.error(&format!(
                "SetTime: time must be in [0, {MAX_TIME:e}] s (the wing phase is computed from the time, and loses precision beyond), got {t}"
            ));
        }
        match self.exchange_plant("SetTime", &[Phase::EventMode, Phase::ContinuousTimeMode]) {
            Ok(p) => {
                let x = p.at.as_ref().map_or_else(|| p.x().to_vec(), |(_, x)| x.clone());
                p.at = Some((t, x));
                self.time = t;
                Status::Ok
            }
            Err(s) => s,
        }
    }

    /// SetContinuousStates (model exchange): the states in [`continuous_states`] order.
    pub fn set_states(&mut self, x: &[f64]) -> Status {
        let n = continuous_states(self.kind).len();
        if x.len() != n {
            return self.error(&format!("SetContinuousStates: this model has {n} continuous states, got {}", x.len()));
        }
        if let Err(e) = crate::models::check_state(x) {
            return self.error(&format!("SetContinuousStates: {e}"));
        }
        let t = self.time;
        match self.exchange_plant("SetContinuousStates", &[Phase::ContinuousTimeMode]) {
            Ok(p) => {
                p.at = Some((t, x.to_vec()));
                Status::Ok
            }
            Err(s) => s,
        }
    }

    /// GetContinuousStates (model exchange).
    pub fn get_states(&mut self, out: &mut [f64]) -> Status {
        let n = continuous_states(self.kind).len();
        if out.len() != n {
            return self
                .error(&format!("GetContinuousStates: this model has {n} continuous states, got {}", out.len()));
        }
        let (allowed, _) = ExchangeCall::Query.rule();
        match self.exchange_plant("GetContinuousStates", allowed) {
            Ok(p) => {
                out.copy_from_slice(p.at.as_ref().map_or(p.x(), |(_, x)| x));
                Status::Ok
            }
            Err(s) => s,
        }
    }

    /// GetDerivatives (model exchange): the model's field at the current time, states and inputs.
    pub fn derivatives(&mut self, out: &mut [f64]) -> Status {
        let n = continuous_states(self.kind).len();
        if out.len() != n {
            return self.error(&format!("GetDerivatives: this model has {n} continuous states, got {}", out.len()));
        }
        let (d, torque, air) = self.input_values();
        let t = self.time;
        let r = match self.plant_now("GetDerivatives") {
            Ok(p) => p.derivatives(t, &p.inputs(&d, torque), air, out),
            Err(s) => return s,
        };
        match r {
            Ok(()) => Status::Ok,
            Err(e) => self.error(&format!("GetDerivatives at t = {t}: {e}")),
        }
    }

    /// A variable's name for a message, or its value reference when this model has none.
    fn var_name(&self, vr: Vr) -> String {
        self.vars.iter().find(|v| v.vr == vr).map_or(format!("value reference {vr}"), |v| v.name.to_string())
    }

    /// The plant inputs as set: the stroke deviations (the driven plant has no flapping-offset input, its
    /// slot is 0), the hinge-torque deviation (0 for the body-only plant) and the wind (still for the
    /// controller, which has no plant).
    fn input_values(&self) -> ([f64; 3], f64, Air) {
        let driven = self.kind == ModelKind::DrivenPlant;
        let d = std::array::from_fn(|i| if driven && i == 0 { 0.0 } else { self.value(VR_STROKE_IN.offset(i as u32)) });
        let air = match self.kind {
            ModelKind::Controller | ModelKind::Wind => Air::STILL,
            _ => Air::new(self.value(VR_WIND_IN), self.value(VR_WIND_IN.offset(1))),
        };
        (d, if driven { self.value(VR_TORQUE_IN) } else { 0.0 }, air)
    }

    /// GetDirectionalDerivative: `Σ_j ∂unknown_i/∂known_j · seed_j` at the current time, state and inputs,
    /// exact (dual numbers through the model's own equations). The knowns are inputs and, in model
    /// exchange, continuous states; the unknowns are outputs and state derivatives.
    pub fn directional_derivative(&mut self, unknowns: &[Vr], knowns: &[Vr], seed: &[f64], out: &mut [f64]) -> Status {
        const CALL: &str = "GetDirectionalDerivative";
        if !matches!(self.kind, ModelKind::Plant | ModelKind::DrivenPlant) {
            return self.error(&format!("{CALL}: {} provides no directional derivatives", self.kind.identifier()));
        }
        if seed.len() != knowns.len() || out.len() != unknowns.len() {
            return self.error(&format!(
                "{CALL}: {} knowns with {} seed values, {} unknowns with room for {}",
                knowns.len(),
                seed.len(),
                unknowns.len(),
                out.len()
            ));
        }
        let states = continuous_states(self.kind);
        let (mut dx, mut du, mut dair) = (vec![0.0; states.len()], [0.0; 4], [0.0; 2]);
        for (&k, &s) in knowns.iter().zip(seed) {
            let name = self.var_name(k);
            if !s.is_finite() {
                return self.error(&format!("{CALL}: the seed of {name} must be finite, got {s}"));
            }
            match (states.iter().position(|st| st.0 == k), self.var(k, Type::Real).map(|v| v.causality)) {
                (Some(i), _) if self.exchange => dx[i] += s,
                (Some(_), _) => {
                    return self.error(&format!("{CALL}: {name} is a state; in co-simulation the knowns are inputs"))
                }
                (None, Ok(Causality::Input)) => match k.index_from(VR_STROKE_IN).filter(|i| *i < du.len()) {
                    Some(i) => du[i] += s,
                    None => match k.index_from(VR_WIND_IN).filter(|i| *i < 2) {
                        Some(i) => dair[i] += s,
                        None => return self.error(&format!("{CALL}: {name} is not one of the plant's inputs")),
                    },
                },
                _ => return self.error(&format!("{CALL}: {name} is neither an input nor a continuous state")),
            }
        }
        let (d, torque, air) = self.input_values();
        // Model inputs from the FMU's: a stroke deviation moves its control one for one; the driven
        // plant's first model input is the hinge-torque deviation.
        let d_model = if self.kind == ModelKind::DrivenPlant { [du[3], du[1], du[2]] } else { [du[0], du[1], du[2]] };
        let t = self.time;
        let dirs = match self.plant_now(CALL) {
            Ok(p) => p.directional(t, (&p.inputs(&d, torque), &d_model), (air, dair), &dx).map(|r| {
                let n = r.field.len();
                let one = |vr: Vr| match vr.index_from(VR_DER) {
                    Some(i) if i < n => Some(r.field[i].d[0]),
                    _ => p.output_tangent(vr, &r),
                };
                unknowns.iter().map(|&vr| (vr, one(vr))).collect::<Vec<_>>()
            }),
            Err(s) => return s,
        };
        match dirs {
            Ok(v) => {
                for (o, (vr, val)) in out.iter_mut().zip(v) {
                    match val {
                        Some(val) if !val.is_finite() => {
                            let name = self.var_name(vr);
                            return self.error(&format!(
                                "{CALL}: the derivative of {name} along this seed is not finite ({val}): scale the seed down (the derivative is linear in it)"
                            ));
                        }
                        Some(val) if self.vars.iter().any(|v| v.vr == vr) => *o = val,
                        _ => {
                            let name = self.var_name(vr);
                            return self.error(&format!("{CALL}: {name} is neither an output nor a state derivative"));
                        }
                    }
                }
                Status::Ok
            }
            Err(e) => self.error(&format!("{CALL} at t = {t}: {e}")),
        }
    }

    /// DoStep from `t` over `h`. A step needing more grid steps than [`MAX_GRID_STEPS_PER_DO_STEP`] is
    /// refused at once (an error status, logged), so that no call runs for minutes.
    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        if let Err(s) = self.require("DoStep", &[Phase::StepMode]) {
            return s;
        }
        if self.exchange {
            return self.error("DoStep: this instance was instantiated for model exchange");
        }
        if !(h.is_finite() && h > 0.0) {
            return self.error(&format!("communication step size must be finite and > 0, got {h}"));
        }
        if !t.is_finite() || (t - self.time).abs() > 1e-9 * (1.0 + self.time.abs()) {
            return self.error(&format!("current communication point {t} differs from the FMU time {}", self.time));
        }
        let t_end = t + h;
        // Bounded work: a doStep never integrates more than MAX_GRID_STEPS_PER_DO_STEP grid steps.
        let steps = self.sim.as_ref().and_then(Sim::plant).map_or(0, |p| p.steps_to(t_end));
        if steps > MAX_GRID_STEPS_PER_DO_STEP {
            return self.error(&format!(
                "communication step {h} s needs {steps} RK4 grid steps, more than the {MAX_GRID_STEPS_PER_DO_STEP} one doStep may take: use shorter communication steps"
            ));
        }
        let io = self.io();
        let Some(sim) = self.sim.as_mut() else {
            self.phase = Phase::Error;
            return self.error("DoStep: the instance has no model (a state restored without one?)");
        };
        let result = sim.step(t, h, &io);
        if let (Ok(stepped), false) = (&result, self.warned) {
            if stepped.late_updates {
                self.warned = true;
                let every = sim.update_interval();
                (self.log)(
                    Status::Warning,
                    "logStatusWarning",
                    &format!(
                        "communication step {h} s does not divide the servo's update interval ({every} grid steps of {} s): updates happen at the first communication point after each instant",
                        1.0 / io.per_grid
                    ),
                );
            }
        }
        match result {
            Ok(stepped) => {
                self.time = t_end;
                if let Some(now) = stepped.clamped {
                    self.watch_saturation(now);
                }
                Status::Ok
            }
            Err(e) => {
                self.phase = Phase::Error;
                self.error(&format!("DoStep at t = {t}: {e}"))
            }
        }
    }

    /// Logs a warning the first time the servo's commands reach their limits (a servo that rides its limit
    /// with the wing-beat ripple would otherwise log at every step) and a debug message when they leave;
    /// `now`: whether a command is on its limit at the end of the step (from the servo's own update).
    fn watch_saturation(&mut self, now: bool) {
        if now && !self.saturated && !self.warned_saturation {
            self.warned_saturation = true;
            (self.log)(
                Status::Warning,
                "logStatusWarning",
                &format!(
                    "t = {:.4} s: a servo command is on its limit (output `saturated` = 1): the references are out of reach and the commands are clamped",
                    self.time
                ),
            );
        } else if !now && self.saturated {
            self.debug(&format!("t = {:.4} s: the servo's commands are within their limits again", self.time));
        }
        self.saturated = now;
    }

    /// Current communication time.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Saves everything that changes.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            kind: self.kind,
            phase: self.phase,
            values: self.values.clone(),
            time: self.time,
            sim: self.sim.clone(),
        }
    }

    /// Restores a snapshot (bit-for-bit continuation); a snapshot of another FMU is refused and nothing
    /// changes.
    pub fn restore(&mut self, s: &Snapshot) -> Status {
        if s.kind != self.kind {
            return self.error(&format!(
                "SetFMUstate: the state was taken from {}, this is {}",
                s.kind.identifier(),
                self.kind.identifier()
            ));
        }
        if let Err(e) = self.phase_fits(s.phase, s.sim.is_some()) {
            return self.error(&format!("SetFMUstate: the state does not fit this instance: {e}"));
        }
        self.phase = s.phase;
        self.values = s.values.clone();
        self.time = s.time;
        self.sim = s.sim.clone();
        self.built_with = None;
        Status::Ok
    }

    /// Whether an instance of this interface can be in `phase`, with a built model or not (`has_sim`).
    fn phase_fits(&self, phase: Phase, has_sim: bool) -> Result<(), String> {
        let interface_ok = match phase {
            Phase::StepMode => !self.exchange,
            Phase::EventMode | Phase::ContinuousTimeMode => self.exchange,
            _ => true,
        };
        let sim_ok = match phase {
            Phase::Instantiated => !has_sim,
            p if RUNNING.contains(&p) => has_sim,
            _ => true,
        };
        if interface_ok && sim_ok {
            Ok(())
        } else {
            Err(format!("state {phase:?} {} a built model", if has_sim { "with" } else { "without" }))
        }
    }

    /// The fingerprint of the configuration `values` hold (every parameter's value, with the FMU and its
    /// interface): the dynamic state of a serialised state belongs to it.
    fn fingerprint(&self, values: &[f64]) -> u64 {
        let mut b = vec![self.kind as u8, self.fmi_version, u8::from(self.exchange)];
        for v in self.vars.iter().filter(|v| v.causality == Causality::Parameter) {
            b.extend_from_slice(&v.vr.slot().to_le_bytes());
            b.extend_from_slice(&values[v.vr.slot()].to_le_bytes());
        }
        hawkmoth::checksum::fnv1a(&b)
    }

    /// Serialises a snapshot: the header (`HEADER`: tag, model kind, FMI version, interface, phase,
    /// whether a simulation is built, the configuration's fingerprint), then the time, the values, the
    /// length and the values of the simulation's dynamic state (the plant's, self-describing, then the
    /// servo's memory), then an FNV-1a checksum over all of it.
    pub fn serialize(&self, s: &Snapshot) -> Vec<u8> {
        let z = s.sim.as_ref().map_or_else(Vec::new, Sim::state);
        let mut b = Vec::with_capacity(HEADER + 8 * (s.values.len() + z.len() + 3));
        b.extend_from_slice(STATE_TAG);
        b.extend_from_slice(&[self.kind as u8, self.fmi_version, u8::from(self.exchange)]);
        b.push(Phase::ALL.iter().position(|p| *p == s.phase).expect("listed") as u8);
        b.push(u8::from(s.sim.is_some()));
        b.extend_from_slice(&self.fingerprint(&s.values).to_le_bytes());
        let mut put = |v: f64| b.extend_from_slice(&v.to_le_bytes());
        put(s.time);
        s.values.iter().for_each(|v| put(*v));
        put(z.len() as f64);
        z.iter().for_each(|v| put(*v));
        let sum = hawkmoth::checksum::fnv1a(&b);
        b.extend_from_slice(&sum.to_le_bytes());
        b
    }

    /// Inverse of [`Self::serialize`]: checks the format, the checksum, that the state was taken from an
    /// FMU of this kind, FMI version and interface, and every field (the phase and its simulation, the
    /// time, the values, the configuration's fingerprint, the plant's state and the servo's memory); then
    /// rebuilds the simulation from the saved parameters. The instance is untouched on refusal.
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot, String> {
        let slots = slots(&self.vars);
        let fixed = HEADER + 8 * (1 + slots + 1);
        if bytes.len() < fixed + 8 || &bytes[..8] != STATE_TAG {
            return Err("not a serialized hawkmoth FMU state of this version".into());
        }
        let (body, sum) = bytes.split_at(bytes.len() - 8);
        if (body.len() - fixed) % 8 != 0
            || u64::from_le_bytes(sum.try_into().expect("8")) != hawkmoth::checksum::fnv1a(body)
        {
            return Err("serialized FMU state is truncated, extended or corrupt (checksum mismatch)".into());
        }
        let (kind, version, exchange) = (bytes[8], bytes[9], bytes[10] != 0);
        if kind != self.kind as u8 || version != self.fmi_version || bytes[10] > 1 || exchange != self.exchange {
            return Err(format!(
                "serialized state belongs to another FMU (this is {} for FMI {}, {})",
                self.kind.identifier(),
                self.fmi_version,
                if self.exchange { "model exchange" } else { "co-simulation" }
            ));
        }
        let phase = *Phase::ALL.get(bytes[11] as usize).ok_or("serialized FMU state has an unknown instance state")?;
        let has_sim = match bytes[12] {
            0 => false,
            1 => true,
            _ => return Err("serialized FMU state has a simulation flag that is neither 0 nor 1".into()),
        };
        self.phase_fits(phase, has_sim).map_err(|e| format!("serialized FMU state is inconsistent: {e}"))?;
        let f: Vec<f64> =
            body[HEADER..].chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8"))).collect();
        let time = f[0];
        let values = f[1..1 + slots].to_vec();
        if f[1 + slots] != (f.len() - 2 - slots) as f64 {
            return Err("serialized FMU state is inconsistent (dynamic state length)".into());
        }
        let dynamic = &f[2 + slots..];
        if u64::from_le_bytes(bytes[13..21].try_into().expect("8")) != self.fingerprint(&values) {
            return Err("serialized FMU state's dynamic state belongs to another configuration".into());
        }
        // Nothing NaN, infinite or outside the model's domain gets in.
        if !(0.0..=MAX_TIME).contains(&time) {
            return Err(format!("serialized FMU state's time {time} is outside [0, {MAX_TIME:e}] s"));
        }
        if let Some(v) = self.vars.iter().find(|v| {
            matches!(v.causality, Causality::Parameter | Causality::Input) && !values[v.vr.slot()].is_finite()
        }) {
            return Err(format!("serialized FMU state has a non-finite {}", v.name));
        }
        if !has_sim && !dynamic.is_empty() {
            return Err("serialized FMU state has a dynamic state but no model".into());
        }
        let saved = (std::mem::replace(&mut self.values, values.clone()), self.sim.take(), self.built_with.take());
        let built = if has_sim { self.build().map(|_| self.sim.take()) } else { Ok(None) };
        (self.values, self.sim, self.built_with) = saved;
        let mut sim = built?;
        if let Some(sim) = sim.as_mut() {
            sim.set_state(dynamic).map_err(|e| format!("serialized state does not fit this configuration: {e}"))?;
        }
        if let Some(p) = sim.as_ref().and_then(Sim::plant) {
            // The plant must be within a grid step of the saved communication time (a start time off the
            // grid starts at the nearest grid point).
            let t = p.at.as_ref().map_or(p.k() as f64 * p.h(), |(t, _)| *t);
            if t.is_nan() || (t - time).abs() > p.h() * (1.0 + 1e-9) {
                return Err(format!("serialized FMU state is inconsistent: time {time} but its plant is at {t}"));
            }
        }
        Ok(Snapshot { kind: self.kind, phase, values, time, sim })
    }
}
