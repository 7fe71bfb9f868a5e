//! What the three FMUs compute, free of any FMI detail: built from a configuration at the end of
//! initialisation, advanced to a communication point, read by value reference.
//!
//! All three integrate the time-periodic model with RK4 on a fixed grid `h = T / steps_per_beat` that is
//! locked to the wing phase (`t = k h`), exactly as `hawkmoth simulate` and `hawkmoth scenario` do. A
//! communication point between grid points returns the state of the last grid point reached.

use crate::variables::*;
use hawkmoth::averaging::Averaged;
use hawkmoth::beatmap::hover;
use hawkmoth::control::{design_servo, ServoDesign, Weights};
use hawkmoth::dynamics::{Model, Plant, State};
use hawkmoth::flight::{design_hover, hover_trim, Autopilot, Feedback};
use hawkmoth::kinematics::wing_angles;
use hawkmoth::linearize::linearize;
use hawkmoth::model3::drive::hover3;
use hawkmoth::model3::inner::FlapLoop;
use hawkmoth::model3::open_loop::{DriveInput, DrivenPlant};
use hawkmoth::model3::{Actuator, Plant3};
use hawkmoth::params::{validate_controls, Controls, Params};
use hawkmoth::scenario::{integrator_rate, servo_command, ControlLimits};
use hawkmoth::stepper::Stepper;
use hawkmoth::trim::{trim, Trim};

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
    pub fn read(kind: ModelKind, get: impl Fn(u32) -> f64) -> Result<Config, String> {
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
        hawkmoth::sim::check_steps_per_beat(spb as usize).map_err(|e| e.to_string())?;
        let mut params = Params::default();
        for (i, (name, core, _)) in VEHICLE.iter().enumerate() {
            let v = get(VR_VEHICLE + i as u32);
            let v = if vehicle_spec(i).0.degrees { v.to_degrees() } else { v };
            params.set(core, v).map_err(|e| format!("{name}: {e}"))?;
        }
        let w: Vec<f64> = (0..10).map(|i| get(VR_WEIGHTS + i)).collect();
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

/// The time-periodic vehicle on its grid, with inertial position.
#[derive(Debug, Clone)]
pub struct PlantSim {
    plant: Plant,
    /// Hover trim of this configuration.
    pub trim: Trim,
    h: f64,
    /// Grid steps taken.
    pub k: u64,
    /// `[u, w, θ, q, x_e, z_e]`.
    pub x: [f64; 6],
    /// Controls applied over the last step.
    pub applied: Controls,
    /// The time and state of an off-grid communication point, reached by a partial step from grid point
    /// `k` (the grid does not move, so the next step stays locked to the wing phase).
    pub at: Option<(f64, [f64; 6])>,
    /// Model 3: the driven flap and its inner loop.
    pub flap: Option<Flap>,
}

/// Model 3's part of the plant: the flap `[φ, φ̇]` and the inner loop's internal model `[ξ₁, ξ₂]` (zero when
/// the torque is the input), at the grid point and at an off-grid communication point.
#[derive(Debug, Clone)]
pub struct Flap {
    plant: Plant3,
    drive: FlapDrive,
    /// `[φ, φ̇, ξ₁, ξ₂]` at the grid point.
    pub y: [f64; 4],
    /// The same at the off-grid point.
    pub y_at: Option<[f64; 4]>,
    /// The torque deviation held over the last step (driven plant; N m per wing).
    pub torque: f64,
}

/// What moves the flap.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per instance
enum FlapDrive {
    /// The inner flap loop (the closed-loop FMU).
    Inner(FlapLoop),
    /// The hinge-torque input about the hover feedforward (the driven-plant FMU).
    Torque(DrivenPlant),
}

/// Model 3 with its flap drive and the position: `[u, w, θ, q, x_e, z_e, φ, φ̇, ξ₁, ξ₂]`.
fn with_position3<'a>(f: &'a Flap, c: &'a Controls, torque: f64) -> impl Fn(f64, &[f64; 10]) -> [f64; 10] + 'a {
    move |t, y| {
        let x8 = [y[0], y[1], y[2], y[3], y[6], y[7], y[8], y[9]];
        let d = match &f.drive {
            FlapDrive::Inner(lp) => lp.rhs(&f.plant, t, &x8, c),
            FlapDrive::Torque(dp) => {
                let u = DriveInput { torque, alpha_m: c[1], alpha_0: c[2] };
                let d = dp.rhs(t, &[y[0], y[1], y[2], y[3], y[6], y[7]], &u);
                [d[0], d[1], d[2], d[3], d[4], d[5], 0.0, 0.0]
            }
        };
        let (s, co) = y[2].sin_cos();
        [d[0], d[1], d[2], d[3], co * y[0] + s * y[1], -s * y[0] + co * y[1], d[4], d[5], d[6], d[7]]
    }
}

fn join(x: &[f64; 6], y: &[f64; 4]) -> [f64; 10] {
    std::array::from_fn(|i| if i < 6 { x[i] } else { y[i - 6] })
}

fn split(z: &[f64; 10]) -> ([f64; 6], [f64; 4]) {
    (std::array::from_fn(|i| z[i]), std::array::from_fn(|i| z[6 + i]))
}

/// The plant's right-hand side with the inertial position riding along (it does not feed back).
fn with_position<'a>(plant: &'a Plant, c: &'a Controls) -> impl Fn(f64, &[f64; 6]) -> [f64; 6] + 'a {
    move |t, y| {
        let d = plant.rhs(t, &[y[0], y[1], y[2], y[3]], c);
        let (s, co) = y[2].sin_cos();
        [d[0], d[1], d[2], d[3], co * y[0] + s * y[1], -s * y[0] + co * y[1]]
    }
}

impl PlantSim {
    /// Trims the configuration and starts on the periodic orbit through the trim, at grid step `k0`: the
    /// exact hover orbit (so zero input hovers), or the averaged orbit through the averaged trim.
    pub fn new(cfg: &Config, k0: u64) -> Result<PlantSim, String> {
        let plant = Plant::new(cfg.params, cfg.model).map_err(|e| e.to_string())?;
        if let Some(act) = cfg.drive {
            let e = |e: hawkmoth::Error| e.to_string();
            let p3 = Plant3::new(cfg.params, act).map_err(e)?;
            let (t, s, drive) = if cfg.torque_input {
                let h2 = hover(&plant, cfg.steps_per_beat as usize).map_err(e)?;
                let dp = DrivenPlant::new(&cfg.params, &act, &h2).map_err(e)?;
                let s = *dp.start();
                (hover_trim(&h2), [s[0], s[1], s[2], s[3], s[4], s[5], 0.0, 0.0], FlapDrive::Torque(dp))
            } else {
                let inner = FlapLoop::design_default(&p3).map_err(e)?;
                let h3 = hover3(&p3, &inner, cfg.steps_per_beat as usize).map_err(e)?;
                let m = h3.beat_mean;
                let t = Trim { state: [m[0], m[1], m[2], m[3]], controls: h3.controls, residual: 0.0, iterations: 0 };
                (t, h3.start, FlapDrive::Inner(inner))
            };
            let x = [s[0], s[1], s[2], s[3], 0.0, 0.0];
            let flap = Flap { plant: p3, drive, y: [s[4], s[5], s[6], s[7]], y_at: None, torque: 0.0 };
            let h = plant.period() / cfg.steps_per_beat as f64;
            return Ok(PlantSim { plant, trim: t, h, k: k0, x, applied: t.controls, at: None, flap: Some(flap) });
        }
        let (t, x0) = if cfg.periodic {
            let h = hover(&plant, cfg.steps_per_beat as usize).map_err(|e| e.to_string())?;
            (hover_trim(&h), h.map.start)
        } else {
            let avg = Averaged::first(plant.clone());
            let t = trim(&avg, 0.0).map_err(|e| e.to_string())?;
            (t, avg.periodic_start(&t.state, &t.controls).map_err(|e| e.to_string())?)
        };
        let h = plant.period() / cfg.steps_per_beat as f64;
        let x = [x0[0], x0[1], x0[2], x0[3], 0.0, 0.0];
        Ok(PlantSim { plant, trim: t, h, k: k0, x, applied: t.controls, at: None, flap: None })
    }

    /// Grid step (s).
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Body state at the current grid point (where the next step starts).
    pub fn grid_body(&self) -> State {
        [self.x[0], self.x[1], self.x[2], self.x[3]]
    }

    /// Body state at the current communication point (on the grid, or reached by a partial step).
    pub fn body(&self) -> State {
        let x = self.at.map_or(self.x, |(_, x)| x);
        [x[0], x[1], x[2], x[3]]
    }

    /// One RK4 step with controls `c`; position rides along (it does not feed back).
    pub fn step(&mut self, c: &Controls) -> Result<(), String> {
        validate_controls(c).map_err(|e| format!("stroke command out of range: {e}"))?;
        if let Some(f) = self.flap.as_mut() {
            let mut stepper = Stepper::at(self.h, self.k, join(&self.x, &f.y));
            stepper
                .step(&with_position3(f, c, f.torque))
                .map_err(|e| format!("the vehicle left the model's domain: {e}"))?;
            let (x, y) = split(stepper.state());
            (self.k, self.x, f.y, self.applied, self.at, f.y_at) = (stepper.k(), x, y, *c, None, None);
            return Ok(());
        }
        let mut stepper = Stepper::at(self.h, self.k, self.x);
        stepper
            .step(&with_position(&self.plant, c))
            .map_err(|e| format!("the vehicle left the model's domain: {e}"))?;
        (self.k, self.x, self.applied, self.at) = (stepper.k(), *stepper.state(), *c, None);
        Ok(())
    }

    /// After the grid steps of a communication step, the state at `t_end` itself when it falls between
    /// grid points: a partial step with the controls `c` held.
    pub fn settle(&mut self, t_end: f64, c: &Controls) -> Result<(), String> {
        let stepper = Stepper::at(self.h, self.k, self.x);
        if (t_end - stepper.time()).abs() <= 1e-12 * t_end.abs().max(self.h) {
            self.at = None;
            if let Some(f) = self.flap.as_mut() {
                f.y_at = None;
            }
            return Ok(());
        }
        validate_controls(c).map_err(|e| format!("stroke command out of range: {e}"))?;
        if let Some(f) = self.flap.as_mut() {
            let z = Stepper::at(self.h, self.k, join(&self.x, &f.y))
                .state_at(t_end, &with_position3(f, c, f.torque))
                .map_err(|e| format!("the vehicle left the model's domain: {e}"))?;
            let (x, y) = split(&z);
            (self.at, f.y_at, self.applied) = (Some((t_end, x)), Some(y), *c);
            return Ok(());
        }
        let x = stepper
            .state_at(t_end, &with_position(&self.plant, c))
            .map_err(|e| format!("the vehicle left the model's domain: {e}"))?;
        self.at = Some((t_end, x));
        self.applied = *c;
        Ok(())
    }

    /// Model 3's `[φ, φ̇, ξ₁, ξ₂]` at the communication point.
    fn flap_now(&self) -> [f64; 4] {
        self.flap.as_ref().map_or([0.0; 4], |f| f.y_at.unwrap_or(f.y))
    }

    /// Model 3's flap state for a serialised FMU state: grid point, then the off-grid point (NaN if none),
    /// then the torque deviation held; empty for Models 1 and 2.
    pub fn flap_state(&self) -> Vec<f64> {
        self.flap.as_ref().map_or(Vec::new(), |f| {
            f.y.iter().chain(f.y_at.as_ref().unwrap_or(&[f64::NAN; 4])).chain([f.torque].iter()).copied().collect()
        })
    }

    /// Length of [`PlantSim::flap_state`].
    pub fn flap_len(&self) -> usize {
        if self.flap.is_some() {
            9
        } else {
            0
        }
    }

    /// Restores [`PlantSim::flap_state`]; `false` if it does not fit.
    pub fn set_flap_state(&mut self, s: &[f64]) -> bool {
        match self.flap.as_mut() {
            None => s.is_empty(),
            Some(f) if s.len() == 9 && s[..4].iter().chain(&s[8..]).all(|v| v.is_finite()) => {
                f.y = std::array::from_fn(|i| s[i]);
                f.y_at = s[4].is_finite().then(|| std::array::from_fn(|i| s[4 + i]));
                f.torque = s[8];
                true
            }
            Some(_) => false,
        }
    }

    /// Sets the hinge-torque deviation held over the following steps (driven plant).
    pub fn set_torque(&mut self, torque: f64) -> Result<(), String> {
        if !torque.is_finite() {
            return Err(format!("d_hinge_torque must be finite, got {torque}"));
        }
        if let Some(f) = self.flap.as_mut() {
            f.torque = torque;
        }
        Ok(())
    }

    /// The motor torque per wing at the communication point and the hover feedforward at that time
    /// (driven plant only).
    fn drive_torque(&self, t: f64) -> Option<(f64, f64)> {
        match self.flap.as_ref().map(|f| (&f.drive, f.torque)) {
            Some((FlapDrive::Torque(dp), dt)) => {
                let ff = dp.feedforward().at(t);
                Some((ff + dt, ff))
            }
            _ => None,
        }
    }

    /// Grid steps needed to reach `t_end` (s).
    pub fn steps_to(&self, t_end: f64) -> u64 {
        Stepper::at(self.h, self.k, self.x).steps_to(t_end)
    }

    /// A plant output by value reference.
    pub fn output(&self, vr: u32) -> Option<f64> {
        let (t, x) = self.at.unwrap_or((self.k as f64 * self.h, self.x));
        let i = vr.checked_sub(VR_PLANT_OUT)? as usize;
        Some(match i {
            0..=5 => x[i],
            6 if self.flap.is_some() => self.flap_now()[0],
            8..=10 if self.flap.is_some() => {
                let (f, y) = (self.flap.as_ref().expect("model 3"), self.flap_now());
                let l = f.plant.loads(t, &[x[0], x[1], x[2], x[3], y[0], y[1]], &self.applied);
                [l.fx, l.fz, l.my][i - 8]
            }
            6 | 7 => {
                let a = wing_angles(&self.plant.stroke(&self.applied), t);
                if i == 6 {
                    a.phi
                } else {
                    a.alpha
                }
            }
            8..=10 => {
                let l = self.plant.loads(t, &self.body(), &self.applied);
                [l.fx, l.fz, l.my][i - 8]
            }
            11..=13 => self.applied[i - 11],
            14 => self.trim.controls[1],
            15 => self.flap.as_ref().map(|_| self.flap_now()[1])?,
            16 | 17 => {
                let (tau, ff) = self.drive_torque(t)?;
                if i == 16 {
                    tau
                } else {
                    ff
                }
            }
            _ => return None,
        })
    }
}

/// The servo: the continuous LQ design with its integrators, or a beat-synchronous sampled controller.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per instance; boxing would buy nothing
pub enum Servo {
    /// The continuous LQ servo, sampled once per communication step (its command held).
    Continuous {
        /// The design (its operating point: the averaged trim or the exact hover).
        design: ServoDesign,
        /// Command limits.
        limits: ControlLimits,
        /// Integrals of the tracking errors.
        z: [f64; 3],
    },
    /// A beat-map or beat-mean controller about the exact hover.
    Sampled {
        /// The controller and its memory.
        ap: Autopilot,
        /// Hover controls of the design model.
        trim: Controls,
    },
}

impl Servo {
    /// Designs the servo on the controller model.
    pub fn new(cfg: &Config) -> Result<Servo, String> {
        let plant = Plant::new(cfg.params, cfg.controller_model).map_err(|e| e.to_string())?;
        if cfg.periodic {
            let c = design_hover(&plant, &cfg.weights, cfg.feedback, cfg.steps_per_beat as usize)
                .map_err(|e| e.to_string())?;
            return Ok(match cfg.feedback {
                Feedback::Continuous => {
                    Servo::Continuous { design: c.continuous.clone(), limits: c.limits, z: [0.0; 3] }
                }
                _ => Servo::Sampled {
                    ap: Autopilot::new(&c, &ControlLimits::default(), [0.0; 3]).map_err(|e| e.to_string())?,
                    trim: c.hover.controls,
                },
            });
        }
        let avg = Averaged::first(plant);
        let t = trim(&avg, 0.0).map_err(|e| e.to_string())?;
        let design = design_servo(&linearize(&avg, &t), &cfg.weights).map_err(|e| e.to_string())?;
        Ok(Servo::Continuous { design, limits: ControlLimits::default(), z: [0.0; 3] })
    }

    /// Hover controls of the design model.
    pub fn trim_controls(&self) -> Controls {
        match self {
            Servo::Continuous { design, .. } => design.plant.operating_point.controls,
            Servo::Sampled { trim, .. } => *trim,
        }
    }

    /// The (clamped) command for measured state `x` at grid point `k`, without changing the servo (what a
    /// get of the command outputs reports).
    pub fn command(&self, k: u64, refs: &[f64; 3], x: &State) -> Controls {
        match self {
            Servo::Continuous { design, limits, z } => servo_command(design, limits, x, z).0,
            Servo::Sampled { ap, .. } => {
                let mut ap = ap.clone();
                ap.set_references(*refs);
                ap.observe(k, x).0
            }
        }
    }

    /// Takes the measurement `x` at grid point `k` and advances the servo over the `dt` that follows;
    /// returns the command to hold over it.
    pub fn advance(&mut self, k: u64, refs: &[f64; 3], x: &State, dt: f64) -> Controls {
        match self {
            Servo::Continuous { design, limits, z } => {
                let (c, clamped) = servo_command(design, limits, x, z);
                let r = integrator_rate(design, refs, x, clamped);
                for i in 0..3 {
                    z[i] += dt * r[i];
                }
                c
            }
            Servo::Sampled { ap, .. } => {
                ap.set_references(*refs);
                ap.observe(k, x).0
            }
        }
    }

    /// RK4 grid steps between the servo's updates (1 for the continuous servo).
    pub fn every(&self) -> u64 {
        match self {
            Servo::Continuous { .. } => 1,
            Servo::Sampled { ap, .. } => ap.every(),
        }
    }

    /// Whether communicating every `m` grid steps keeps the servo's update schedule (always for the
    /// continuous servo, which updates at every communication point).
    pub fn on_schedule(&self, m: u64) -> bool {
        match self {
            Servo::Continuous { .. } => true,
            Servo::Sampled { ap, .. } => ap.on_schedule(m),
        }
    }

    /// The servo's memory, flattened (for serialised FMU state).
    pub fn state(&self) -> Vec<f64> {
        match self {
            Servo::Continuous { z, .. } => z.to_vec(),
            Servo::Sampled { ap, .. } => ap.state(),
        }
    }

    /// Restores [`Servo::state`]; `false` if it does not fit.
    pub fn set_state(&mut self, s: &[f64]) -> bool {
        match self {
            Servo::Continuous { z, .. } if s.len() == 3 => {
                z.copy_from_slice(s);
                true
            }
            Servo::Continuous { .. } => false,
            Servo::Sampled { ap, .. } => ap.set_state(s),
        }
    }
}
