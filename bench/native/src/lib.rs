//! Model 1 in plain C (`src/model1.c`), written from the thesis's equations: the yardstick the benchmarks
//! put hawkmoth's single-vehicle stepper beside (`benches/versus_c.rs`), and an independent check of its
//! Model 1 field and RK4 grid (`tests/`).

#![deny(missing_docs)]

use hawkmoth::model::dynamics::State;
use hawkmoth::model::params::{Controls, Params};

/// The constants `model1.c` takes (its `hm_model1`).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
struct Model1 {
    omega: f64,
    flap_amplitude: f64,
    pitch_sharpness: f64,
    sin_beta: f64,
    cos_beta: f64,
    flap_offset: f64,
    pitch_amplitude: f64,
    pitch_offset: f64,
    half_rho_area: f64,
    hinge_x: f64,
    hinge_y: f64,
    cp_chord: f64,
    cp_span: f64,
    body_mass: f64,
    body_inertia_y: f64,
    gravity: f64,
    pitch_rate_gain: f64,
    body_rate_gain: f64,
}

extern "C" {
    fn hm_model1_run(p: *const Model1, steps_per_beat: i32, steps: i64, x: *mut f64) -> i32;
    fn hm_model1_run_reduced(p: *const Model1, steps_per_beat: i32, steps: i64, x: *mut f64) -> i32;
    fn hm_model1_run_batch(p: *const Model1, steps_per_beat: i32, steps: i64, x: *mut [f64; BATCH]) -> i32;
}

/// Vehicles in `model1.c`'s batch.
pub const BATCH: usize = 8;

/// Which of `model1.c`'s two fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Field {
    /// Written from the equations, the kinematics cached per phase.
    Plain,
    /// Reduced per phase to what the state changes (hawkmoth's `model::slot` algebra).
    Reduced,
}

/// Why the C run stopped early.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// The state turned non-finite.
    Diverged,
    /// No memory for the phase table.
    OutOfMemory,
    /// Settings `model1.c` does not model (the body's own loads and a steady wind, both off by default) or
    /// counts out of its integer range.
    Unsupported,
}

/// `steps` RK4 steps of Model 1 with the controls `c`, `steps_per_beat` per beat, from `x0` at `t = 0`, in C.
pub fn run(
    field: Field,
    params: &Params,
    c: &Controls,
    steps_per_beat: usize,
    steps: u64,
    x0: &State,
) -> Result<State, Failure> {
    let (m, n, steps) = constants(params, c, steps_per_beat, steps)?;
    let mut x = *x0;
    #[allow(unsafe_code)]
    // SAFETY: `m` and `x` outlive the call; the C reads one `hm_model1` and reads and writes four doubles.
    let rc = unsafe {
        match field {
            Field::Plain => hm_model1_run(&m, n, steps, x.as_mut_ptr()),
            Field::Reduced => hm_model1_run_reduced(&m, n, steps, x.as_mut_ptr()),
        }
    };
    outcome(rc, x)
}

/// [`run`] of [`BATCH`] vehicles with the same parameters and controls from the starts `x0`, side by side
/// in vector registers, on the reduced field.
pub fn run_batch(
    params: &Params,
    c: &Controls,
    steps_per_beat: usize,
    steps: u64,
    x0: &[State; BATCH],
) -> Result<[State; BATCH], Failure> {
    let (m, n, steps) = constants(params, c, steps_per_beat, steps)?;
    let mut x: [[f64; BATCH]; 4] = std::array::from_fn(|i| std::array::from_fn(|l| x0[l][i]));
    #[allow(unsafe_code)]
    // SAFETY: `m` and `x` outlive the call; the C reads one `hm_model1` and reads and writes 4 × 8 doubles.
    let rc = unsafe { hm_model1_run_batch(&m, n, steps, x.as_mut_ptr()) };
    outcome(rc, std::array::from_fn(|l| std::array::from_fn(|i| x[i][l])))
}

fn outcome<T>(rc: i32, x: T) -> Result<T, Failure> {
    match rc {
        0 => Ok(x),
        1 => Err(Failure::Diverged),
        _ => Err(Failure::OutOfMemory),
    }
}

/// `model1.c`'s constants for `params` and `c`, and the counts as it takes them.
fn constants(params: &Params, c: &Controls, steps_per_beat: usize, steps: u64) -> Result<(Model1, i32, i64), Failure> {
    let (v, s) = (&params.vehicle, &params.stroke);
    if v.body_forces || v.wind_horizontal != 0.0 || v.wind_vertical != 0.0 {
        return Err(Failure::Unsupported);
    }
    let (Ok(n), Ok(steps)) = (i32::try_from(steps_per_beat), i64::try_from(steps)) else {
        return Err(Failure::Unsupported);
    };
    let (sin_beta, cos_beta) = s.stroke_plane.sin_cos();
    let m = Model1 {
        omega: s.omega(),
        flap_amplitude: s.flap_amplitude,
        pitch_sharpness: s.pitch_sharpness,
        sin_beta,
        cos_beta,
        flap_offset: c[0],
        pitch_amplitude: c[1],
        pitch_offset: c[2],
        half_rho_area: 0.5 * v.air_density * v.wing_area,
        hinge_x: v.hinge_offset,
        hinge_y: v.body_radius,
        cp_chord: v.wing_chord / 4.0,
        cp_span: v.r2_hat * v.wing_span,
        body_mass: v.body_mass,
        body_inertia_y: v.body_inertia_y,
        gravity: v.gravity,
        pitch_rate_gain: f64::from(u8::from(v.pitch_rate_aero)),
        body_rate_gain: f64::from(u8::from(v.body_rate_aero)),
    };
    Ok((m, n, steps))
}
