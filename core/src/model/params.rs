//! Physical parameters (Table 2.1) and the wing stroke (eqs. 2.24–2.25, Table 4.1), validated.
//!
//! Every parameter has a name, a unit and a rule in [`PARAMETERS`]; the CLI, the service and the FMU all
//! set parameters through [`Params::set`], so a name means the same thing everywhere. Names that end in
//! `_deg` take degrees; everything else is SI.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_PI_2;

/// Mass, geometry and environment of the vehicle (Table 2.1 plus what the thesis leaves implicit).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vehicle {
    /// Body mass `M_b` (kg).
    pub body_mass: f64,
    /// Body pitch inertia `I_by` about the body C.G. (kg m²).
    pub body_inertia_y: f64,
    /// Mass of one wing `M_w` (kg).
    pub wing_mass: f64,
    /// Wing semispan `b_w` (m).
    pub wing_span: f64,
    /// Wing chord `c_w` (m).
    pub wing_chord: f64,
    /// Normalised spanwise centre of pressure `r̂₂` (–).
    pub r2_hat: f64,
    /// Normalised radius of the wing area's third moment `r̂₃` (–), for the blade-element flap moment. Not in
    /// the thesis: Ellington's (1984) correlation for insect wings, `r̂₃ = 0.929 r̂₂^0.732`, at `r̂₂ = 0.525`.
    pub r3_hat: f64,
    /// Body length `L` (m).
    pub body_length: f64,
    /// Body radius `r₁` (m); also the lateral hinge offset of eq. 2.27.
    pub body_radius: f64,
    /// Wing hinge `x_b` coordinate from the C.G., `l₁` (m).
    pub hinge_offset: f64,
    /// Body centre of pressure behind the C.G., `l₂` (m); used only by the parasitic forces (2.48).
    pub body_cp_offset: f64,
    /// Area of one wing `A_w` (m²).
    pub wing_area: f64,
    /// Air density `ρ` (kg/m³); not given in the thesis, ISA sea level by default.
    pub air_density: f64,
    /// Gravitational acceleration (m/s²).
    pub gravity: f64,
    /// Steady wind, horizontal component (m/s): the air's velocity along `x_e`, the direction of `+w` at
    /// hover (`crate::model::wind`). Zero: still air, as the thesis.
    pub wind_horizontal: f64,
    /// Steady wind, vertical component (m/s, positive up).
    pub wind_vertical: f64,
    /// Body drag coefficient `C_db` of eq. 2.48 (–); only used when parasitic forces are on.
    pub body_drag_coefficient: f64,
    /// Body lift coefficient `C_lb` of eq. 2.48 (–); only used when parasitic forces are on.
    pub body_lift_coefficient: f64,
    /// Projected body area `A` of eq. 2.48 (m²).
    pub body_area: f64,
    /// Whether the body parasitic forces of eq. 2.48 act (off at hover, as in the thesis).
    pub body_forces: bool,
    /// Whether the wing's pitch rate `α̇` moves its centre of pressure in eq. 2.34.
    pub pitch_rate_aero: bool,
    /// Whether the body's pitch rate `q` enters the wing velocity of eq. 2.34.
    pub body_rate_aero: bool,
    /// Model 3: whether the aerodynamic flap moment about the hinge takes the blade-element moment arm
    /// `r̂₃³/r̂₂² · b` instead of the force's point of application `r̂₂ · b`.
    pub blade_element_flap_moment: bool,
    /// Model 3: whether the flap row carries the air's added mass (strip theory, the plate's motion normal to
    /// itself from flapping).
    pub flap_added_mass: bool,
}

/// Wing-stroke parameters: the six of eq. 4.6, plus the sharpness of the pitch flip in eq. 2.25.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stroke {
    /// Flapping frequency `ω/2π` (Hz).
    pub frequency_hz: f64,
    /// Stroke plane angle `β` (rad), measured from `+x_b`.
    pub stroke_plane: f64,
    /// Flapping amplitude `φ_m` (rad).
    pub flap_amplitude: f64,
    /// Flapping offset `φ₀` (rad) — control 1.
    pub flap_offset: f64,
    /// Pitch magnitude `α_m` (rad) — control 2.
    pub pitch_amplitude: f64,
    /// Pitch offset `α₀` (rad) — control 3.
    pub pitch_offset: f64,
    /// Sharpness of the `tanh` pitch flip in eq. 2.25 (4.5 in the thesis).
    pub pitch_sharpness: f64,
}

/// The three stroke controls `[φ₀, α_m, α₀]` (rad), in the order of eq. 4.8.
pub type Controls = [f64; 3];

/// Names of the controls, in order.
pub const CONTROL_NAMES: [&str; 3] = ["phi_0", "alpha_m", "alpha_0"];

impl Stroke {
    /// The controls `[φ₀, α_m, α₀]`.
    pub fn controls(&self) -> Controls {
        [self.flap_offset, self.pitch_amplitude, self.pitch_offset]
    }

    /// The same stroke with other controls.
    pub fn with_controls(mut self, c: Controls) -> Self {
        self.flap_offset = c[0];
        self.pitch_amplitude = c[1];
        self.pitch_offset = c[2];
        self
    }

    /// Angular flapping frequency `ω` (rad/s).
    pub fn omega(&self) -> f64 {
        std::f64::consts::TAU * self.frequency_hz
    }

    /// Wing-beat period `T` (s).
    pub fn period(&self) -> f64 {
        1.0 / self.frequency_hz
    }
}

/// Everything that defines one configuration of the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Params {
    /// Mass, geometry, environment.
    pub vehicle: Vehicle,
    /// Wing stroke; its controls are the starting point of a trim.
    pub stroke: Stroke,
}

impl Default for Vehicle {
    /// Table 2.1 (Ellington 1984a hawkmoth).
    fn default() -> Self {
        let body_length = 42.1e-3;
        Vehicle {
            body_mass: 1554e-6,
            body_inertia_y: 2.435e-7,
            wing_mass: 47e-6,
            wing_span: 51.9e-3,
            wing_chord: 18.4e-3,
            r2_hat: 0.525,
            r3_hat: 0.580,
            body_length,
            body_radius: 6e-3,
            hinge_offset: 0.2846 * body_length,
            body_cp_offset: 0.3676 * body_length,
            wing_area: 947.8e-6,
            air_density: 1.225,
            gravity: 9.81,
            wind_horizontal: 0.0,
            wind_vertical: 0.0,
            body_drag_coefficient: 1.0,
            body_lift_coefficient: 0.0,
            body_area: body_length * 2.0 * 6e-3,
            body_forces: false,
            pitch_rate_aero: true,
            body_rate_aero: true,
            blade_element_flap_moment: false,
            flap_added_mass: false,
        }
    }
}

impl Default for Stroke {
    /// The hover stroke of Table 4.1 (the trim solves for `α_m`, `φ₀`, `α₀`).
    fn default() -> Self {
        Stroke {
            frequency_hz: 30.0,
            stroke_plane: (-90f64).to_radians(),
            flap_amplitude: 50f64.to_radians(),
            flap_offset: 0.0,
            pitch_amplitude: 25.219f64.to_radians(),
            pitch_offset: 0.0,
            pitch_sharpness: 4.5,
        }
    }
}

/// How a parameter is checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rule {
    /// Any finite value.
    Finite,
    /// Strictly positive.
    Positive,
    /// Zero or positive.
    NonNegative,
    /// Inside the closed interval (SI / radians).
    Between(f64, f64),
    /// Inside the open interval (SI / radians).
    Inside(f64, f64),
    /// 0 or 1 (a switch).
    Switch,
}

impl Rule {
    fn check(self, name: &'static str, v: f64) -> Result<()> {
        if !v.is_finite() {
            return Err(Error::NotFinite { name, value: v });
        }
        let (ok, expected) = match self {
            Rule::Finite => (true, ""),
            Rule::Positive => (v > 0.0, "must be > 0"),
            Rule::NonNegative => (v >= 0.0, "must be >= 0"),
            Rule::Between(lo, hi) if !(v >= lo && v <= hi) => {
                return Err(Error::Range { name, value: v, lo, hi, closed: true })
            }
            Rule::Inside(lo, hi) if !(v > lo && v < hi) => {
                return Err(Error::Range { name, value: v, lo, hi, closed: false })
            }
            Rule::Between(..) | Rule::Inside(..) => (true, ""),
            Rule::Switch => (v == 0.0 || v == 1.0, "must be 0 or 1"),
        };
        if ok {
            Ok(())
        } else {
            Err(Error::OutOfRange { name, value: v, expected })
        }
    }
}

/// One settable parameter: its name, unit, rule and accessors.
pub struct ParamSpec {
    /// Name used on the command line, in the service and in the FMU.
    pub name: &'static str,
    /// Unit of the value as given (degrees for `_deg` names).
    pub unit: &'static str,
    /// One-line description, with the thesis symbol.
    pub description: &'static str,
    /// Range rule, applied to the SI/radian value.
    pub rule: Rule,
    /// Whether the public value is in degrees (converted to radians inside).
    pub degrees: bool,
    get: fn(&Params) -> f64,
    set: fn(&mut Params, f64),
}

impl ParamSpec {
    /// Reports an error's value in the parameter's public unit (degrees for `_deg` names).
    fn public_error(&self, e: Error) -> Error {
        match e {
            Error::OutOfRange { name, value, expected } if self.degrees => {
                Error::OutOfRange { name, value: value.to_degrees(), expected }
            }
            Error::Range { name, value, lo, hi, closed } if self.degrees => Error::Range {
                name,
                value: value.to_degrees(),
                lo: (lo.to_degrees() * 1e6).round() / 1e6,
                hi: (hi.to_degrees() * 1e6).round() / 1e6,
                closed,
            },
            other => other,
        }
    }

    /// Checks an SI/radian value against this parameter's rule.
    pub fn rule_check(&self, value: f64) -> Result<()> {
        self.rule.check(self.name, value).map_err(|e| self.public_error(e))
    }

    /// Value in public units (degrees for `_deg` names).
    pub fn get(&self, p: &Params) -> f64 {
        let v = (self.get)(p);
        if self.degrees {
            v.to_degrees()
        } else {
            v
        }
    }
}

macro_rules! spec {
    ($name:literal, $unit:literal, $desc:literal, $rule:expr, $deg:literal, $($path:ident).+) => {
        ParamSpec {
            name: $name,
            unit: $unit,
            description: $desc,
            rule: $rule,
            degrees: $deg,
            get: |p| p.$($path).+,
            set: |p, v| p.$($path).+ = v,
        }
    };
}

const DEG90: f64 = FRAC_PI_2;

/// Every settable parameter. Angles with `_deg` names are given in degrees and checked in radians.
pub const PARAMETERS: &[ParamSpec] = &[
    spec!("body_mass", "kg", "body mass M_b", Rule::Positive, false, vehicle.body_mass),
    spec!("body_inertia_y", "kg m^2", "body pitch inertia I_by", Rule::Positive, false, vehicle.body_inertia_y),
    spec!("wing_mass", "kg", "mass of one wing M_w", Rule::NonNegative, false, vehicle.wing_mass),
    spec!("wing_span", "m", "wing semispan b_w", Rule::Positive, false, vehicle.wing_span),
    spec!("wing_chord", "m", "wing chord c_w", Rule::Positive, false, vehicle.wing_chord),
    spec!("r2_hat", "1", "normalised centre of pressure r2", Rule::Between(0.0, 1.0), false, vehicle.r2_hat),
    spec!(
        "r3_hat",
        "1",
        "normalised third-moment radius r3 (blade-element flap moment; Ellington's correlation)",
        Rule::Between(0.0, 1.0),
        false,
        vehicle.r3_hat
    ),
    spec!("body_length", "m", "body length L", Rule::Positive, false, vehicle.body_length),
    spec!("body_radius", "m", "body radius r1", Rule::NonNegative, false, vehicle.body_radius),
    spec!("hinge_offset", "m", "wing hinge x_b coordinate l1", Rule::Finite, false, vehicle.hinge_offset),
    spec!(
        "body_cp_offset",
        "m",
        "body centre of pressure behind the C.G. l2",
        Rule::Finite,
        false,
        vehicle.body_cp_offset
    ),
    spec!("wing_area", "m^2", "area of one wing A_w", Rule::Positive, false, vehicle.wing_area),
    spec!("air_density", "kg/m^3", "air density rho", Rule::Positive, false, vehicle.air_density),
    spec!("gravity", "m/s^2", "gravitational acceleration g", Rule::NonNegative, false, vehicle.gravity),
    spec!(
        "wind_horizontal",
        "m/s",
        "steady wind along x_e (+w at hover)",
        Rule::Between(-20.0, 20.0),
        false,
        vehicle.wind_horizontal
    ),
    spec!("wind_vertical", "m/s", "steady wind, up", Rule::Between(-20.0, 20.0), false, vehicle.wind_vertical),
    spec!(
        "body_drag_coefficient",
        "1",
        "body drag coefficient C_db (eq. 2.48)",
        Rule::NonNegative,
        false,
        vehicle.body_drag_coefficient
    ),
    spec!(
        "body_lift_coefficient",
        "1",
        "body lift coefficient C_lb (eq. 2.48)",
        Rule::Finite,
        false,
        vehicle.body_lift_coefficient
    ),
    spec!("body_area", "m^2", "projected body area A (eq. 2.48)", Rule::NonNegative, false, vehicle.body_area),
    spec!("frequency_hz", "Hz", "flapping frequency omega/2pi", Rule::Positive, false, stroke.frequency_hz),
    spec!(
        "stroke_plane_deg",
        "deg",
        "stroke plane angle beta",
        Rule::Between(-DEG90, DEG90),
        true,
        stroke.stroke_plane
    ),
    spec!(
        "flap_amplitude_deg",
        "deg",
        "flapping amplitude phi_m",
        Rule::Inside(0.0, DEG90 + 1e-12),
        true,
        stroke.flap_amplitude
    ),
    spec!(
        "flap_offset_deg",
        "deg",
        "flapping offset phi_0",
        Rule::Between(-DEG90 / 2.0, DEG90 / 2.0),
        true,
        stroke.flap_offset
    ),
    spec!(
        "pitch_amplitude_deg",
        "deg",
        "pitch magnitude alpha_m",
        Rule::Inside(0.0, DEG90),
        true,
        stroke.pitch_amplitude
    ),
    spec!(
        "pitch_offset_deg",
        "deg",
        "pitch offset alpha_0",
        Rule::Between(-DEG90 / 2.0, DEG90 / 2.0),
        true,
        stroke.pitch_offset
    ),
    spec!(
        "pitch_sharpness",
        "1",
        "sharpness of the tanh pitch flip (4.5, eq. 2.25)",
        Rule::Positive,
        false,
        stroke.pitch_sharpness
    ),
];

macro_rules! switch {
    ($name:literal, $desc:literal, $field:ident) => {
        ParamSpec {
            name: $name,
            unit: "1",
            description: $desc,
            rule: Rule::Switch,
            degrees: false,
            get: |p| f64::from(u8::from(p.vehicle.$field)),
            set: |p, v| p.vehicle.$field = v != 0.0,
        }
    };
}

/// Model switches, 0 or 1, settable like parameters.
pub static SWITCHES: &[ParamSpec] = &[
    switch!("body_forces", "parasitic body forces of eq. 2.48 on (1) or off (0)", body_forces),
    switch!(
        "pitch_rate_aero",
        "wing pitch rate moves the centre of pressure in eq. 2.34 (1) or is dropped (0)",
        pitch_rate_aero
    ),
    switch!(
        "blade_element_flap_moment",
        "Model 3: the flap moment's arm is r3^3/r2^2 b (1, blade elements) or r2 b (0, the force's point)",
        blade_element_flap_moment
    ),
    switch!("flap_added_mass", "Model 3: the flap row carries the air's added mass (1) or not (0)", flap_added_mass),
    switch!(
        "body_rate_aero",
        "body pitch rate enters the wing velocity of eq. 2.34 (1) or is dropped (0)",
        body_rate_aero
    ),
];

/// Every parameter and switch.
pub fn all_parameters() -> impl Iterator<Item = &'static ParamSpec> {
    PARAMETERS.iter().chain(SWITCHES.iter())
}

/// Looks a parameter up by name.
pub fn spec(name: &str) -> Result<&'static ParamSpec> {
    all_parameters().find(|s| s.name == name).ok_or_else(|| Error::UnknownName {
        kind: "parameter",
        got: crate::error::echo(name),
        expected: all_parameters().map(|s| s.name).collect::<Vec<_>>().join(", "),
    })
}

impl Params {
    /// Sets one parameter by name, in public units, and re-validates the whole set.
    /// On error nothing changes.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        let s = spec(name)?;
        let si = if s.degrees { value.to_radians() } else { value };
        s.rule.check(s.name, si).map_err(|e| s.public_error(e))?;
        let mut next = *self;
        (s.set)(&mut next, si);
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Reads one parameter by name, in public units.
    pub fn get(&self, name: &str) -> Result<f64> {
        Ok(spec(name)?.get(self))
    }

    /// Parses `NAME=VALUE` and applies it.
    pub fn apply_override(&mut self, assignment: &str) -> Result<()> {
        let (name, v) = parse_assignment("param", assignment)?;
        self.set(name, v)
    }

    /// Checks every parameter against its rule, plus the cross-parameter rules.
    pub fn validate(&self) -> Result<()> {
        for s in PARAMETERS {
            s.rule.check(s.name, (s.get)(self)).map_err(|e| s.public_error(e))?;
        }
        let v = &self.vehicle;
        if v.wing_chord / 4.0 > v.wing_span {
            return Err(Error::OutOfRange {
                name: "wing_chord",
                value: v.wing_chord,
                expected: "chord/4 must be shorter than the semispan",
            });
        }
        Ok(())
    }

    /// Default parameters with the given overrides applied in order.
    pub fn with_overrides<S: AsRef<str>>(overrides: &[S]) -> Result<Self> {
        let mut p = Params::default();
        for o in overrides {
            p.apply_override(o.as_ref())?;
        }
        Ok(p)
    }
}

/// Splits one `NAME=VALUE` item of the option `option` (`param`, `command`, `perturb`) and reads the value
/// as a number; the one parser of every such option. Errors repeat the input.
pub fn parse_assignment<'a>(option: &str, item: &'a str) -> Result<(&'a str, f64)> {
    let bad = |expected| Error::Parse { name: option.to_string(), input: crate::error::echo(item), expected };
    let (name, value) = item.split_once('=').ok_or_else(|| bad("expected NAME=VALUE"))?;
    let v: f64 = value.trim().parse().map_err(|_| bad("the value is not a number"))?;
    Ok((name.trim(), v))
}

/// Checks a control vector against the stroke's parameter rules (the stroke-parametrisation domain of
/// docs/model.md).
pub fn validate_controls(c: &Controls) -> Result<()> {
    (0..3).try_for_each(|i| check_control(i, c[i]))
}

/// The parameters whose rules bound the controls `[φ₀, α_m, α₀]`.
const CONTROL_PARAMETERS: [&str; 3] = ["flap_offset_deg", "pitch_amplitude_deg", "pitch_offset_deg"];

/// Checks control `i` of `[φ₀, α_m, α₀]` (rad) against its parameter's rule.
pub fn check_control(i: usize, value: f64) -> Result<()> {
    spec(CONTROL_PARAMETERS[i])?.rule_check(value)
}
