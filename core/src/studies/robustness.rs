//! The closed-loop studies of chapter 5: how large a speed step the hover controller survives on the
//! time-periodic model (section 5.1), how heavy the wings may be before the Model 1 controller fails on
//! Model 2 (section 5.2), and the closed-loop bandwidth beyond which the periodic model is no longer
//! stabilised although the averaged one is (sections 5.1, 5.5).
//!
//! "Survives" is every summary's "followed" ([`crate::flight::summary::Tolerance`] at its defaults): the run
//! does not leave the model's domain, over the last second the wing-beat mean of the commanded output is
//! within 10 % of the command (plus 0.01 m/s) and the other outputs within 0.05 m/s and 0.05 rad of zero,
//! and no control is on a limit in that second.

use crate::analysis::averaging::Coordinates;
use crate::control::design::match_crossover;
use crate::control::loops::{input_crossover, output_bandwidth};
use crate::control::{ServoDesign, Weights};
use crate::error::Result;
use crate::flight::fidelity::Fidelity;
use crate::flight::hover::{closed_loop_floquet, design_hover, design_hover_in, fly, Feedback, HoverController};
use crate::flight::run::run_closed_loop;
use crate::flight::scenario::Scenario;
use crate::flight::summary::survived;
use crate::model::dynamics::{Model, Plant};
use crate::model::params::Params;
use crate::vehicle::spec::{flown, flown_in, Flown};
use serde::Serialize;

/// Length of every study run (s).
pub const RUN_SECONDS: f64 = 5.0;

fn step_survives(fid: Fidelity, plant: &Flown, c: &ServoDesign, refs: [f64; 3]) -> Result<bool> {
    let s = Scenario { decimate: 10, ..Scenario::step(refs, RUN_SECONDS) };
    Ok(survived(&run_closed_loop(fid, &plant.avg, &plant.linear, c, &s)?, &refs))
}

/// Largest value in `[lo, hi]` for which `ok` holds, by bisection assuming `ok(lo)`; `None` if `ok(lo)`
/// fails, `hi` if `ok(hi)` holds.
fn largest(lo: f64, hi: f64, iterations: usize, mut ok: impl FnMut(f64) -> Result<bool>) -> Result<Option<f64>> {
    if !ok(lo)? {
        return Ok(None);
    }
    if ok(hi)? {
        return Ok(Some(hi));
    }
    let (mut a, mut b) = (lo, hi);
    for _ in 0..iterations {
        let m = 0.5 * (a + b);
        if ok(m)? {
            a = m;
        } else {
            b = m;
        }
    }
    Ok(Some(a))
}

/// Result of the speed study for one plant model.
#[derive(Debug, Clone, Serialize)]
pub struct SpeedLimit {
    /// Model flown.
    pub plant_model: Model,
    /// Largest step in `u` (m/s) followed on the periodic model (`None`: not even 0.01 m/s).
    pub max_u_step: Option<f64>,
    /// Largest step in `w` (m/s).
    pub max_w_step: Option<f64>,
}

/// Section 5.1: the largest steps in `u` and `w` (up to 3 m/s, to 1 cm/s) that `controller` follows on the
/// time-periodic model of `plant_model`.
pub fn speed_study(
    params: Params,
    controller: &ServoDesign,
    plant_model: Model,
    progress: &mut dyn FnMut(&str),
) -> Result<SpeedLimit> {
    let plant = flown(params, plant_model)?;
    let mut axis = |i: usize| {
        largest(0.01, 3.0, 9, |v| {
            let mut r = [0.0; 3];
            r[i] = v;
            progress(&format!("{} step {:.3} m/s", ["u", "w"][i], v));
            step_survives(Fidelity::Periodic, &plant, controller, r)
        })
    };
    Ok(SpeedLimit { plant_model, max_u_step: axis(0)?, max_w_step: axis(1)? })
}

/// Result of the wing-mass study.
#[derive(Debug, Clone, Serialize)]
pub struct WingMassLimit {
    /// Step command used (m/s in u).
    pub u_step: f64,
    /// Largest mass of one wing, in % of the body mass, at which the Model 1 controller still flies the
    /// periodic Model 2 (`None`: fails even with massless wings).
    pub max_wing_mass_percent: Option<f64>,
    /// Table 2.1's value, for reference (%).
    pub nominal_percent: f64,
}

/// Section 5.2: the Model 1 hover controller on the periodic Model 2 with heavier and heavier wings
/// (each wing 0…30 % of the body mass, to 0.1 %), following a 0.1 m/s step in `u`.
pub fn wing_mass_study(
    params: Params,
    controller: &ServoDesign,
    progress: &mut dyn FnMut(&str),
) -> Result<WingMassLimit> {
    let u_step = 0.1;
    let nominal = 100.0 * params.vehicle.wing_mass / params.vehicle.body_mass;
    let limit = largest(0.0, 30.0, 9, |pct| {
        let mut p = params;
        p.vehicle.wing_mass = pct / 100.0 * params.vehicle.body_mass;
        progress(&format!("wing mass {pct:.2} % of body"));
        match flown(p, Model::M2) {
            Ok(plant) => step_survives(Fidelity::Periodic, &plant, controller, [u_step, 0.0, 0.0]),
            Err(_) => Ok(false), // no hover trim: the wings are too heavy to hover with this stroke
        }
    })?;
    Ok(WingMassLimit { u_step, max_wing_mass_percent: limit, nominal_percent: nominal })
}

/// One design of the bandwidth study.
#[derive(Debug, Clone, Serialize)]
pub struct BandwidthPoint {
    /// Input crossover of the design (rad/s).
    pub input_crossover: f64,
    /// `−3 dB` bandwidth of `T_o` (rad/s).
    pub output_bandwidth: Option<f64>,
    /// Minimum closed-loop damping.
    pub min_damping: f64,
    /// Follows a 0.1 m/s `u` step on the averaged model.
    pub averaged_ok: bool,
    /// Follows it on the time-periodic model.
    pub periodic_ok: bool,
}

/// Result of the bandwidth study.
#[derive(Debug, Clone, Serialize)]
pub struct BandwidthStudy {
    /// Model flown (and designed on).
    pub model: Model,
    /// Coordinates of the averaged model designed on.
    pub averaging: Coordinates,
    /// Flapping frequency ω (rad/s).
    pub flapping_frequency: f64,
    /// Designs with rising input crossover.
    pub points: Vec<BandwidthPoint>,
    /// Largest `T_o` bandwidth at which the periodic model is still stabilised (rad/s).
    pub max_periodic_bandwidth: Option<f64>,
}

/// Sections 5.1/5.5: designs of rising input crossover (the default weights with `R` scaled) on the
/// averaged linearisation in `averaging`'s coordinates, each flown on that averaged and the time-periodic
/// model (from the averaged trim).
pub fn bandwidth_study(
    params: Params,
    model: Model,
    crossovers: &[f64],
    averaging: Coordinates,
    progress: &mut dyn FnMut(&str),
) -> Result<BandwidthStudy> {
    let plant = flown_in(params, model, averaging)?;
    let mut points = Vec::new();
    for &wc in crossovers {
        progress(&format!("input crossover {wc:.0} rad/s"));
        let d = match match_crossover(&plant.linear, &Weights::default(), wc) {
            Ok(d) => d,
            Err(_) => continue,
        };
        let refs = [0.1, 0.0, 0.0];
        points.push(BandwidthPoint {
            input_crossover: input_crossover(&d).unwrap_or(wc),
            output_bandwidth: output_bandwidth(&d),
            min_damping: d.min_damping(),
            averaged_ok: step_survives(Fidelity::Averaged, &plant, &d, refs)?,
            periodic_ok: step_survives(Fidelity::Periodic, &plant, &d, refs)?,
        });
    }
    let max_periodic_bandwidth = points
        .iter()
        .filter(|p| p.periodic_ok)
        .filter_map(|p| p.output_bandwidth)
        .fold(None, |m: Option<f64>, b| Some(m.map_or(b, |v| v.max(b))));
    Ok(BandwidthStudy { model, averaging, flapping_frequency: params.stroke.omega(), points, max_periodic_bandwidth })
}

/// Table 4.6's closed-loop columns: the largest input crossover (from `crossovers`, ascending) at which
/// the time-periodic model still follows a 0.1 m/s `u` step, with the `T_o` bandwidth of that design.
/// Designs are the default weights with `R` scaled; the search stops at the first crossover that fails.
pub fn max_periodic_crossover(params: Params, model: Model, crossovers: &[f64]) -> Result<Option<(f64, Option<f64>)>> {
    let plant = flown(params, model)?;
    let mut best = None;
    for &wc in crossovers {
        let Ok(d) = match_crossover(&plant.linear, &Weights::default(), wc) else { break };
        if !step_survives(Fidelity::Periodic, &plant, &d, [0.1, 0.0, 0.0])? {
            break;
        }
        best = Some((input_crossover(&d).unwrap_or(wc), output_bandwidth(&d)));
    }
    Ok(best)
}

/// One design of the Floquet bandwidth study.
#[derive(Debug, Clone, Serialize)]
pub struct FloquetPoint {
    /// Input crossover of the continuous design on the averaged model (rad/s).
    pub input_crossover: f64,
    /// `−3 dB` bandwidth of its `T_o` (rad/s).
    pub output_bandwidth: Option<f64>,
    /// Largest real part of the averaged closed loop's poles (1/s): negative, the averaged loop is stable.
    pub averaged_max_real: f64,
    /// Largest closed-loop Floquet multiplier modulus per feedback kind, in [`Feedback::ALL`] order
    /// (`None`: the closed-loop beat map could not be evaluated, the loop diverges within one beat).
    pub spectral_radius: [Option<f64>; 3],
    /// The continuous servo's stroke commands over its closed-loop orbit, where it has one (the analysis
    /// applies no command limits, so the mean `α_m` may lie beyond the lift peak a flight is limited to).
    pub continuous_orbit: Option<crate::flight::hover::OrbitCommands>,
}

/// The exact answer to "how high may the bandwidth be for averaging to stay valid".
#[derive(Debug, Clone, Serialize)]
pub struct FloquetBandwidth {
    /// Model flown and designed on.
    pub model: Model,
    /// Coordinates of the averaged linearisation the continuous designs are matched on.
    pub averaging: Coordinates,
    /// Flapping frequency ω (rad/s).
    pub flapping_frequency: f64,
    /// Designs with rising crossover.
    pub points: Vec<FloquetPoint>,
    /// Per feedback kind, the largest input crossover (rad/s) whose periodic closed loop is stable,
    /// below the first one that is not (`None`: not even the first).
    pub max_stable_crossover: [Option<f64>; 3],
    /// The `T_o` bandwidth of that design (rad/s).
    pub max_stable_bandwidth: [Option<f64>; 3],
    /// The lift peak's `α_m` (rad): the upper `α_m` command limit of a flight about this hover.
    pub lift_peak_alpha_m: f64,
}

/// Crossovers of the closed-loop Floquet bandwidth search (rad/s): 17 points, logarithmic from 10 to 400
/// (`hawkmoth study floquet`, and the validity maps at 30 Hz).
pub fn floquet_crossovers() -> Vec<f64> {
    crate::control::loops::log_grid(10.0, 400.0, 17)
}

/// Designs of rising input crossover (the default weights with `R` scaled, matched on the averaged
/// linearisation in `averaging`'s coordinates), each with the closed-loop Floquet multipliers of the three feedback kinds at the exact
/// hover of the time-periodic model (the same weights for the beat-map design).
pub fn floquet_bandwidth(
    params: Params,
    model: Model,
    crossovers: &[f64],
    steps_per_beat: usize,
    averaging: Coordinates,
    progress: &mut dyn FnMut(&str),
) -> Result<FloquetBandwidth> {
    let plant = Plant::new(params, model)?;
    let base = design_hover_in(&plant, &Weights::default(), Feedback::BeatMap, steps_per_beat, averaging)?;
    let averaged = flown_in(params, model, averaging)?;
    let mut points = Vec::new();
    for &wc in crossovers {
        progress(&format!("input crossover {wc:.0} rad/s"));
        let Ok(d) = match_crossover(&averaged.linear, &Weights::default(), wc) else { continue };
        let mut radius = [None; 3];
        let mut continuous_orbit = None;
        for (k, fb) in Feedback::ALL.iter().enumerate() {
            let c = base.redesign(&d.weights, *fb)?;
            let f = closed_loop_floquet(&plant, &c).ok();
            radius[k] = f.as_ref().map(|f| f.spectral_radius);
            if *fb == Feedback::Continuous {
                continuous_orbit = f.map(|f| f.commands);
            }
        }
        points.push(FloquetPoint {
            input_crossover: input_crossover(&d).unwrap_or(wc),
            output_bandwidth: output_bandwidth(&d),
            averaged_max_real: d.closed_loop_poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max),
            spectral_radius: radius,
            continuous_orbit,
        });
    }
    let mut max_stable_crossover = [None; 3];
    let mut max_stable_bandwidth = [None; 3];
    for k in 0..3 {
        for p in &points {
            if !matches!(p.spectral_radius[k], Some(r) if r < 1.0) {
                break;
            }
            max_stable_crossover[k] = Some(p.input_crossover);
            max_stable_bandwidth[k] = p.output_bandwidth;
        }
    }
    Ok(FloquetBandwidth {
        model,
        averaging,
        flapping_frequency: params.stroke.omega(),
        points,
        max_stable_crossover,
        max_stable_bandwidth,
        lift_peak_alpha_m: base.lift_peak.alpha_m,
    })
}

/// Whether `controller` flying the time-periodic `plant` from its exact hover follows `refs` (the
/// module's "survives" criterion on the beat means over the last second, no divergence).
fn flies(plant: &Plant, controller: &HoverController, refs: [f64; 3]) -> Result<bool> {
    let run = fly(plant, controller, &Scenario::step(refs, RUN_SECONDS))?;
    Ok(survived(&run, &refs))
}

/// Exact hovers found so far, to warm-start the next search of a bisection (continuation in the
/// parameter): a heavier vehicle's hover orbit is found from the nearest lighter one's.
#[derive(Default)]
struct Warm(Vec<(f64, crate::analysis::beatmap::ExactHover)>);

impl Warm {
    /// Whether `plant` has a hover orbit: from the nearest known orbit (by wing mass), else from the
    /// averaged trim.
    fn hovers(&mut self, plant: &Plant, n: usize) -> bool {
        let m = plant.params().vehicle.wing_mass;
        let near = self.0.iter().min_by(|a, b| (a.0 - m).abs().total_cmp(&(b.0 - m).abs())).map(|(_, h)| h.clone());
        let found = near
            .and_then(|h| {
                crate::analysis::beatmap::exact_hover(plant, &h.controls, &h.map.start, h.map.mean[2], n).ok()
            })
            .or_else(|| crate::analysis::beatmap::hover(plant, n).ok());
        match found {
            Some(h) => {
                self.0.push((m, h));
                true
            }
            None => false,
        }
    }
}

/// One row of the exact wing-mass study.
#[derive(Debug, Clone, Serialize)]
pub struct WingMassRow {
    /// Feedback kind.
    pub feedback: Feedback,
    /// Model the controller is designed on (Model 1: massless wings; Model 2: at each wing mass).
    pub controller_model: Model,
    /// Largest mass of one wing (mg) at which it still follows the study's command on the periodic
    /// Model 2 (`None`: not even with massless wings).
    pub max_wing_mass_mg: Option<f64>,
    /// The same in % of the body mass.
    pub max_wing_mass_percent: Option<f64>,
}

/// The wing-mass study on the exact hover: per controller, the heaviest wings it flies, beside the
/// heaviest wings for which a hover orbit exists at all.
#[derive(Debug, Clone, Serialize)]
pub struct ExactWingMassStudy {
    /// Step command of every run: `[u, w, θ]` beat-mean deviations (m/s, m/s, rad).
    pub command: [f64; 3],
    /// Table 2.1's wing mass (mg) and its share of the body mass (%).
    pub nominal_mg: f64,
    /// Nominal share of the body mass (%).
    pub nominal_percent: f64,
    /// Largest wing mass (mg) with a hover orbit of the time-periodic Model 2.
    pub hover_exists_mg: f64,
    /// The same in % of the body mass.
    pub hover_exists_percent: f64,
    /// One row per feedback kind and controller model.
    pub rows: Vec<WingMassRow>,
}

/// Largest wing mass in % of the body mass (0…`hi`, `iterations` bisections) for which `ok` holds.
fn largest_wing_mass(
    params: Params,
    hi: f64,
    iterations: usize,
    mut ok: impl FnMut(Params) -> Result<bool>,
) -> Result<Option<f64>> {
    largest(0.0, hi, iterations, |pct| {
        let mut p = params;
        p.vehicle.wing_mass = pct / 100.0 * params.vehicle.body_mass;
        ok(p)
    })
}

/// Section 5.2 redone on the real vehicle. Every run starts on the exact hover orbit of the periodic
/// Model 2 at the wing mass tried and follows a 0.1 m/s horizontal step (inside the envelope wherever a
/// hover orbit exists with some margin).
pub fn exact_wing_mass_study(params: Params, progress: &mut dyn FnMut(&str)) -> Result<ExactWingMassStudy> {
    const N: usize = 100;
    let command = [0.0, 0.1, 0.0];
    let body = params.vehicle.body_mass;
    let mut warm = Warm::default();
    let exists = largest_wing_mass(params, 10.0, 8, |p| {
        progress(&format!("hover orbit at wing mass {:.2} mg", p.vehicle.wing_mass * 1e6));
        Ok(warm.hovers(&Plant::new(p, Model::M2)?, N))
    })?
    .unwrap_or(0.0);
    let mut rows = Vec::new();
    // Model 1 has massless wings: its controller is the same at every wing mass, designed once.
    let m1 = design_hover(&Plant::new(params, Model::M1)?, &Weights::default(), Feedback::BeatMap, N)?;
    for cm in [Model::M1, Model::M2] {
        for fb in Feedback::ALL {
            let limit = largest_wing_mass(params, exists, 8, |p| {
                progress(&format!("{} controller on {} at {:.2} mg", fb.name(), cm.name(), p.vehicle.wing_mass * 1e6));
                let m2 = Plant::new(p, Model::M2)?;
                let designed = match cm {
                    Model::M1 => Ok(m1.with_feedback(fb)),
                    Model::M2 => design_hover(&m2, &Weights::default(), fb, N),
                };
                let Ok(c) = designed else { return Ok(false) };
                match flies(&m2, &c, command) {
                    Ok(v) => Ok(v),
                    Err(_) => Ok(false),
                }
            })?;
            rows.push(WingMassRow {
                feedback: fb,
                controller_model: cm,
                max_wing_mass_mg: limit.map(|pct| pct / 100.0 * body * 1e6),
                max_wing_mass_percent: limit,
            });
        }
    }
    Ok(ExactWingMassStudy {
        command,
        nominal_mg: params.vehicle.wing_mass * 1e6,
        nominal_percent: 100.0 * params.vehicle.wing_mass / body,
        hover_exists_mg: exists / 100.0 * body * 1e6,
        hover_exists_percent: exists,
        rows,
    })
}

/// The largest steps followed on the time-periodic model per direction, beside the envelope.
#[derive(Debug, Clone, Serialize)]
pub struct ExactSpeedStudy {
    /// Model flown and designed on.
    pub model: Model,
    /// Feedback kind.
    pub feedback: Feedback,
    /// Largest climb step (m/s) followed (`None`: not even 0.01 m/s).
    pub climb: Option<f64>,
    /// Largest descent step (m/s, positive).
    pub descent: Option<f64>,
    /// Largest horizontal step (m/s).
    pub horizontal: Option<f64>,
    /// The steady envelope on exact periodic orbits.
    pub envelope: crate::analysis::envelope::Envelope,
}

/// Section 5.1 redone: per direction, the largest step (0.01…3 m/s, bisection) that the `feedback`
/// controller designed on `model` follows on its periodic model, beside `envelope` (that model's, from
/// [`crate::analysis::envelope::envelope`]: the caller computes it once for all feedback kinds).
pub fn exact_speed_study(
    params: Params,
    model: Model,
    feedback: Feedback,
    envelope: &crate::analysis::envelope::Envelope,
    progress: &mut dyn FnMut(&str),
) -> Result<ExactSpeedStudy> {
    let plant = Plant::new(params, model)?;
    let c = design_hover(&plant, &Weights::default(), feedback, 100)?;
    let envelope = envelope.clone();
    let mut axis = |i: usize, sign: f64, name: &str| {
        largest(0.01, 3.0, 9, |v| {
            let mut r = [0.0; 3];
            r[i] = sign * v;
            progress(&format!("{name} step {v:.3} m/s"));
            flies(&plant, &c, r)
        })
    };
    Ok(ExactSpeedStudy {
        model,
        feedback,
        climb: axis(0, 1.0, "climb")?,
        descent: axis(0, -1.0, "descent")?,
        horizontal: axis(1, 1.0, "horizontal")?,
        envelope,
    })
}

/// One flap amplitude of the amplitude study.
#[derive(Debug, Clone, Serialize)]
pub struct AmplitudeRow {
    /// Flap amplitude `φ_m` (deg).
    pub phi_m_deg: f64,
    /// Exact hover `α_m` of the nominal vehicle at this amplitude (deg); `None`: no hover orbit.
    pub hover_alpha_m_deg: Option<f64>,
    /// Fastest steady climb at this amplitude (m/s), at the lift peak.
    pub climb_speed: Option<f64>,
    /// Largest mass of one wing (mg) with a hover orbit at this amplitude.
    pub max_wing_mass_mg: Option<f64>,
}

/// How far the flap amplitude as a fourth control extends the envelope: per `φ_m`, the exact hover, the
/// fastest climb and the heaviest wings that can hover (bisection on 0…30 % of the body mass).
pub fn amplitude_study(
    params: Params,
    amplitudes_deg: &[f64],
    progress: &mut dyn FnMut(&str),
) -> Result<Vec<AmplitudeRow>> {
    let mut rows = Vec::new();
    for &deg in amplitudes_deg {
        progress(&format!("flap amplitude {deg:.0} deg"));
        let mut p = params;
        p.stroke.flap_amplitude = deg.to_radians();
        let plant = Plant::new(p, Model::M2)?;
        let h = crate::analysis::beatmap::hover(&plant, 100).ok();
        let climb = match &h {
            Some(h) => crate::analysis::envelope::lift_peak(&plant, h).ok().map(|l| l.climb_speed),
            None => None,
        };
        let mut warm = Warm::default();
        let wm = largest_wing_mass(p, 30.0, 11, |q| Ok(warm.hovers(&Plant::new(q, Model::M2)?, 100)))?;
        rows.push(AmplitudeRow {
            phi_m_deg: deg,
            hover_alpha_m_deg: h.map(|h| h.controls[1].to_degrees()),
            climb_speed: climb,
            max_wing_mass_mg: wm.map(|pct| pct / 100.0 * p.vehicle.body_mass * 1e6),
        });
    }
    Ok(rows)
}
