//! `hawkmoth.v1.ControlService`: LQ design, closed-loop scenarios and sweeps.

use super::convert::{
    averaging, controls_out, feedback, fidelity, invalid, matrix, model, model3_settings, model_or_m3, params,
    periodic_trim, poles_out, state_out, trim_out,
};
use super::pb::{self, control_service_server::ControlService};
use super::runtime::{deadline_of, until, Runtime};
use hawkmoth::analysis::trim::Trim;
use hawkmoth::control::loops::{input_crossover, output_bandwidth, settling_time};
use hawkmoth::control::Weights;
use hawkmoth::flight::scenario::{ClosedLoopRun, Scenario};
use hawkmoth::flight::summary::RunSummary;
use hawkmoth::vehicle::spec::{design_controller, run_spec, ClosedLoopSpec, ControllerSpec};
use hawkmoth::{control::flap_loop::FlapLoop, model::model3::Actuator};
use std::pin::Pin;
use tokio_stream::wrappers::ReceiverStream;
use tokio_stream::Stream;
use tonic::{Request, Response, Status};

/// The service.
pub struct Control {
    /// The server's pools and shutdown.
    pub rt: Runtime,
}

/// Longest scenario one request may run (s).
pub const MAX_DURATION: f64 = 600.0;
/// Most values in one sweep.
pub const MAX_SWEEP: usize = 256;
/// Samples per streamed message.
const CHUNK: usize = 4096;
/// Most memory the samples of one scenario may hold (bytes), checked before the work starts.
pub const MEMORY_BUDGET: usize = 256 << 20;

/// Refuses, before any work, a scenario whose kept samples would exceed [`MEMORY_BUDGET`].
fn check_memory(sp: &Spec) -> Result<(), Status> {
    let s = &sp.scenario;
    let steps = s.duration * sp.params.stroke.frequency_hz * s.steps_per_beat as f64;
    let kept = steps / s.decimate.max(1) as f64 + 2.0;
    let bytes = kept * std::mem::size_of::<hawkmoth::flight::scenario::ClosedLoopSample>() as f64;
    if bytes > MEMORY_BUDGET as f64 {
        return Err(Status::resource_exhausted(format!(
            "the run would keep {kept:.0} samples ({:.0} MiB), more than the {} MiB one request may hold: raise decimate or shorten duration",
            bytes / (1 << 20) as f64,
            MEMORY_BUDGET >> 20
        )));
    }
    Ok(())
}

fn weights(q: &[f64], r: &[f64]) -> Result<Weights, Status> {
    let d = Weights::default();
    let q = if q.is_empty() { d.q.to_vec() } else { q.to_vec() };
    let r = if r.is_empty() { d.r.to_vec() } else { r.to_vec() };
    Weights::from_slices(&q, &r).map_err(super::convert::status)
}

type Spec = ClosedLoopSpec;

fn spec(s: Option<&pb::ScenarioSpec>) -> Result<Spec, Status> {
    let s = s.ok_or_else(|| invalid("scenario", "required"))?;
    let (m, is_m3) = model_or_m3(s.model)?;
    let cm = if s.controller_model == pb::Model::Unspecified as i32 { m } else { model(s.controller_model)? };
    let model3 = model3_spec(s, is_m3)?;
    let duration = if s.duration == 0.0 { 5.0 } else { s.duration };
    if !(duration.is_finite() && duration > 0.0) {
        return Err(invalid("duration", format!("must be finite and > 0, got {duration}")));
    }
    if duration > MAX_DURATION {
        return Err(Status::resource_exhausted(format!(
            "duration: at most {MAX_DURATION} s per scenario, got {duration}"
        )));
    }
    let refs = [s.u_ref, s.w_ref, s.theta_ref];
    let base = Scenario::step(refs, duration);
    let sp = Spec {
        model: m,
        params: params(&s.parameters)?,
        controller_model: cm,
        weights: weights(&s.q, &s.r)?,
        fidelity: fidelity(s.fidelity)?,
        exact: if periodic_trim(s.trim, true)? { Some(feedback(s.feedback)?) } else { None },
        model3,
        design_params: None,
        averaging: averaging(s.averaging)?,
        wind: super::convert::wind(s.wind.as_ref(), duration + 1.0)?,
        scenario: Scenario {
            steps_per_beat: if s.steps_per_beat == 0 { base.steps_per_beat } else { s.steps_per_beat as usize },
            decimate: if s.decimate == 0 { base.decimate } else { s.decimate as usize },
            ..base
        },
    };
    hawkmoth::model::limits::check_steps_per_beat(sp.scenario.steps_per_beat).map_err(super::convert::status)?;
    sp.check().map_err(super::convert::status)?;
    check_memory(&sp)?;
    Ok(sp)
}

/// What Model 3 takes beyond a Model 2 scenario, checked (0 on the wire: the default), and refused on any
/// other model: `[rotor ratio, quality, inner bandwidth / ω]`. (Model 3's rules on fidelity, feedback and
/// design model are core's, [`ClosedLoopSpec::check`].)
fn model3_spec(s: &pb::ScenarioSpec, is_m3: bool) -> Result<Option<[f64; 3]>, Status> {
    let given = |v: f64| (v != 0.0).then_some(v);
    model3_settings(
        is_m3,
        [
            ("drive_rotor_ratio", given(s.drive_rotor_ratio), Actuator::DEFAULT_ROTOR_RATIO),
            ("drive_quality", given(s.drive_quality), Actuator::DEFAULT_QUALITY),
            ("inner_bandwidth", given(s.inner_bandwidth), FlapLoop::DEFAULT_BANDWIDTH_RATIO),
        ],
    )
}

/// The run and the controller's operating point.
fn run(sp: &Spec) -> hawkmoth::Result<(ClosedLoopRun, Trim)> {
    run_spec(sp)
}

fn summary(r: &ClosedLoopRun, refs: &[f64; 3]) -> pb::ScenarioSummary {
    // Core's summary, in the wire's shape: a saturation per stroke control (first time -1: never), the
    // amplitude's when the feedback moves it.
    let s = RunSummary::of(r, refs);
    let on = |control: &str| {
        let l = s.limits.iter().find(|l| l.control == control);
        pb::Saturation { first_time: l.map(|l| l.first), duration: l.map_or(0.0, |l| l.duration) }
    };
    pb::ScenarioSummary {
        diverged: r.diverged.is_some(),
        diverged_time: s.diverged_time,
        diverged_reason: s.diverged.clone().unwrap_or_default(),
        saturation: ["phi_0", "alpha_m", "alpha_0"].map(on).to_vec(),
        amplitude_saturation: r.amplitude_saturation.map(|_| on("phi_m")),
        final_mean_deviation: s.final_mean_deviation.map(|m| state_out(&m.to_array())),
        followed: Some(s.followed),
        criterion: s.criterion.clone(),
    }
}

type ScenarioStream = Pin<Box<dyn Stream<Item = Result<pb::RunScenarioResponse, Status>> + Send>>;
type SweepStream = Pin<Box<dyn Stream<Item = Result<pb::RunSweepResponse, Status>> + Send>>;

#[tonic::async_trait]
impl ControlService for Control {
    async fn design_lqr(&self, req: Request<pb::DesignLqrRequest>) -> Result<Response<pb::DesignLqrResponse>, Status> {
        let r = req.into_inner();
        let (m, p, w, averaging) =
            (model(r.model)?, params(&r.parameters)?, weights(&r.q, &r.r)?, averaging(r.averaging)?);
        let wc = r.input_crossover;
        if !wc.is_finite() || wc < 0.0 {
            return Err(invalid("input_crossover", format!("must be finite and >= 0, got {wc}")));
        }
        let d = self
            .rt
            .analysis(move || {
                let crossover = (wc > 0.0).then_some(wc);
                design_controller(&ControllerSpec { crossover, averaging, ..ControllerSpec::averaged(p, m, w) })?
                    .into_averaged()
            })
            .await?;
        Ok(Response::new(pb::DesignLqrResponse {
            q: d.weights.q.to_vec(),
            r: d.weights.r.to_vec(),
            k: Some(matrix(&d.k)),
            a_aug: Some(matrix(&d.a_aug)),
            b_aug: Some(matrix(&d.b_aug)),
            closed_loop_poles: poles_out(&d.closed_loop_poles),
            min_damping: d.min_damping(),
            settling_time_s: settling_time(&d).unwrap_or(0.0),
            input_crossover_rad_s: input_crossover(&d).unwrap_or(0.0),
            output_bandwidth_rad_s: output_bandwidth(&d).unwrap_or(0.0),
            riccati_residual: d.riccati_residual,
            operating_point: Some(trim_out(&d.plant.operating_point)),
        }))
    }

    type RunScenarioStream = ScenarioStream;

    async fn run_scenario(
        &self,
        req: Request<pb::RunScenarioRequest>,
    ) -> Result<Response<Self::RunScenarioStream>, Status> {
        // The handler returns the stream at once and the run happens inside it, watching the deadline
        // itself: a handler still computing when `grpc-timeout` runs out is ended by tonic with
        // CANCELLED ("Timeout expired"), where gRPC's status for a passed deadline is DEADLINE_EXCEEDED.
        let deadline = deadline_of(&req);
        let sp = spec(req.into_inner().scenario.as_ref())?;
        let refs = sp.scenario.references;
        let (tx, rx) = tokio::sync::mpsc::channel(4);
        let rt = self.rt.clone();
        tokio::spawn(async move {
            let work = tokio::select! {
                r = rt.scenario_job(move || run(&sp)) => r,
                _ = tx.closed() => return,
                _ = until(deadline) => Err(Status::deadline_exceeded("the scenario's deadline passed")),
            };
            let r = match work {
                Ok((r, _)) => r,
                Err(e) => {
                    let _ = tx.send(Err(e)).await;
                    return;
                }
            };
            let chunks: Vec<_> = r.samples.chunks(CHUNK).collect();
            let n = chunks.len();
            for (i, c) in chunks.into_iter().enumerate() {
                let samples = c
                    .iter()
                    .map(|s| pb::ScenarioSample {
                        time: s.t,
                        deviation: Some(state_out(&s.x)),
                        control_deviation: Some(controls_out(&s.u)),
                    })
                    .collect();
                let msg = pb::RunScenarioResponse { samples, summary: (i + 1 == n).then(|| summary(&r, &refs)) };
                if tx.send(Ok(msg)).await.is_err() {
                    return;
                }
            }
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }

    type RunSweepStream = SweepStream;

    async fn run_sweep(&self, req: Request<pb::RunSweepRequest>) -> Result<Response<Self::RunSweepStream>, Status> {
        let deadline = deadline_of(&req);
        let r = req.into_inner();
        let sp = spec(r.scenario.as_ref())?;
        hawkmoth::model::params::spec(&r.parameter).map_err(super::convert::status)?;
        if r.values.is_empty() {
            return Err(invalid("values", "give at least one value"));
        }
        if let Some(v) = r.values.iter().find(|v| !v.is_finite()) {
            return Err(invalid("values", format!("every value must be finite, got {v}")));
        }
        if r.values.len() > MAX_SWEEP {
            return Err(Status::resource_exhausted(format!(
                "values: at most {MAX_SWEEP} per sweep, got {}",
                r.values.len()
            )));
        }
        // Each value's scenario, built once: held to the memory budget before anything runs (a swept
        // frequency changes how many samples a run keeps); a value the parameter refuses is reported in its
        // own row.
        let mut runs = Vec::with_capacity(r.values.len());
        for &v in &r.values {
            let mut one = sp.clone();
            let built = one.params.set(&r.parameter, v).map(|()| one);
            if let Ok(one) = &built {
                check_memory(one).map_err(|e| {
                    Status::resource_exhausted(format!("{} = {v}: {}", hawkmoth::echo(&r.parameter), e.message()))
                })?;
            }
            runs.push((v, built));
        }
        let (tx, rx) = tokio::sync::mpsc::channel(16);
        for (i, (v, built)) in runs.into_iter().enumerate() {
            let (tx, rt) = (tx.clone(), self.rt.clone());
            tokio::spawn(async move {
                let out = match built {
                    Err(e) => {
                        pb::RunSweepResponse { index: i as u32, value: v, error: e.to_string(), ..Default::default() }
                    }
                    Ok(sp) => {
                        let refs = sp.scenario.references;
                        // A client that stops reading cancels the values still running.
                        let work = tokio::select! {
                            r = rt.scenario_job(move || run(&sp)) => r,
                            _ = tx.closed() => return,
                            _ = until(deadline) => {
                                let _ = tx.send(Err(Status::deadline_exceeded("the sweep's deadline passed"))).await;
                                return;
                            }
                        };
                        match work {
                            Ok((run, d)) => pb::RunSweepResponse {
                                index: i as u32,
                                value: v,
                                error: String::new(),
                                trim: Some(trim_out(&d)),
                                summary: Some(summary(&run, &refs)),
                            },
                            Err(e) => pb::RunSweepResponse {
                                index: i as u32,
                                value: v,
                                error: e.message().to_string(),
                                ..Default::default()
                            },
                        }
                    }
                };
                let _ = tx.send(Ok(out)).await;
            });
        }
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }
}
