//! Model 3 as a plant with the hinge torque as its input, for whoever closes the flap loop themselves (the
//! driven-plant FMU, `hawkmoth simulate --model m3`).
//!
//! Left at zero input a torque-driven plant must hover, as the Model 1–2 plants do at zero stroke deviation.
//! So the input is the torque's deviation from a hover feedforward `τ*(t)`: the motor torque per wing that
//! holds Model 2's exact hover stroke (eq. 2.24) on Model 3, by inverse dynamics of the flap row along Model
//! 2's exact hover orbit. With `τ*` the vehicle, started on that orbit with `φ`, `φ̇` from eq. 2.24, is on a
//! solution of Model 3: Model 2's orbit. `τ*` is tabulated at every time the phase-locked RK4 grid evaluates
//! (grid points and half steps, the orbit state at a half step from a partial RK4 step), so a grid step reads
//! it exactly; any other time (an off-grid communication point) reads the trigonometric interpolant through
//! the table.
//!
//! The drive's flap dynamics are damped (`B`, the air), so the flap settles onto the forced motion on its own;
//! the body is as unstable as Model 2's hover.

use crate::analysis::beatmap::ExactHover;
use crate::error::Result;
use crate::integrate::stepper::Stepper;
use crate::model::kinematics::wing_angles;
use crate::model::model3::{Actuator, Plant3, State3};
use crate::model::params::{Controls, Params};
use crate::model::wind::Air;

/// The hover torque `τ*(t)` per wing (N m) over one beat, tabulated at `2 n` equally spaced phases.
#[derive(Debug, Clone)]
pub struct HoverTorque {
    period: f64,
    table: Vec<f64>,
}

impl HoverTorque {
    /// `τ*` at `t` (s): the table entry when `t` is one of its phases, else the trigonometric interpolant.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        let m = self.table.len();
        let pos = (t / self.period).rem_euclid(1.0) * m as f64;
        let j = pos.round();
        if (pos - j).abs() < 1e-7 {
            return self.table[j as usize % m];
        }
        self.interpolate(pos)
    }

    /// The trigonometric interpolant (even number of nodes: the Nyquist term is split evenly) at table
    /// position `pos`: `Σ_j τ_j D(pos − j)` with the periodic Dirichlet kernel.
    fn interpolate(&self, pos: f64) -> f64 {
        let m = self.table.len() as f64;
        self.table
            .iter()
            .enumerate()
            .map(|(j, v)| {
                let d = std::f64::consts::PI * (pos - j as f64) / m;
                v * (m * d).sin() / (m * d.tan())
            })
            .sum()
    }

    /// The table: `τ*` at `t = j T / (2 n)`, `j = 0 … 2n − 1`.
    pub fn table(&self) -> &[f64] {
        &self.table
    }
}

/// Model 3 driven by the hover feedforward plus an input torque deviation.
#[derive(Debug, Clone)]
pub struct DrivenPlant {
    plant: Plant3,
    feedforward: HoverTorque,
    controls: Controls,
    start: State3,
}

/// The inputs of [`DrivenPlant`]: the torque per wing beyond the hover feedforward (N m), and the pitch
/// controls `α_m`, `α₀` (rad, absolute).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveInput {
    /// Motor torque per wing minus `τ*(t)` (N m).
    pub torque: f64,
    /// Pitch magnitude `α_m` (rad).
    pub alpha_m: f64,
    /// Pitch offset `α₀` (rad).
    pub alpha_0: f64,
}

impl DrivenPlant {
    /// Model 3 with `actuator`, driven about Model 2's exact hover `hover` of the same parameters (its grid
    /// is the hover's).
    pub fn new(params: &Params, actuator: &Actuator, hover: &ExactHover) -> Result<DrivenPlant> {
        let plant = Plant3::new(*params, *actuator)?;
        let c = hover.controls;
        let n = hover.map.steps_per_beat;
        let body = plant.body();
        let stroke = body.stroke(&c);
        let f = |t: f64, y: &[f64; 4]| body.rhs(t, y, &c);
        let torque = |t: f64, x: &[f64; 4]| -> Result<f64> {
            let a = wing_angles(&stroke, t);
            Ok(plant.torque_for(t, &[x[0], x[1], x[2], x[3], a.phi, a.phi_dot], a.phi_ddot, &c)?.0)
        };
        let mut stepper = Stepper::new(plant.period(), n, hover.map.start);
        let mut table = Vec::with_capacity(2 * n);
        for _ in 0..n {
            let t = stepper.time();
            table.push(torque(t, stepper.state())?);
            let half = t + 0.5 * stepper.h();
            table.push(torque(half, &stepper.state_at(half, &f)?)?);
            stepper.step(&f)?;
        }
        let a = wing_angles(&stroke, 0.0);
        let s = hover.map.start;
        Ok(DrivenPlant {
            feedforward: HoverTorque { period: plant.period(), table },
            start: [s[0], s[1], s[2], s[3], a.phi, a.phi_dot],
            controls: c,
            plant,
        })
    }

    /// The plant.
    pub fn plant(&self) -> &Plant3 {
        &self.plant
    }

    /// The hover feedforward.
    pub fn feedforward(&self) -> &HoverTorque {
        &self.feedforward
    }

    /// Hover controls `[φ₀, α_m, α₀]` (rad): Model 2's exact hover (`φ₀` is the offset of the flap motion
    /// the feedforward produces, not an input).
    pub fn controls(&self) -> &Controls {
        &self.controls
    }

    /// The hover inputs: no torque deviation, the hover pitch controls.
    pub fn hover_input(&self) -> DriveInput {
        DriveInput { torque: 0.0, alpha_m: self.controls[1], alpha_0: self.controls[2] }
    }

    /// The state at `t = 0` on the hover orbit (mid-downstroke).
    pub fn start(&self) -> &State3 {
        &self.start
    }

    /// The motor torque per wing at `t` for input `u` (N m).
    #[inline]
    pub fn torque(&self, t: f64, u: &DriveInput) -> f64 {
        self.feedforward.at(t) + u.torque
    }

    /// `ẋ = f(t, x, u)`.
    #[inline]
    pub fn rhs(&self, t: f64, x: &State3, u: &DriveInput) -> State3 {
        self.rhs_in(t, x, u, Air::STILL)
    }

    /// [`DrivenPlant::rhs`] with the wind `air` held on top of the plant's own.
    #[inline]
    pub fn rhs_in(&self, t: f64, x: &State3, u: &DriveInput, air: Air) -> State3 {
        let c = [self.controls[0], u.alpha_m, u.alpha_0];
        self.plant.rhs_in(t, x, self.torque(t, u), &c, air)
    }
}

/// One kept sample of [`DrivenPlant::simulate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct DrivenSample {
    /// Time (s).
    pub t: f64,
    /// `[u, w, θ, q, φ, φ̇]`.
    pub x: State3,
    /// Motor torque per wing (N m).
    pub torque: f64,
}

impl DrivenPlant {
    /// The same vehicle in a time-varying wind, which [`DrivenPlant::simulate`] holds over each step.
    pub fn with_wind(mut self, wind: std::sync::Arc<crate::model::wind::Wind>) -> Self {
        self.plant = self.plant.with_wind(wind);
        self
    }

    /// Open-loop run from `x0` with the inputs `u` held, in the plant's gusts and turbulence if any: the kept
    /// samples and the divergence, if the run left the model's domain (the samples stop before it).
    pub fn simulate(
        &self,
        x0: &State3,
        u: &DriveInput,
        s: &crate::integrate::sampled::SimSettings,
    ) -> Result<(Vec<DrivenSample>, Option<crate::Error>)> {
        crate::model::dynamics::validate_state(&[x0[0], x0[1], x0[2], x0[3]])?;
        crate::model::periodic::Periodic::check_inputs(self, &[u.torque, u.alpha_m, u.alpha_0])?;
        let mut samples = Vec::new();
        // In the plant's gusts and turbulence, sampled at each grid point and held over the step.
        let body = self.plant.body();
        let diverged = crate::integrate::sampled::integrate_sampled_stepwise(
            |t0| {
                let air = body.wind_held_at(t0);
                move |t: f64, x: &State3| self.rhs_in(t, x, u, air)
            },
            x0,
            self.plant.period(),
            s,
            |t, x| samples.push(DrivenSample { t, x: *x, torque: self.torque(t, u) }),
        )?;
        Ok((samples, diverged))
    }
}

/// Largest torque deviation an input may ask for (N m per wing): a thousand times the hawkmoth's hover peak.
pub const MAX_TORQUE: f64 = 1.0;

/// Model 3's inputs.
pub const INPUT_SIGNALS: [crate::model::periodic::Signal; 3] = [
    crate::model::periodic::Signal {
        name: "d_hinge_torque",
        unit: "N.m",
        description: "motor torque per wing beyond the hover feedforward",
    },
    crate::model::dynamics::STROKE_SIGNALS[1],
    crate::model::dynamics::STROKE_SIGNALS[2],
];

/// Model 3 open loop as adapters step it: `[u, w, θ, q, φ, φ̇]`, inputs `[d_hinge_torque, α_m, α₀]`.
impl crate::model::periodic::Periodic for DrivenPlant {
    fn name(&self) -> &'static str {
        "m3"
    }
    fn states(&self) -> &'static [crate::model::periodic::Signal] {
        &crate::model::model3::STATE_SIGNALS
    }
    fn inputs(&self) -> &'static [crate::model::periodic::Signal] {
        &INPUT_SIGNALS
    }
    fn period(&self) -> f64 {
        self.plant.period()
    }
    fn check_inputs(&self, u: &[f64]) -> Result<()> {
        crate::model::periodic::check_count("inputs", u, 3)?;
        if u[0].abs() > MAX_TORQUE {
            return Err(crate::Error::BadInput {
                name: "d_hinge_torque",
                value: u[0],
                expected: "must be within ±1 N m (the hover torque peaks near 1e-3 N m)",
            });
        }
        crate::model::params::validate_controls(&[self.controls[0], u[1], u[2]])
    }
    #[inline]
    fn rhs(&self, t: f64, x: &[f64], u: &[f64], air: Air, dx: &mut [f64]) {
        let input = DriveInput { torque: u[0], alpha_m: u[1], alpha_0: u[2] };
        dx.copy_from_slice(&DrivenPlant::rhs_in(self, t, &[x[0], x[1], x[2], x[3], x[4], x[5]], &input, air));
    }
    fn wing(&self, t: f64, x: &[f64], u: &[f64], air: Air) -> crate::model::periodic::Wing {
        self.plant.wing_in(t, &[x[0], x[1], x[2], x[3], x[4], x[5]], &[self.controls[0], u[1], u[2]], air)
    }
    fn motor_torque(&self, t: f64, _x: &[f64], u: &[f64]) -> Option<f64> {
        Some(self.feedforward.at(t) + u[0])
    }
    fn tangent(
        &self,
        t: f64,
        x: &[crate::model::dual::Dual],
        u: &[crate::model::dual::Dual],
        air: Air<crate::model::dual::Dual>,
        dx: &mut [crate::model::dual::Dual],
    ) -> Option<crate::model::periodic::Tangent> {
        use crate::model::dual::Real;
        let x: [crate::model::dual::Dual; 6] = std::array::from_fn(|i| x[i]);
        let c = [crate::model::dual::Dual::cst(self.controls[0]), u[1], u[2]];
        let torque = u[0] + self.feedforward.at(t);
        dx.copy_from_slice(&self.plant.rhs_in(t, &x, torque, &c, air));
        Some(crate::model::periodic::Tangent { wing: self.plant.wing_in(t, &x, &c, air), motor_torque: Some(torque) })
    }
}
