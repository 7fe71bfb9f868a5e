//! The exact hover and the beat-to-beat map of the time-periodic model (beyond the thesis).
//!
//! First-order averaging (section 3.1) trims Model 2 at a point where the real, time-periodic vehicle
//! sinks: the wings' inertia rectifies into a mean force that the average of eq. 3.12 does not see. This
//! module works on the time-periodic model itself:
//!
//! - [`beat`]: the flow over one wing beat at fixed stroke controls (the same RK4, at the same wing-beat
//!   phases, as every simulation), returning the state at the end of the beat and the beat mean of the
//!   state (trapezoidal over the RK4 grid).
//! - [`exact_hover`]: the controls `(φ₀, α_m, α₀)` and the start of the periodic orbit whose beat mean is
//!   hover (`ū = w̄ = 0`, `θ̄ = θ*`), by Newton's method on the joint shooting system
//!   `x(T) = x(0)`, `mean(u, w, θ) = (0, 0, θ*)` (seven equations, seven unknowns).
//! - [`BeatMap`]: the linearisation of the beat-to-beat (stroboscopic, Poincaré) map about that orbit,
//!   `δx_{k+1} = Φ δx_k + Γ δu_k`, and of the beat mean `δx̄_k = C̄ δx_k + D̄ δu_k`, with the stroke
//!   controls held over the beat. `Φ` is the monodromy matrix; its eigenvalues are the Floquet
//!   multipliers `exp(λ T)`.

use crate::analysis::numeric::{exponents_of, sort_multipliers, Pole};
use crate::error::{Error, Result};
use crate::model::dual::Jet;
use crate::model::dynamics::{validate_state, Plant, State};
use crate::model::params::{check_control, Controls, CONTROL_NAMES};
use crate::model::phase::PhaseCache;
use nalgebra::{DMatrix, Matrix4, Matrix4x3, SMatrix};
use serde::Serialize;

/// State after one wing beat from `x0` at held controls `c`, and the beat mean of the state
/// (trapezoidal rule on the `steps` RK4 grid points, which is exact for the mean of a periodic orbit's
/// grid samples). Fails with [`Error::Diverged`] if the state leaves the model's domain.
pub fn beat(plant: &Plant, c: &Controls, x0: &State, steps: usize) -> Result<(State, State)> {
    beat_with(plant, c, x0, steps, |_| {})
}

/// [`beat`], calling `each` with every new grid state.
pub fn beat_with(
    plant: &Plant,
    c: &Controls,
    x0: &State,
    steps: usize,
    each: impl FnMut(&State),
) -> Result<(State, State)> {
    crate::integrate::stepper::one_beat(plant.period(), steps, x0, &plant.held(c, plant.period() / steps as f64), each)
}

/// [`beat`] through `cache`: the beats of a shooting or a finite-difference Jacobian share the controls,
/// so they share the wing's kinematics per phase instead of computing them every beat.
fn beat_in(cache: &PhaseCache, plant: &Plant, c: &Controls, x0: &State, steps: usize) -> Result<(State, State)> {
    let h = plant.period() / steps as f64;
    crate::integrate::stepper::one_beat(
        plant.period(),
        steps,
        x0,
        &crate::model::grid_field::staged(|t, half, x| {
            plant.rhs_cached_in(cache, h, t, half, x, c, crate::model::wind::Air::STILL)
        }),
        |_| {},
    )
}

/// The linearised beat-to-beat map about a periodic orbit, controls held over each beat.
#[derive(Debug, Clone, Serialize)]
pub struct BeatMap {
    /// Wing-beat period `T` (s).
    pub period: f64,
    /// RK4 steps per beat used for the flow.
    pub steps_per_beat: usize,
    /// Orbit state at the start of a beat (mid-downstroke, `t = kT`).
    pub start: State,
    /// Beat mean of the state on the orbit.
    pub mean: State,
    /// Stroke controls `[φ₀, α_m, α₀]` of the orbit (rad).
    pub controls: Controls,
    /// `Φ = ∂x_{k+1}/∂x_k`, the monodromy matrix.
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub phi: Matrix4<f64>,
    /// `Γ = ∂x_{k+1}/∂u_k`.
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub gamma: Matrix4x3<f64>,
    /// `C̄ = ∂x̄_k/∂x_k`: the beat mean's dependence on the state at the beat's start.
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub c_mean: Matrix4<f64>,
    /// `D̄ = ∂x̄_k/∂u_k`.
    #[serde(serialize_with = "crate::analysis::numeric::serialize_rows")]
    pub d_mean: Matrix4x3<f64>,
    /// The flap amplitude `φ_m` of the orbit (rad).
    pub flap_amplitude: f64,
    /// `∂x_{k+1}/∂φ_m` and `∂x̄_k/∂φ_m`, when linearised for the amplitude as a fourth control
    /// ([`BeatMap::with_amplitude`]).
    pub amplitude: Option<([f64; 4], [f64; 4])>,
}

/// Relative step of the central differences of the flow in the flap amplitude.
const FD_STEP: f64 = 1e-6;

/// The flow from `x0` over one beat of `period` at held controls with its derivatives along the first `D` of the
/// seven directions `(x₀, c)`: the RK4 map applied to the body state and to its sensitivities together
/// (the forward variational equation `Ṡ = ∂f/∂x S + ∂f/∂c E`, its field by one evaluation of `field` on
/// [`Jet`]s). An explicit Runge–Kutta step differentiated is the same step applied to the variational
/// equation, so these are the derivatives of the beat map as computed, exact to round-off: no difference
/// step to choose and no truncation error in them. `N` is `4 + 4 D` (the state, then its sensitivity
/// rows). Returns the end and the beat mean of the augmented state.
fn variational_beat<const D: usize, const N: usize>(
    period: f64,
    x0: &State,
    steps: usize,
    field: impl Fn(f64, Option<usize>, &[Jet<D>; 4]) -> [Jet<D>; 4],
) -> Result<([f64; N], [f64; N])> {
    const { assert!(N == 4 + 4 * D && D <= 7) };
    let mut y0 = [0.0; N];
    y0[..4].copy_from_slice(x0);
    for i in 0..D.min(4) {
        y0[4 + i * D + i] = 1.0; // ∂x₀/∂x₀ = I
    }
    let augmented = crate::model::grid_field::staged(|t, half, y: &[f64; N]| {
        let x: [Jet<D>; 4] = std::array::from_fn(|i| Jet::with(y[i], std::array::from_fn(|k| y[4 + i * D + k])));
        let dx = field(t, half, &x);
        let mut dy = [0.0; N];
        for i in 0..4 {
            dy[i] = dx[i].v;
            dy[4 + i * D..4 + (i + 1) * D].copy_from_slice(&dx[i].d);
        }
        dy
    });
    crate::integrate::stepper::one_beat(period, steps, &y0, &augmented, |_| {})
}

/// The Jacobian of `(x(T), x̄)` with respect to `(x₀, c)`: an 8×7 matrix, from [`variational_beat`] on the
/// field as derived (the controls move the wing's kinematics, which the phase cache holds fixed).
fn flow_jacobian(plant: &Plant, c: &Controls, x0: &State, steps: usize) -> Result<SMatrix<f64, 8, 7>> {
    let cj: [Jet<7>; 3] = std::array::from_fn(|j| Jet::variable(c[j], 4 + j));
    let (end, mean) = variational_beat::<7, 32>(plant.period(), x0, steps, |t, _, x| plant.rhs_on(t, x, &cj))?;
    Ok(SMatrix::<f64, 8, 7>::from_fn(|r, k| if r < 4 { end[4 + r * 7 + k] } else { mean[4 + (r - 4) * 7 + k] }))
}

/// The monodromy `Φ = ∂x(T)/∂x₀` alone, from [`variational_beat`] on the cached field of the beats whose
/// orbit it serves (`cache`: the controls are held, so the slots of each phase carry the state's
/// derivatives too).
fn monodromy(cache: &PhaseCache, plant: &Plant, c: &Controls, x0: &State, steps: usize) -> Result<DMatrix<f64>> {
    let h = plant.period() / steps as f64;
    let still = crate::model::wind::Air::STILL;
    let (end, _) = variational_beat::<4, 20>(plant.period(), x0, steps, |t, half, x| {
        plant.rhs_cached_in(cache, h, t, half, x, c, still)
    })?;
    Ok(DMatrix::from_fn(4, 4, |r, k| end[4 + r * 4 + k]))
}

impl BeatMap {
    /// Linearises the beat map about the orbit that starts at `start` with controls `controls` (which
    /// should be periodic: use [`exact_hover`] or [`crate::analysis::floquet::periodic_orbit`]).
    pub fn about(plant: &Plant, start: &State, controls: &Controls, steps_per_beat: usize) -> Result<Self> {
        crate::model::limits::check_steps_per_beat(steps_per_beat)?;
        validate_state(start)?;
        let (_, mean) = beat(plant, controls, start, steps_per_beat)?;
        let j = flow_jacobian(plant, controls, start, steps_per_beat)?;
        Ok(BeatMap {
            period: plant.period(),
            steps_per_beat,
            start: *start,
            mean,
            controls: *controls,
            phi: j.fixed_view::<4, 4>(0, 0).into_owned(),
            gamma: j.fixed_view::<4, 3>(0, 4).into_owned(),
            c_mean: j.fixed_view::<4, 4>(4, 0).into_owned(),
            d_mean: j.fixed_view::<4, 3>(4, 4).into_owned(),
            flap_amplitude: plant.params().stroke.flap_amplitude,
            amplitude: None,
        })
    }

    /// The same map with the columns of the flap amplitude `φ_m` held over the beat (central differences
    /// of the flow at `φ_m ± 10⁻⁶`), for the servo that uses it as a fourth control.
    pub fn with_amplitude(mut self, plant: &Plant) -> Result<Self> {
        let a = plant.params().stroke.flap_amplitude;
        let d = FD_STEP;
        let (ep, mp) = beat(&plant.with_flap_amplitude(a + d)?, &self.controls, &self.start, self.steps_per_beat)?;
        let (em, mm) = beat(&plant.with_flap_amplitude(a - d)?, &self.controls, &self.start, self.steps_per_beat)?;
        self.amplitude = Some((
            std::array::from_fn(|i| (ep[i] - em[i]) / (2.0 * d)),
            std::array::from_fn(|i| (mp[i] - mm[i]) / (2.0 * d)),
        ));
        Ok(self)
    }

    /// Floquet multipliers: the eigenvalues of `Φ`, as `(re, im)`, largest modulus first.
    pub fn multipliers(&self) -> Result<Vec<(f64, f64)>> {
        let mut m = crate::analysis::numeric::eigenvalues(&DMatrix::from_fn(4, 4, |i, j| self.phi[(i, j)]))?;
        sort_multipliers(&mut m);
        Ok(m)
    }

    /// Floquet exponents `ln μ / T`, sorted as poles are ([`exponents_of`]).
    pub fn exponents(&self) -> Result<Vec<Pole>> {
        Ok(exponents_of(&self.multipliers()?, self.period))
    }
}

/// Hover (or another steady beat-mean motion) on an exact periodic orbit of the time-periodic model.
#[derive(Debug, Clone, Serialize)]
pub struct ExactHover {
    /// Stroke controls `[φ₀, α_m, α₀]` (rad) whose orbit hovers.
    pub controls: Controls,
    /// The beat-to-beat map about that orbit (its start, mean, monodromy, control and mean Jacobians).
    pub map: BeatMap,
    /// Peak-to-peak pitch rate over one beat of the orbit (rad/s): the wing-beat rocking.
    pub q_ripple: f64,
    /// Norm of the seven residuals (`x(T) − x(0)`, beat-mean `u`, `w`, `θ − θ*`) at the solution.
    pub residual: f64,
    /// Newton iterations used.
    pub iterations: usize,
}

/// Residual tolerance of [`exact_hover`] (m/s, rad, rad/s).
pub const HOVER_TOLERANCE: f64 = 1e-10;
const HOVER_ITERATIONS: usize = 40;
/// Largest change of a control in one Newton step (rad): keeps the iterates inside the stroke's domain.
const MAX_CONTROL_STEP: f64 = 0.1;

/// Checks an iterate's controls against the stroke's domain; out of it, no hover orbit exists within the
/// quasi-steady model, and the error names the control that ran out.
fn check_hover_controls(c: &Controls, wing_mass: f64) -> Result<()> {
    for i in 0..3 {
        if check_control(i, c[i]).is_err() {
            return Err(Error::NoHoverOrbit {
                control: CONTROL_NAMES[i],
                value_deg: c[i].to_degrees(),
                wing_mass,
                reason: "outside the stroke's domain",
            });
        }
    }
    Ok(())
}

/// The periodic orbit at held controls `c`, by Newton's method on `x(T) = x₀` from `guess`, and the
/// beat map about it (which holds the Jacobians the caller needs).
pub fn orbit(plant: &Plant, c: &Controls, guess: &State, steps_per_beat: usize) -> Result<BeatMap> {
    let x = orbit_start(plant, c, guess, steps_per_beat)?;
    BeatMap::about(plant, &x, c, steps_per_beat)
}

/// The start and the beat mean of the periodic orbit at held controls `c` ([`orbit`] without the beat
/// map about it, for a search that needs only where the orbit is).
pub fn orbit_mean(plant: &Plant, c: &Controls, guess: &State, steps_per_beat: usize) -> Result<(State, State)> {
    let x = orbit_start(plant, c, guess, steps_per_beat)?;
    Ok((x, beat(plant, c, &x, steps_per_beat)?.1))
}

/// The start of the periodic orbit at held controls `c`, by chord Newton from `guess`: the monodromy of
/// the first iterate serves every step (the orbit moves little from a warm start). Every beat shares one
/// phase cache (the controls are held).
fn orbit_start(plant: &Plant, c: &Controls, guess: &State, steps_per_beat: usize) -> Result<State> {
    crate::model::limits::check_steps_per_beat(steps_per_beat)?;
    validate_state(guess)?;
    let cache = PhaseCache::new();
    let end = |x: &[f64]| -> Result<Vec<f64>> {
        let x: State = std::array::from_fn(|i| x[i]);
        Ok(beat_in(&cache, plant, c, &x, steps_per_beat)?.0.to_vec())
    };
    let monodromy = |x: &[f64]| monodromy(&cache, plant, c, &std::array::from_fn(|i| x[i]), steps_per_beat);
    let o = crate::analysis::shooting::Newton {
        max_iterations: ORBIT_ITERATIONS,
        tolerance: ORBIT_TOLERANCE,
        accept: ORBIT_TOLERANCE,
        chord: true,
        jacobian_at_solution: false,
        singular: "a Floquet multiplier at 1: no isolated periodic orbit",
        not_converged: "shooting for the periodic orbit did not converge",
    };
    let root = crate::analysis::shooting::Root::FixedPoint;
    let x = crate::analysis::shooting::newton(&end, &monodromy, root, guess.to_vec(), &o)?.z;
    Ok(std::array::from_fn(|i| x[i]))
}

const ORBIT_ITERATIONS: usize = 30;
const ORBIT_TOLERANCE: f64 = 1e-12;

/// Solves for hover on the exact periodic orbit: the controls whose periodic orbit has the beat mean
/// `(ū, w̄, θ̄) = (0, 0, θ)`. `start` and `guess` are the first iterate (for example the averaged trim's
/// controls and [`crate::analysis::averaging::Averaged::periodic_start`]).
///
/// Newton's method on the three beat-mean equations, each iterate's orbit found by [`orbit`]; the
/// Jacobian needs no extra differences: on the orbit `x*(c)`, `∂x*/∂c = −(Φ − I)⁻¹ Γ` and
/// `∂x̄/∂c = C̄ ∂x*/∂c + D̄`. Steps that do not reduce the residual are halved; where no step helps, the
/// control Newton pushes hardest has no authority left (at the lift peak more `α_m` gives less lift)
/// and the solver stops with [`Error::NoHoverOrbit`] naming it, as it does when an iterate leaves the
/// stroke's domain.
pub fn exact_hover(
    plant: &Plant,
    start: &Controls,
    guess: &State,
    theta: f64,
    steps_per_beat: usize,
) -> Result<ExactHover> {
    exact_trim(plant, start, guess, [0.0, 0.0, theta], steps_per_beat)
}

/// [`exact_hover`] for any beat-mean target `[ū, w̄, θ̄]`: steady climb (`ū > 0`), descent, or level
/// horizontal flight (`w̄ ≠ 0`) on an exact periodic orbit.
pub fn exact_trim(
    plant: &Plant,
    start: &Controls,
    guess: &State,
    target: [f64; 3],
    steps_per_beat: usize,
) -> Result<ExactHover> {
    let wing_mass = plant.params().vehicle.wing_mass;
    check_hover_controls(start, wing_mass)?;
    let solve = |c: &Controls, x: &State| -> Result<(BeatMap, f64, [f64; 3])> {
        let map = orbit(plant, c, x, steps_per_beat).map_err(|e| no_orbit(e, c, wing_mass))?;
        let r = [map.mean[0] - target[0], map.mean[1] - target[1], map.mean[2] - target[2]];
        Ok((map, r.iter().map(|v| v * v).sum::<f64>().sqrt(), r))
    };
    let mut c = *start;
    let (mut map, mut norm, mut r) = solve(&c, guess)?;
    for it in 0..HOVER_ITERATIONS {
        if norm < HOVER_TOLERANCE {
            let q_ripple = q_ripple(plant, &c, &map.start, steps_per_beat)?;
            return Ok(ExactHover { controls: c, map, q_ripple, residual: norm, iterations: it });
        }
        let dxdc = (map.phi - Matrix4::identity())
            .lu()
            .solve(&(-map.gamma))
            .ok_or(Error::Numerical("a Floquet multiplier at 1: no isolated periodic orbit"))?;
        let jm = map.c_mean * dxdc + map.d_mean;
        let jac = jm.fixed_rows::<3>(0).into_owned();
        let mut d = jac
            .lu()
            .solve(&nalgebra::Vector3::new(-r[0], -r[1], -r[2]))
            .ok_or(Error::Numerical("singular exact-hover Jacobian: the controls do not move the beat mean"))?;
        if d.amax() > MAX_CONTROL_STEP {
            d *= MAX_CONTROL_STEP / d.amax();
        }
        let mut lambda = 1.0;
        let mut accepted = false;
        for _ in 0..10 {
            let cn: Controls = std::array::from_fn(|i| c[i] + lambda * d[i]);
            check_hover_controls(&cn, wing_mass)?;
            let xn: State = std::array::from_fn(|i| map.start[i] + lambda * (dxdc * d).fixed_rows::<1>(i)[0]);
            if let Ok((mn, nn, rn)) = solve(&cn, &xn) {
                if nn < norm * (1.0 - 1e-4 * lambda) {
                    (c, map, norm, r) = (cn, mn, nn, rn);
                    accepted = true;
                    break;
                }
            }
            lambda *= 0.5;
        }
        if !accepted {
            let pushed = (0..3).max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs())).unwrap_or(1);
            return Err(Error::NoHoverOrbit {
                control: CONTROL_NAMES[pushed],
                value_deg: c[pushed].to_degrees(),
                wing_mass,
                reason:
                    "more of it no longer reduces the beat-mean imbalance (its authority peaks short of the target)",
            });
        }
    }
    Err(Error::TrimNotConverged { iterations: HOVER_ITERATIONS, residual: norm })
}

/// A divergence while shooting for hover means the iterate left the model's domain: say so.
fn no_orbit(e: Error, c: &Controls, wing_mass: f64) -> Error {
    match e {
        Error::Diverged { .. } => {
            let worst = (0..3).max_by(|&a, &b| c[a].abs().total_cmp(&c[b].abs())).unwrap_or(1);
            Error::NoHoverOrbit {
                control: CONTROL_NAMES[worst],
                value_deg: c[worst].to_degrees(),
                wing_mass,
                reason: "the orbit leaves the model's domain there",
            }
        }
        other => other,
    }
}

fn q_ripple(plant: &Plant, c: &Controls, x0: &State, steps: usize) -> Result<f64> {
    let (mut lo, mut hi) = (x0[3], x0[3]);
    beat_with(plant, c, x0, steps, |x| {
        lo = lo.min(x[3]);
        hi = hi.max(x[3]);
    })?;
    Ok(hi - lo)
}

/// [`exact_hover`] at `θ* = 90°`, started from the first-order averaged trim and its orbit start: the
/// project's operating point for every run that starts in hover on the time-periodic model.
pub fn hover(plant: &Plant, steps_per_beat: usize) -> Result<ExactHover> {
    let avg = crate::analysis::averaging::Averaged::first(plant.clone());
    let t = crate::analysis::trim::trim(&avg, 0.0)?;
    hover_from(plant, &avg, &t, steps_per_beat)
}

/// The exact periodic orbit of level flight at `speed` (m/s, horizontal): the [`hover`], continued to
/// that speed at the hover's beat-mean pitch (`speed` 0: the hover itself).
pub fn exact_level_flight(plant: &Plant, speed: f64, steps_per_beat: usize) -> Result<ExactHover> {
    let h0 = hover(plant, steps_per_beat)?;
    if speed == 0.0 {
        return Ok(h0);
    }
    exact_trim(plant, &h0.controls, &h0.map.start, [0.0, speed, h0.map.mean[2]], steps_per_beat)
}

/// [`hover`] from an averaged trim the caller already has (`avg` is `plant`'s first-order average).
pub fn hover_from(
    plant: &Plant,
    avg: &crate::analysis::averaging::Averaged,
    t: &crate::analysis::trim::Trim,
    steps_per_beat: usize,
) -> Result<ExactHover> {
    let guess = avg.periodic_start(&t.state, &t.controls)?;
    exact_hover(plant, &t.controls, &guess, t.state[2], steps_per_beat)
}

/// The exact hover's operating point as a [`crate::analysis::trim::Trim`]: the beat-mean state and the hover controls.
pub fn hover_trim(h: &ExactHover) -> crate::analysis::trim::Trim {
    let mut state = h.map.mean;
    state[3] = 0.0; // the beat mean of q on a periodic orbit is zero (θ returns); drop round-off.
    crate::analysis::trim::Trim { state, controls: h.controls, residual: h.residual, iterations: h.iterations }
}
