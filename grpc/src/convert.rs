//! The one place where protocol messages become core types and back, and core errors become statuses.

use super::pb;
use hawkmoth::analysis::averaging::{Coordinates, Order};
use hawkmoth::analysis::numeric::Pole;
use hawkmoth::analysis::trim::Trim;
use hawkmoth::flight::fidelity::Fidelity;
use hawkmoth::flight::hover::Feedback;
use hawkmoth::model::dynamics::{validate_state, Model, State};
use hawkmoth::model::params::{validate_controls, Controls, Params};
use hawkmoth::Error;
use tonic::Status;

/// Maps a core error to the status a client can act on.
pub fn status(e: Error) -> Status {
    use hawkmoth::ErrorKind;
    match (e.kind(), &e) {
        (ErrorKind::Input, _) => Status::invalid_argument(e.to_string()),
        // A vehicle with no hover orbit, a state no trim reaches: the request asks the impossible, and the
        // client changes its input.
        (ErrorKind::NoSolution, Error::NoHoverOrbit { .. } | Error::Unreachable(_)) => {
            Status::invalid_argument(e.to_string())
        }
        // A singular Jacobian, a multiplier at 1, a solver that stalls: the requested configuration has no
        // (computable) answer, which the client can change; not a fault of the server.
        (ErrorKind::NoSolution, Error::Numerical(why)) => {
            Status::failed_precondition(format!("the requested configuration has no numerical solution: {why}"))
        }
        (ErrorKind::NoSolution | ErrorKind::Diverged, _) => Status::failed_precondition(e.to_string()),
        (ErrorKind::Cancelled, _) => Status::cancelled(e.to_string()),
        (ErrorKind::Memory, _) => Status::resource_exhausted(e.to_string()),
    }
}

/// `INVALID_ARGUMENT` naming a field.
pub fn invalid(field: &str, why: impl std::fmt::Display) -> Status {
    Status::invalid_argument(format!("{field}: {why}"))
}

/// The model enum; unspecified means Model 1. `MODEL_M3` is refused: only the scenario calls fly it
/// ([`model_or_m3`]).
pub fn model(m: i32) -> Result<Model, Status> {
    match model_or_m3(m)? {
        (m, false) => Ok(m),
        (_, true) => Err(invalid(
            "model",
            "MODEL_M3 is served by the sessions, AnalysisService.ComputeTrim and ControlService.RunScenario and RunSweep only (MODEL_M1 or MODEL_M2 here)",
        )),
    }
}

/// The model enum with Model 3: `(Model::M2, true)` for `MODEL_M3`, whose body is Model 2's.
pub fn model_or_m3(m: i32) -> Result<(Model, bool), Status> {
    match pb::Model::try_from(m) {
        Ok(pb::Model::M1) | Ok(pb::Model::Unspecified) => Ok((Model::M1, false)),
        Ok(pb::Model::M2) => Ok((Model::M2, false)),
        Ok(pb::Model::M3) => Ok((Model::M2, true)),
        Err(_) => Err(invalid("model", format!("unknown model {m} (MODEL_M1, MODEL_M2 or MODEL_M3)"))),
    }
}

/// Back to the enum.
pub fn model_out(m: Model) -> i32 {
    match m {
        Model::M1 => pb::Model::M1 as i32,
        Model::M2 => pb::Model::M2 as i32,
    }
}

/// The fidelity enum; unspecified means periodic.
pub fn fidelity(f: i32) -> Result<Fidelity, Status> {
    match pb::Fidelity::try_from(f) {
        Ok(pb::Fidelity::Linear) => Ok(Fidelity::Linear),
        Ok(pb::Fidelity::Averaged) => Ok(Fidelity::Averaged),
        Ok(pb::Fidelity::Periodic) | Ok(pb::Fidelity::Unspecified) => Ok(Fidelity::Periodic),
        Err(_) => Err(invalid("fidelity", format!("unknown fidelity {f}"))),
    }
}

/// Whether a trim-kind field asks for the exact periodic hover; `unspecified` is the request's default.
pub fn periodic_trim(kind: i32, unspecified: bool) -> Result<bool, Status> {
    match pb::TrimKind::try_from(kind) {
        Ok(pb::TrimKind::Unspecified) => Ok(unspecified),
        Ok(pb::TrimKind::Averaged) => Ok(false),
        Ok(pb::TrimKind::Periodic) => Ok(true),
        Err(_) => Err(invalid("trim", format!("unknown trim kind {kind} (TRIM_KIND_AVERAGED or TRIM_KIND_PERIODIC)"))),
    }
}

/// The feedback enum; unspecified means the beat-map servo.
pub fn feedback(f: i32) -> Result<Feedback, Status> {
    match pb::Feedback::try_from(f) {
        Ok(pb::Feedback::Continuous) => Ok(Feedback::Continuous),
        Ok(pb::Feedback::BeatMean) => Ok(Feedback::BeatMean),
        Ok(pb::Feedback::BeatMap) | Ok(pb::Feedback::Unspecified) => Ok(Feedback::BeatMap),
        Ok(pb::Feedback::BeatMapAmplitude) => Ok(Feedback::BeatMapAmplitude),
        Err(_) => Err(invalid("feedback", format!("unknown feedback {f}"))),
    }
}

/// The averaging enum; unspecified means the thesis's velocity coordinates.
pub fn averaging(a: i32) -> Result<Coordinates, Status> {
    match pb::Averaging::try_from(a) {
        Ok(pb::Averaging::Velocity) | Ok(pb::Averaging::Unspecified) => Ok(Coordinates::Velocity),
        Ok(pb::Averaging::Momentum) => Ok(Coordinates::Momentum),
        Err(_) => {
            Err(invalid("averaging", format!("unknown averaging {a} (AVERAGING_VELOCITY or AVERAGING_MOMENTUM)")))
        }
    }
}

/// The gusts and turbulence of a scenario message, built for `duration` s (`None`: neither).
pub fn wind(
    w: Option<&pb::Wind>,
    duration: f64,
) -> Result<Option<std::sync::Arc<hawkmoth::model::wind::Wind>>, Status> {
    use hawkmoth::model::wind::{Axis, Dryden, Gust, WindSpec};
    let Some(w) = w else { return Ok(None) };
    if w.gusts.is_empty() && w.turbulence.is_none() {
        return Ok(None);
    }
    let gusts = w
        .gusts
        .iter()
        .map(|g| {
            let axis = match pb::WindAxis::try_from(g.axis) {
                Ok(pb::WindAxis::Horizontal) => Axis::Horizontal,
                Ok(pb::WindAxis::Vertical) => Axis::Vertical,
                _ => return Err(invalid("gust.axis", "WIND_AXIS_HORIZONTAL or WIND_AXIS_VERTICAL")),
            };
            Ok(Gust { axis, amplitude: g.amplitude, start: g.start, duration: g.duration })
        })
        .collect::<Result<Vec<_>, Status>>()?;
    let turbulence =
        w.turbulence.map(|t| Dryden { intensity: t.intensity, scale: t.scale, speed: t.speed, seed: t.seed });
    let spec = WindSpec { gusts, turbulence, ..WindSpec::still() };
    Ok(Some(std::sync::Arc::new(spec.build(duration).map_err(status)?)))
}

/// RK4 steps per beat; 0 means 100.
pub fn steps_per_beat(v: u32) -> Result<usize, Status> {
    let n = if v == 0 { 100 } else { v as usize };
    hawkmoth::model::limits::check_steps_per_beat(n).map_err(status)
}

/// A matrix message from a nalgebra matrix.
pub fn matrix_of<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> pb::Matrix {
    pb::Matrix { rows: R as u32, cols: C as u32, data: hawkmoth::analysis::numeric::rows(m).concat() }
}

/// Default parameters with the overrides applied.
pub fn params(overrides: &[pb::ParameterOverride]) -> Result<Params, Status> {
    let mut p = Params::default();
    for o in overrides {
        p.set(&o.name, o.value).map_err(status)?;
    }
    Ok(p)
}

/// Averaging order 1 (also for 0) or 2.
pub fn order(o: u32) -> Result<Order, Status> {
    Order::from_number(o.max(1)).map_err(status)
}

/// A state, checked.
pub fn state(s: &pb::State) -> Result<State, Status> {
    let x = [s.u, s.w, s.theta, s.q];
    validate_state(&x).map_err(status)?;
    Ok(x)
}

/// Back to a message.
pub fn state_out(x: &State) -> pb::State {
    pb::State { u: x[0], w: x[1], theta: x[2], q: x[3] }
}

/// The wind a step holds (`StepRequest.wind`, `SimulateRequest.wind`); absent: none.
pub fn air(w: Option<&pb::WindVelocity>) -> Result<hawkmoth::model::wind::Air, Status> {
    let a = w.map_or(hawkmoth::model::wind::Air::STILL, |w| hawkmoth::model::wind::Air::new(w.horizontal, w.vertical));
    a.validate().map_err(|e| invalid("wind", e))?;
    Ok(a)
}

/// Controls, checked against the stroke's domain.
pub fn controls(c: &pb::StrokeControls) -> Result<Controls, Status> {
    let v = [c.phi_0, c.alpha_m, c.alpha_0];
    if v.iter().any(|x| !x.is_finite()) {
        return Err(invalid("controls", "must be finite"));
    }
    validate_controls(&v).map_err(status)?;
    Ok(v)
}

/// Back to a message.
pub fn controls_out(c: &Controls) -> pb::StrokeControls {
    pb::StrokeControls { phi_0: c[0], alpha_m: c[1], alpha_0: c[2] }
}

/// A trim message.
pub fn trim_out(t: &Trim) -> pb::Trim {
    pb::Trim {
        state: Some(state_out(&t.state)),
        controls: Some(controls_out(&t.controls)),
        residual: t.residual,
        iterations: t.iterations as u32,
    }
}

/// Poles.
pub fn poles_out(p: &[Pole]) -> Vec<pb::Pole> {
    p.iter().map(|p| pb::Pole { re: p.re, im: p.im, damping: p.damping, wn: p.wn }).collect()
}

/// A matrix, row-major on the wire.
pub fn matrix<const R: usize, const C: usize>(m: &nalgebra::SMatrix<f64, R, C>) -> pb::Matrix {
    pb::Matrix { rows: R as u32, cols: C as u32, data: hawkmoth::analysis::numeric::rows(m).concat() }
}

/// A finite, non-negative duration field.
pub fn positive(field: &str, v: f64) -> Result<f64, Status> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(field, format!("must be finite and > 0, got {v}")))
    }
}

/// Model 3's settings (the drive, the inner loop), one check for every request that carries them:
/// `(field, given, default)` with `None` for absent. For Model 3 each value is the given one or its
/// default, and must be finite and > 0; for any other model a given setting is refused (it would be
/// ignored) and the answer is `None`.
pub fn model3_settings<const N: usize>(
    is_m3: bool,
    settings: [(&str, Option<f64>, f64); N],
) -> Result<Option<[f64; N]>, Status> {
    if !is_m3 {
        return match settings.iter().find(|s| s.1.is_some()) {
            Some((field, _, _)) => Err(invalid(field, "applies to MODEL_M3 only")),
            None => Ok(None),
        };
    }
    let mut v = [0.0; N];
    for (i, (field, given, default)) in settings.into_iter().enumerate() {
        v[i] = positive(field, given.unwrap_or(default))?;
    }
    Ok(Some(v))
}
