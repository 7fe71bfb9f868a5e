//! What the three FMUs compute, free of any FMI detail: built from a configuration at the end of
//! initialisation, advanced to a communication point, read by value reference.
//!
//! All three integrate the time-periodic model with RK4 on a fixed grid `h = T / steps_per_beat` that is
//! locked to the wing phase (`t = k h`), exactly as `hawkmoth simulate` and `hawkmoth scenario` do. A
//! communication point between grid points returns the state of the last grid point reached.

use crate::variables::*;
use hawkmoth::averaging::Averaged;
use hawkmoth::control::{design_servo, ServoDesign, Weights};
use hawkmoth::dynamics::{Model, Plant, State};
use hawkmoth::kinematics::wing_angles;
use hawkmoth::linearize::linearize;
use hawkmoth::params::{validate_controls, Controls, Params};
use hawkmoth::scenario::{integrator_rate, servo_command, ControlLimits};
use hawkmoth::sim::{rk4_step, LIMITS};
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
}

fn model_of(v: f64, name: &str) -> Result<Model, String> {
    match v as i64 {
        1 => Ok(Model::M1),
        2 => Ok(Model::M2),
        other => Err(format!("{name} must be 1 or 2, got {other}")),
    }
}

impl Config {
    /// Reads and validates the configuration from the variable values (`get` by value reference).
    pub fn read(kind: ModelKind, get: impl Fn(u32) -> f64) -> Result<Config, String> {
        let model = model_of(get(VR_MODEL), "model")?;
        let controller_model = match kind {
            ModelKind::ClosedLoop if get(VR_CONTROLLER_MODEL) != 0.0 => {
                model_of(get(VR_CONTROLLER_MODEL), "controller_model")?
            }
            _ => model,
        };
        let spb = get(VR_STEPS);
        if !(4.0..=100_000.0).contains(&spb) {
            return Err(format!("steps_per_beat must be in 4..=100000, got {spb}"));
        }
        let mut params = Params::default();
        for (i, (name, core, _, _, deg, _)) in VEHICLE.iter().enumerate() {
            let v = get(VR_VEHICLE + i as u32);
            let v = if *deg { v.to_degrees() } else { v };
            params.set(core, v).map_err(|e| format!("{name}: {e}"))?;
        }
        let w: Vec<f64> = (0..10).map(|i| get(VR_WEIGHTS + i)).collect();
        let weights = match kind {
            ModelKind::Plant => Weights::default(),
            _ => Weights::from_slices(&w[..7], &w[7..]).map_err(|e| e.to_string())?,
        };
        Ok(Config { model, controller_model, steps_per_beat: spb as u32, params, weights })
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
}

impl PlantSim {
    /// Trims the configuration and starts on the periodic orbit through the trim, at grid step `k0`.
    pub fn new(cfg: &Config, k0: u64) -> Result<PlantSim, String> {
        let plant = Plant::new(cfg.params, cfg.model).map_err(|e| e.to_string())?;
        let avg = Averaged::first(plant.clone());
        let t = trim(&avg, 0.0).map_err(|e| e.to_string())?;
        let x0 = avg.periodic_start(&t.state, &t.controls).map_err(|e| e.to_string())?;
        let h = plant.period() / cfg.steps_per_beat as f64;
        Ok(PlantSim { plant, trim: t, h, k: k0, x: [x0[0], x0[1], x0[2], x0[3], 0.0, 0.0], applied: t.controls })
    }

    /// Grid step (s).
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Body state.
    pub fn body(&self) -> State {
        [self.x[0], self.x[1], self.x[2], self.x[3]]
    }

    /// One RK4 step with controls `c`; position rides along (it does not feed back).
    pub fn step(&mut self, c: &Controls) -> Result<(), String> {
        validate_controls(c).map_err(|e| format!("stroke command out of range: {e}"))?;
        let t = self.k as f64 * self.h;
        let plant = &self.plant;
        let f = |t: f64, y: &[f64; 6]| -> [f64; 6] {
            let d = plant.rhs(t, &[y[0], y[1], y[2], y[3]], c);
            let (s, co) = y[2].sin_cos();
            [d[0], d[1], d[2], d[3], co * y[0] + s * y[1], -s * y[0] + co * y[1]]
        };
        let next = rk4_step(&f, t, &self.x, self.h);
        if !next[..4].iter().zip(LIMITS.iter()).all(|(v, l)| v.is_finite() && v.abs() <= *l) {
            return Err(format!(
                "the vehicle left the model's domain at t = {:.6} s (state {:?})",
                t + self.h,
                &next[..4]
            ));
        }
        self.x = next;
        self.k += 1;
        self.applied = *c;
        Ok(())
    }

    /// Grid steps needed to reach `t_end` (s).
    pub fn steps_to(&self, t_end: f64) -> u64 {
        let target = (t_end / self.h * (1.0 + 1e-12) + 1e-9).floor();
        if target <= self.k as f64 {
            0
        } else {
            target as u64 - self.k
        }
    }

    /// A plant output by value reference.
    pub fn output(&self, vr: u32) -> Option<f64> {
        let t = self.k as f64 * self.h;
        let i = vr.checked_sub(VR_PLANT_OUT)? as usize;
        Some(match i {
            0..=5 => self.x[i],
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
            _ => return None,
        })
    }
}

/// The LQ servo designed on a model's averaged hover linearisation, with its integrator state.
#[derive(Debug, Clone)]
pub struct Servo {
    design: ServoDesign,
    limits: ControlLimits,
    /// Integrals of the tracking errors.
    pub z: [f64; 3],
}

impl Servo {
    /// Designs the servo.
    pub fn new(cfg: &Config) -> Result<Servo, String> {
        let plant = Plant::new(cfg.params, cfg.controller_model).map_err(|e| e.to_string())?;
        let avg = Averaged::first(plant);
        let t = trim(&avg, 0.0).map_err(|e| e.to_string())?;
        let design = design_servo(&linearize(&avg, &t), &cfg.weights).map_err(|e| e.to_string())?;
        Ok(Servo { design, limits: ControlLimits::default(), z: [0.0; 3] })
    }

    /// Trim controls of the design model.
    pub fn trim_controls(&self) -> Controls {
        self.design.plant.operating_point.controls
    }

    /// The (clamped) command for measured state `x`.
    pub fn command(&self, x: &State) -> (Controls, bool) {
        servo_command(&self.design, &self.limits, x, &self.z)
    }

    /// Forward-Euler update of the integrators over `dt` with the measurement held.
    pub fn integrate(&mut self, refs: &[f64; 3], x: &State, dt: f64) {
        let (_, clamped) = self.command(x);
        let r = integrator_rate(&self.design, refs, x, clamped);
        for i in 0..3 {
            self.z[i] += dt * r[i];
        }
    }
}
