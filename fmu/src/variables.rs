//! The one variable table of each model. `modelDescription.xml` (FMI 2.0 and 3.0), the documentation page
//! and the get/set code are all generated from these tables; nobody edits XML by hand.

/// Which FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelKind {
    /// The time-periodic vehicle.
    Plant,
    /// The LQ servo.
    Controller,
    /// Plant and servo together.
    ClosedLoop,
    /// Model 3 with the hinge torque as its input.
    DrivenPlant,
    /// The air: steady wind, gusts and Dryden turbulence as outputs, for the plants' wind inputs.
    Wind,
}

impl ModelKind {
    /// All five.
    pub const ALL: [ModelKind; 5] =
        [ModelKind::Plant, ModelKind::Controller, ModelKind::ClosedLoop, ModelKind::DrivenPlant, ModelKind::Wind];

    /// `modelIdentifier` (also the binary's file name).
    pub fn identifier(self) -> &'static str {
        match self {
            ModelKind::Plant => "HawkmothPlant",
            ModelKind::Controller => "HawkmothController",
            ModelKind::ClosedLoop => "HawkmothClosedLoop",
            ModelKind::DrivenPlant => "HawkmothDrivenPlant",
            ModelKind::Wind => "HawkmothWind",
        }
    }

    /// One-line description.
    pub fn description(self) -> &'static str {
        match self {
            ModelKind::Plant => "Hovering hawkmoth MAV: time-periodic Model 1/2 under quasi-steady wing forces, RK4 locked to the wing beat",
            ModelKind::Controller => "LQ servo with integrators on u, w, theta, designed on the averaged hover model at initialisation",
            ModelKind::ClosedLoop => "Hawkmoth plant flown by its LQ servo (sampled once per integration step)",
            ModelKind::DrivenPlant => "Hovering hawkmoth MAV, Model 3: the flap angle driven through a resonant drive by the hinge torque (input: its deviation from the hover feedforward), time-periodic, RK4 locked to the wing beat",
            ModelKind::Wind => "The air the hawkmoth flies in: steady wind, 1 - cos gusts and Dryden turbulence (MIL-F-8785C, seeded), as the outputs wind_horizontal and wind_vertical that the plants take as inputs",
        }
    }

    /// Its variables.
    pub fn variables(self) -> Vec<Var> {
        let mut v = Vec::new();
        match self {
            ModelKind::Plant => {
                v.extend(configuration());
                v.extend(stroke_inputs());
                v.extend(wind_inputs());
                v.extend(plant_outputs());
                v.extend(derivatives(&PLANT_STATES));
            }
            ModelKind::Controller => {
                v.extend(configuration());
                v.push(feedback_param());
                v.extend(weights());
                v.extend(references());
                v.extend(measurements());
                v.extend(command_outputs());
            }
            ModelKind::ClosedLoop => {
                v.extend(configuration());
                v.push(feedback_param());
                v.push(int_param(
                    VR_CONTROLLER_MODEL,
                    "controller_model",
                    0,
                    "model the servo is designed on: 0 = same as model, 1 = Model 1, 2 = Model 2",
                ));
                v.extend(weights());
                v.extend(references());
                v.extend(wind_inputs());
                v.extend(plant_outputs());
                v.extend(command_outputs());
            }
            ModelKind::DrivenPlant => {
                v.extend(configuration().into_iter().filter(|v| v.vr != VR_MODEL && v.vr != VR_TRIM));
                v.extend(drive_params());
                v.push(real(
                    VR_TORQUE_IN,
                    "d_hinge_torque",
                    Causality::Input,
                    Some(0.0),
                    "N.m",
                    "motor torque per wing, deviation from the hover feedforward (zero input hovers)",
                ));
                v.extend(stroke_inputs().into_iter().skip(1));
                v.extend(wind_inputs());
                v.extend(plant_outputs().into_iter().filter(|v| v.vr != VR_PLANT_OUT.offset(11)));
                v.extend(driven_outputs());
                v.extend(derivatives(&DRIVEN_STATES));
            }
            ModelKind::Wind => {
                v.extend(wind_params());
                v.push(int_param(VR_TURBULENCE_SEED, "turbulence_seed", 1, "seed of the turbulence's white noise"));
                v.extend(block(
                    VR_WIND_OUT,
                    Causality::Output,
                    &[
                        (
                            "wind_horizontal",
                            None,
                            "m/s",
                            "the air's velocity along x_e (the direction of +w at hover) now: steady, gusts and turbulence",
                        ),
                        ("wind_vertical", None, "m/s", "the air's velocity up now"),
                    ],
                ));
            }
        }
        v
    }

    /// Deterministic GUID / instantiation token: a hash of the table, so a description and a binary that
    /// disagree are refused at instantiation.
    pub fn guid(self) -> String {
        let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
        let text = format!("hawkmoth-fmu {} {} {:?}", env!("CARGO_PKG_VERSION"), self.identifier(), self.variables());
        for b in text.bytes() {
            h ^= b as u128;
            h = h.wrapping_mul(0x0000_0000_0100_0000_0000_0000_0000_013B);
        }
        let x = format!("{h:032x}");
        format!("{{{}-{}-{}-{}-{}}}", &x[..8], &x[8..12], &x[12..16], &x[16..20], &x[20..32])
    }
}

/// Data type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Type {
    /// fmi2Real / fmi3Float64.
    Real,
    /// fmi2Integer / fmi3Int32.
    Integer,
}

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set before initialisation.
    Parameter,
    /// Computed, not an output (the state derivatives of model exchange).
    Local,
    /// Set at every communication point.
    Input,
    /// Computed.
    Output,
}

/// A value reference: the number an importer names a variable by. Its own type, so that it is never
/// confused with an index or a count; [`Vr::index_from`] is the one way from a reference to a position
/// in a block of consecutive references, and it says when the reference is not in the block.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Vr(pub u32);

impl Vr {
    /// The reference `i` after this one (blocks of consecutive references).
    pub const fn offset(self, i: u32) -> Vr {
        Vr(self.0 + i)
    }

    /// This reference's position in the block that starts at `first`, if it is at or after `first`.
    pub fn index_from(self, first: Vr) -> Option<usize> {
        self.0.checked_sub(first.0).map(|i| i as usize)
    }

    /// Its slot in a table with one slot per reference.
    pub fn slot(self) -> usize {
        self.0 as usize
    }
}

impl std::fmt::Display for Vr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// One variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Var {
    /// For a state derivative (model exchange): the value reference of its state.
    pub derivative_of: Option<Vr>,
    /// Value reference (unique across types, so one table serves FMI 2.0 and 3.0).
    pub vr: Vr,
    /// Name.
    pub name: &'static str,
    /// Type.
    pub ty: Type,
    /// Causality.
    pub causality: Causality,
    /// Start value (parameters and inputs).
    pub start: Option<f64>,
    /// SI unit, as declared in UnitDefinitions.
    pub unit: Option<&'static str>,
    /// Description.
    pub description: &'static str,
}

fn real(
    vr: Vr,
    name: &'static str,
    causality: Causality,
    start: Option<f64>,
    unit: &'static str,
    description: &'static str,
) -> Var {
    Var {
        vr,
        name,
        ty: Type::Real,
        causality,
        start,
        unit: (!unit.is_empty()).then_some(unit),
        description,
        derivative_of: None,
    }
}

fn int_param(vr: Vr, name: &'static str, start: i32, description: &'static str) -> Var {
    Var {
        vr,
        name,
        ty: Type::Integer,
        causality: Causality::Parameter,
        start: Some(start as f64),
        unit: None,
        description,
        derivative_of: None,
    }
}

/// A unit: name, SI base-unit exponents `(kg, m, s, rad)`, display unit and its factor.
pub type Unit = (&'static str, [i32; 4], Option<(&'static str, f64)>);

/// Units used.
pub const UNITS: &[Unit] = &[
    ("m/s", [0, 1, -1, 0], None),
    ("rad", [0, 0, 0, 1], Some(("deg", 57.295_779_513_082_32))),
    ("rad/s", [0, 0, -1, 1], Some(("deg/s", 57.295_779_513_082_32))),
    ("kg", [1, 0, 0, 0], None),
    ("kg.m2", [1, 2, 0, 0], None),
    ("m", [0, 1, 0, 0], None),
    ("N", [1, 1, -2, 0], None),
    ("N.m", [1, 2, -2, 0], None),
    ("Hz", [0, 0, -1, 0], None),
    ("kg/m3", [1, -3, 0, 0], None),
    ("m/s2", [0, 1, -2, 0], None),
    ("s", [0, 0, 1, 0], None),
    ("rad/s2", [0, 0, -2, 1], None),
];

// Value references. Configuration 1–19, weights 20–29, references 30–32, measurements 40–43,
// stroke inputs 50–52, hinge torque 53, wind 54–55, plant outputs 100–119, command outputs 120–123.
/// `model`.
pub const VR_MODEL: Vr = Vr(1);
/// `steps_per_beat`.
pub const VR_STEPS: Vr = Vr(2);
/// First vehicle parameter; see [`VEHICLE`].
pub const VR_VEHICLE: Vr = Vr(3);
/// `frequency_hz`, the eighth vehicle parameter (the grid step of the controller FMU depends on it).
pub const VR_FREQUENCY: Vr = VR_VEHICLE.offset(7);
const _: () = assert!(matches!(VEHICLE[7].0.as_bytes(), b"frequency_hz"));

/// `trim`: which operating point (all three FMUs).
pub const VR_TRIM: Vr = Vr(17);
/// `feedback` (controller and closed loop).
pub const VR_FEEDBACK: Vr = Vr(18);
/// `controller_model` (closed loop).
pub const VR_CONTROLLER_MODEL: Vr = Vr(19);
/// First of the 10 weights (`Q` 7, `R` 3).
pub const VR_WEIGHTS: Vr = Vr(20);
/// First reference.
pub const VR_REFS: Vr = Vr(30);
/// First measurement.
pub const VR_MEAS: Vr = Vr(40);
/// First stroke input.
pub const VR_STROKE_IN: Vr = Vr(50);
/// The driven plant's hinge-torque input.
pub const VR_TORQUE_IN: Vr = Vr(53);
/// The plants' wind inputs: `wind_horizontal`, then `wind_vertical`.
pub const VR_WIND_IN: Vr = Vr(54);
/// First parameter of the wind FMU ([`WIND_PARAMS`]).
pub const VR_WIND_PARAM: Vr = Vr(60);
/// The wind FMU's `turbulence_seed`.
pub const VR_TURBULENCE_SEED: Vr = Vr(73);
/// The wind FMU's outputs: `wind_horizontal`, then `wind_vertical`.
pub const VR_WIND_OUT: Vr = Vr(160);
/// First plant output.
pub const VR_PLANT_OUT: Vr = Vr(100);
/// The driven plant's outputs beyond the plant's: `phi_dot`, `hinge_torque`, `hinge_torque_hover`.
pub const VR_DRIVEN_OUT: Vr = Vr(115);
/// `rotor_ratio` (driven plant).
pub const VR_ROTOR_RATIO: Vr = Vr(13);
/// `quality` (driven plant).
pub const VR_QUALITY: Vr = Vr(14);
/// First command output.
pub const VR_CMD_OUT: Vr = Vr(120);

/// Vehicle parameters: FMU name, core parameter name, FMU unit (SI; angles in rad). Start values,
/// descriptions and whether core takes degrees come from core's parameter table ([`vehicle_spec`]), so a
/// changed default in core changes the FMU's start value.
pub const VEHICLE: [(&str, &str, &str); 10] = [
    ("body_mass", "body_mass", "kg"),
    ("body_inertia_y", "body_inertia_y", "kg.m2"),
    ("wing_mass", "wing_mass", "kg"),
    ("wing_span", "wing_span", "m"),
    ("wing_chord", "wing_chord", "m"),
    ("hinge_offset", "hinge_offset", "m"),
    ("air_density", "air_density", "kg/m3"),
    ("frequency_hz", "frequency_hz", "Hz"),
    ("flap_amplitude", "flap_amplitude_deg", "rad"),
    ("stroke_plane", "stroke_plane_deg", "rad"),
];

/// Core's entry for the `i`-th vehicle parameter, and its default in the FMU's unit (SI, radians).
pub fn vehicle_spec(i: usize) -> (&'static hawkmoth::model::params::ParamSpec, f64) {
    let s = hawkmoth::model::params::spec(VEHICLE[i].1).expect("every FMU vehicle parameter is a core parameter");
    let v = s.get(&hawkmoth::model::params::Params::default());
    (s, if s.degrees { v.to_radians() } else { v })
}

fn configuration() -> Vec<Var> {
    let mut v = vec![
        int_param(
            VR_MODEL,
            "model",
            1,
            "equations of motion: 1 = Model 1 (body only), 2 = Model 2 (with wing inertia), 3 = Model 3 (closed-loop FMU only: the flap driven by a resonant drive and an inner flap loop, hawkmoth model3's defaults)",
        ),
        int_param(
            VR_STEPS,
            "steps_per_beat",
            100,
            "RK4 steps per wing beat (the internal step is 1/(frequency_hz*steps_per_beat))",
        ),
        int_param(
            VR_TRIM,
            "trim",
            2,
            "operating point: 2 = hover on the exact periodic orbit (the plant starts there and hovers at zero input), 1 = the first-order averaged trim (the thesis)",
        ),
    ];
    for (i, (name, _, unit)) in VEHICLE.iter().enumerate() {
        let (spec, start) = vehicle_spec(i);
        v.push(real(VR_VEHICLE.offset(i as u32), name, Causality::Parameter, Some(start), unit, spec.description));
    }
    v
}

fn drive_params() -> Vec<Var> {
    use hawkmoth::model::model3::Actuator;
    vec![
        real(
            VR_ROTOR_RATIO,
            "rotor_ratio",
            Causality::Parameter,
            Some(Actuator::DEFAULT_ROTOR_RATIO),
            "",
            "rotor and transmission inertia of the drive as a multiple of the wing's own flap inertia (J / I_w); its spring tunes the flap to resonate at the flapping frequency",
        ),
        real(
            VR_QUALITY,
            "quality",
            Causality::Parameter,
            Some(Actuator::DEFAULT_QUALITY),
            "",
            "mechanical quality factor of the drive without air (sets its viscous loss B)",
        ),
    ]
}

/// First state derivative (model exchange).
pub const VR_DER: Vr = Vr(130);

/// The continuous states of the plant FMUs in model exchange, in the model's state order with the position
/// last: `(value reference of the state's output, derivative name, unit)`.
pub const PLANT_STATES: [(Vr, &str, &str); 6] = [
    (VR_PLANT_OUT, "der(u)", "m/s2"),
    (VR_PLANT_OUT.offset(1), "der(w)", "m/s2"),
    (VR_PLANT_OUT.offset(2), "der(theta)", "rad/s"),
    (VR_PLANT_OUT.offset(3), "der(q)", "rad/s2"),
    (VR_PLANT_OUT.offset(4), "der(x_e)", "m/s"),
    (VR_PLANT_OUT.offset(5), "der(z_e)", "m/s"),
];

/// The driven plant's: the body, the flap `φ`, `φ̇`, then the position.
pub const DRIVEN_STATES: [(Vr, &str, &str); 8] = [
    PLANT_STATES[0],
    PLANT_STATES[1],
    PLANT_STATES[2],
    PLANT_STATES[3],
    (VR_PLANT_OUT.offset(6), "der(phi)", "rad/s"),
    (VR_DRIVEN_OUT, "der(phi_dot)", "rad/s2"),
    PLANT_STATES[4],
    PLANT_STATES[5],
];

/// The continuous states of a plant kind, in the order of `fmi2GetContinuousStates`.
pub fn continuous_states(kind: ModelKind) -> &'static [(Vr, &'static str, &'static str)] {
    match kind {
        ModelKind::Plant => &PLANT_STATES,
        ModelKind::DrivenPlant => &DRIVEN_STATES,
        _ => &[],
    }
}

fn derivatives(states: &[(Vr, &'static str, &'static str)]) -> Vec<Var> {
    states
        .iter()
        .enumerate()
        .map(|(i, (of, name, unit))| Var {
            derivative_of: Some(*of),
            ..real(
                VR_DER.offset(i as u32),
                name,
                Causality::Local,
                None,
                unit,
                "time derivative of a continuous state (model exchange)",
            )
        })
        .collect()
}

/// The driven plant's extra outputs, in VR order from [`VR_DRIVEN_OUT`].
pub const DRIVEN_OUTPUTS: [(&str, &str, &str); 3] = [
    ("phi_dot", "rad/s", "flapping rate of the right wing"),
    ("hinge_torque", "N.m", "motor torque per wing applied (hover feedforward plus d_hinge_torque)"),
    ("hinge_torque_hover", "N.m", "hover feedforward torque per wing at this time"),
];

fn driven_outputs() -> Vec<Var> {
    DRIVEN_OUTPUTS
        .iter()
        .enumerate()
        .map(|(i, (n, u, d))| real(VR_DRIVEN_OUT.offset(i as u32), n, Causality::Output, None, u, d))
        .collect()
}

fn feedback_param() -> Var {
    int_param(
        VR_FEEDBACK,
        "feedback",
        3,
        "servo: 3 = discrete LQ servo on the beat-to-beat map (state sampled and commands updated once per beat), 2 = the continuous design fed the beat mean (10 samples per beat), 1 = the continuous servo fed the instantaneous state; with trim = 1 always 1",
    )
}

/// Weight names, in order.
pub const WEIGHT_NAMES: [&str; 10] =
    ["q_u", "q_w", "q_theta", "q_q", "q_int_u", "q_int_w", "q_int_theta", "r_phi_0", "r_alpha_m", "r_alpha_0"];

fn weights() -> Vec<Var> {
    let d = hawkmoth::control::Weights::default();
    let vals: Vec<f64> = d.q.iter().chain(d.r.iter()).copied().collect();
    WEIGHT_NAMES
        .iter()
        .zip(vals)
        .enumerate()
        .map(|(i, (n, val))| {
            real(
                VR_WEIGHTS.offset(i as u32),
                n,
                Causality::Parameter,
                Some(val),
                "",
                "diagonal LQ weight (Q on u, w, theta, q and the error integrals; R on the controls)",
            )
        })
        .collect()
}

/// A block of consecutive Real variables from `first`, one per row `(name, start, unit, description)`:
/// the position in the table is the offset of the reference, so a block cannot be misnumbered.
fn block(
    first: Vr,
    causality: Causality,
    rows: &[(&'static str, Option<f64>, &'static str, &'static str)],
) -> Vec<Var> {
    rows.iter()
        .enumerate()
        .map(|(i, &(n, start, u, d))| real(first.offset(i as u32), n, causality, start, u, d))
        .collect()
}

fn references() -> Vec<Var> {
    block(
        VR_REFS,
        Causality::Input,
        &[
            ("u_ref", Some(0.0), "m/s", "commanded climb speed u (along x_b, up at hover), deviation from hover"),
            (
                "w_ref",
                Some(0.0),
                "m/s",
                "commanded horizontal speed w (along z_b, forward at hover), deviation from hover",
            ),
            ("theta_ref", Some(0.0), "rad", "commanded pitch, deviation from hover"),
        ],
    )
}

fn measurements() -> Vec<Var> {
    block(
        VR_MEAS,
        Causality::Input,
        &[
            ("u", Some(0.0), "m/s", "measured climb speed: body velocity along x_b (up at hover)"),
            ("w", Some(0.0), "m/s", "measured horizontal speed: body velocity along z_b (forward at hover)"),
            ("theta", Some(std::f64::consts::FRAC_PI_2), "rad", "measured pitch angle"),
            ("q", Some(0.0), "rad/s", "measured pitch rate"),
        ],
    )
}

fn stroke_inputs() -> Vec<Var> {
    block(
        VR_STROKE_IN,
        Causality::Input,
        &[
            ("d_phi_0", Some(0.0), "rad", "flapping offset, deviation from the hover trim"),
            ("d_alpha_m", Some(0.0), "rad", "pitch magnitude, deviation from the hover trim"),
            ("d_alpha_0", Some(0.0), "rad", "pitch offset, deviation from the hover trim"),
        ],
    )
}

/// The wind FMU's Real parameters, in VR order from [`VR_WIND_PARAM`]: `(name, start, unit, description)`.
pub const WIND_PARAMS: [(&str, f64, &str, &str); 12] = [
    ("steady_horizontal", 0.0, "m/s", "steady wind along x_e (the direction of +w at hover)"),
    ("steady_vertical", 0.0, "m/s", "steady wind up"),
    ("gust_horizontal_amplitude", 0.0, "m/s", "peak of a 1 - cos gust along x_e (0: none)"),
    ("gust_horizontal_start", 1.0, "s", "start of the horizontal gust"),
    ("gust_horizontal_duration", 0.5, "s", "duration of the horizontal gust"),
    ("gust_vertical_amplitude", 0.0, "m/s", "peak of a 1 - cos gust up (0: none)"),
    ("gust_vertical_start", 1.0, "s", "start of the vertical gust"),
    ("gust_vertical_duration", 0.5, "s", "duration of the vertical gust"),
    ("turbulence_intensity", 0.0, "m/s", "RMS speed of each axis of the Dryden turbulence (0: none)"),
    ("turbulence_scale", 1.0, "m", "scale length L of the Dryden spectra"),
    (
        "turbulence_speed",
        0.3,
        "m/s",
        "reference speed V that carries the frozen turbulence past the hovering vehicle (spatial to temporal spectrum)",
    ),
    (
        "turbulence_record",
        60.0,
        "s",
        "how long a turbulence record is generated (at most 3600 s); a step past it is refused",
    ),
];

fn wind_params() -> Vec<Var> {
    WIND_PARAMS
        .iter()
        .enumerate()
        .map(|(i, &(n, start, u, d))| real(VR_WIND_PARAM.offset(i as u32), n, Causality::Parameter, Some(start), u, d))
        .collect()
}

fn wind_inputs() -> Vec<Var> {
    block(
        VR_WIND_IN,
        Causality::Input,
        &[
            (
                "wind_horizontal",
                Some(0.0),
                "m/s",
                "the air's velocity along x_e (the direction of +w at hover), on top of any steady wind the vehicle parameters set; within 20 m/s (the HawkmothWind FMU's output)",
            ),
            ("wind_vertical", Some(0.0), "m/s", "the air's velocity up (against z_e); within 20 m/s"),
        ],
    )
}

/// Plant output names, in VR order from [`VR_PLANT_OUT`].
pub const PLANT_OUTPUTS: [(&str, &str, &str); 15] = [
    ("u", "m/s", "climb speed: body velocity along x_b (up at hover); ripples at the wing beat (u_beat_mean is its beat mean)"),
    ("w", "m/s", "horizontal speed: body velocity along z_b (forward at hover); ripples at the wing beat (w_beat_mean is its beat mean)"),
    ("theta", "rad", "pitch angle; ripples at the wing beat (theta_beat_mean is its beat mean)"),
    ("q", "rad/s", "pitch rate; ripples at the wing beat (q_beat_mean is its beat mean)"),
    ("x_e", "m", "position along x_e (inertial, from the start)"),
    ("z_e", "m", "position along z_e (inertial, down, from the start)"),
    ("phi", "rad", "flapping angle of the right wing"),
    ("alpha", "rad", "pitch angle of the right wing"),
    ("X", "N", "aerodynamic force along x_b, both wings"),
    ("Z", "N", "aerodynamic force along z_b, both wings"),
    ("M", "N.m", "aerodynamic pitching moment about the C.G."),
    ("phi_0", "rad", "applied flapping offset"),
    ("alpha_m", "rad", "applied pitch magnitude"),
    ("alpha_0", "rad", "applied pitch offset"),
    ("alpha_m_trim", "rad", "hover-trim pitch magnitude"),
];

/// First value reference of the beat means of `[u, w, θ, q]`.
pub const VR_BEAT_MEAN: Vr = Vr(140);

/// The beat means' names, in VR order from [`VR_BEAT_MEAN`].
pub const BEAT_MEAN_OUTPUTS: [(&str, &str, &str); 4] = [
    ("u_beat_mean", "m/s", "u averaged over the last complete wing beat (the ripple cancels; sample it at any rate)"),
    ("w_beat_mean", "m/s", "w averaged over the last complete wing beat (the ripple cancels; sample it at any rate)"),
    ("theta_beat_mean", "rad", "theta averaged over the last complete wing beat"),
    ("q_beat_mean", "rad/s", "q averaged over the last complete wing beat"),
];

fn plant_outputs() -> Vec<Var> {
    let block = |base: Vr, table: &[(&'static str, &'static str, &'static str)]| -> Vec<Var> {
        table
            .iter()
            .enumerate()
            .map(|(i, (n, u, d))| real(base.offset(i as u32), n, Causality::Output, None, u, d))
            .collect()
    };
    [block(VR_PLANT_OUT, &PLANT_OUTPUTS), block(VR_BEAT_MEAN, &BEAT_MEAN_OUTPUTS)].concat()
}

fn command_outputs() -> Vec<Var> {
    block(
        VR_CMD_OUT,
        Causality::Output,
        &[
            ("cmd_d_phi_0", None, "rad", "servo command: flapping offset minus trim (clamped)"),
            ("cmd_d_alpha_m", None, "rad", "servo command: pitch magnitude minus trim (clamped)"),
            ("cmd_d_alpha_0", None, "rad", "servo command: pitch offset minus trim (clamped)"),
            (
                "saturated",
                None,
                "",
                "1 while a servo command sits on its limit (the references are out of reach; a warning is logged when it starts), else 0",
            ),
        ],
    )
}
