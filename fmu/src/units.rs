//! What each FMU computes, one arm each, under the shared FMI state machine of [`crate::instance`]: the
//! plants (`HawkmothPlant`, `HawkmothDrivenPlant`: core's model on its grid), the controller
//! (`HawkmothController`: core's control law, sampled at each communication point) and the closed loop
//! (`HawkmothClosedLoop`: the law and the plant on one grid). Built from the configuration at the end of
//! initialisation; stepped to a communication point; read by value reference; saved and restored.

use crate::models::{servo, PlantSim, Setup, WindSetup};
use crate::variables::{ModelKind, Vr, VR_CMD_OUT};
use hawkmoth::flight::law::Law;

/// The simulation of one FMU.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per instance; boxing would buy nothing
pub enum Sim {
    /// Either plant, driven by its inputs.
    Plant(PlantSim),
    /// The servo alone, fed the measured state.
    Controller { servo: Law },
    /// The servo flying the plant.
    Closed { plant: PlantSim, servo: Law },
    /// The wind, at the current communication point `t`; with turbulence, generated until `until`.
    Wind { wind: hawkmoth::model::wind::Wind, t: f64, until: Option<f64> },
}

/// What the instance's variables hold at a communication point.
#[derive(Debug, Clone, Copy)]
pub struct Io {
    /// References `[u, w, θ]`.
    pub refs: [f64; 3],
    /// The measured body state (the controller's inputs).
    pub meas: [f64; 4],
    /// The plant's stroke inputs (deviations), and the driven plant's hinge-torque deviation.
    pub stroke: [f64; 3],
    pub torque: f64,
    /// The plant's wind inputs.
    pub air: hawkmoth::model::wind::Air,
    /// The controller's grid points per second (its steps per beat times the frequency).
    pub per_grid: f64,
}

/// What a step reports besides its success.
#[derive(Debug, Default)]
pub struct Stepped {
    /// Whether a servo command ends the step on its limit (`None` without a servo).
    pub clamped: Option<bool>,
    /// A warning to log once: the communication step does not keep the servo's update schedule.
    pub late_updates: bool,
}

impl Sim {
    /// Builds the FMU `kind` set up by `setup`, starting at `start_time` (s), with the inputs in `io`.
    pub fn build(kind: ModelKind, setup: &Setup, start_time: f64, io: &Io) -> Result<Sim, String> {
        let cfg = match setup {
            Setup::Vehicle(cfg) => cfg,
            Setup::Wind(WindSetup { spec, record }) => {
                let until = spec.turbulence.is_some().then_some(*record);
                let wind = spec.build(until.unwrap_or(0.0)).map_err(|e| e.to_string())?;
                return Ok(Sim::Wind { wind, t: start_time, until });
            }
        };
        let plant = || -> Result<PlantSim, String> {
            let mut p = PlantSim::new(cfg, 0)?;
            p.start_at((start_time / p.h()).round().max(0.0) as u64)?;
            Ok(p)
        };
        Ok(match kind {
            ModelKind::Plant => Sim::Plant(plant()?),
            ModelKind::DrivenPlant => {
                // The torque outputs read the input from initialisation on.
                let mut p = plant()?;
                p.hold(&p.inputs(&io.stroke, io.torque), io.air)?;
                Sim::Plant(p)
            }
            ModelKind::Controller => Sim::Controller { servo: servo(cfg)? },
            ModelKind::ClosedLoop => Sim::Closed { plant: plant()?, servo: servo(cfg)? },
            ModelKind::Wind => return Err("the wind FMU is built from its wind parameters".into()),
        })
    }

    /// The plant, if this FMU has one.
    pub fn plant(&self) -> Option<&PlantSim> {
        match self {
            Sim::Plant(p) | Sim::Closed { plant: p, .. } => Some(p),
            Sim::Controller { .. } | Sim::Wind { .. } => None,
        }
    }

    /// The value of output `vr` at grid point `k` of the controller (the plants know their own).
    pub fn output(&self, vr: Vr, k: u64, io: &Io) -> Option<f64> {
        match self {
            Sim::Plant(p) => p.output(vr),
            Sim::Controller { servo } => command_output(servo, k, &io.refs, &io.meas, vr),
            Sim::Closed { plant, servo } => {
                plant.output(vr).or_else(|| command_output(servo, plant.k(), &io.refs, &plant.body(), vr))
            }
            Sim::Wind { wind, t, .. } => {
                vr.index_from(crate::variables::VR_WIND_OUT).filter(|i| *i < 2).map(|i| wind.at(*t)[i])
            }
        }
    }

    /// The communication step from `t` over `h` (s). The controller samples on its grid: a communication
    /// point off it is refused, and a step that skips update instants updates late (`late_updates`).
    pub fn step(&mut self, t: f64, h: f64, io: &Io) -> Result<Stepped, String> {
        let t_end = t + h;
        match self {
            Sim::Plant(p) => {
                let u = p.inputs(&io.stroke, io.torque);
                (0..p.steps_to(t_end)).try_for_each(|_| p.step(&u, io.air))?;
                p.settle(t_end, &u, io.air)?;
                Ok(Stepped::default())
            }
            Sim::Controller { servo } => {
                let (g, m) = (t * io.per_grid, h * io.per_grid);
                let on_grid = |v: f64| (v - v.round()).abs() < 1e-6;
                if servo.every() > 1 && !(on_grid(g) && on_grid(m)) {
                    return Err(format!(
                        "the beat-synchronous servo samples on its RK4 grid (step {} s): communication point {t} or step {h} is not on it",
                        1.0 / io.per_grid
                    ));
                }
                servo.set_references(io.refs);
                let clamped = servo.update(g.round().max(0.0) as u64, &io.meas, h).1;
                Ok(Stepped { clamped: Some(clamped), late_updates: !servo.on_schedule(m.round() as u64) })
            }
            Sim::Closed { plant, servo } => {
                servo.set_references(io.refs);
                for _ in 0..plant.steps_to(t_end) {
                    let (c, _) = servo.update(plant.k(), &plant.grid_body(), plant.h());
                    plant.step(&c, io.air)?;
                }
                // Between grid points: the command the next grid step will hold, over the partial step.
                let (c, on_limit) = servo.peek(plant.k(), &plant.grid_body(), io.refs);
                plant.settle(t_end, &c, io.air)?;
                Ok(Stepped { clamped: Some(on_limit), late_updates: false })
            }
            Sim::Wind { t: now, until, .. } => {
                if let Some(end) = until.filter(|end| t_end > *end + 1e-9) {
                    return Err(format!(
                        "the turbulence record ends at {end} s (turbulence_record): a step to {t_end} s is past it; set turbulence_record to the experiment's length"
                    ));
                }
                *now = t_end;
                Ok(Stepped::default())
            }
        }
    }

    /// RK4 grid steps of the servo between updates (1 without a sampled servo).
    pub fn update_interval(&self) -> u64 {
        match self {
            Sim::Controller { servo } | Sim::Closed { servo, .. } => servo.every(),
            Sim::Plant(_) | Sim::Wind { .. } => 1,
        }
    }

    /// The dynamic state: the plant's ([`PlantSim::save`]), then the servo's memory.
    pub fn state(&self) -> Vec<f64> {
        match self {
            Sim::Plant(p) => p.save(),
            Sim::Controller { servo } => servo.state(),
            Sim::Closed { plant, servo } => {
                let mut z = plant.save();
                z.extend(servo.state());
                z
            }
            Sim::Wind { t, .. } => vec![*t],
        }
    }

    /// Restores [`Sim::state`]; why not, if it does not fit.
    pub fn set_state(&mut self, d: &[f64]) -> Result<(), String> {
        match self {
            Sim::Plant(p) => match p.restore(d)? {
                used if used == d.len() => Ok(()),
                _ => Err("trailing values after the plant's state".into()),
            },
            Sim::Controller { servo } => servo.set_state(d).map_err(|e| e.to_string()),
            Sim::Closed { plant, servo } => {
                let used = plant.restore(d)?;
                servo.set_state(&d[used..]).map_err(|e| e.to_string())
            }
            Sim::Wind { t, .. } => match d {
                [v] if v.is_finite() && *v >= 0.0 => {
                    *t = *v;
                    Ok(())
                }
                _ => Err("the wind's state is its time: one finite value >= 0".into()),
            },
        }
    }
}

/// A command output of the servo at grid point `k` for measured state `x`: the deviations from its trim,
/// and whether a command is on its limit.
fn command_output(servo: &Law, k: u64, refs: &[f64; 3], x: &[f64; 4], vr: Vr) -> Option<f64> {
    let i = vr.index_from(VR_CMD_OUT)?;
    let (c, clamped) = servo.peek(k, x, *refs);
    match i {
        0..=2 => Some(c[i] - servo.trim_controls()[i]),
        3 => Some(f64::from(u8::from(clamped))),
        _ => None,
    }
}
