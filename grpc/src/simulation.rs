//! `hawkmoth.v1.SimulationService`: sessions stepping the time-periodic model.

use super::convert::{
    air, controls, invalid, model3_settings, model_or_m3, params, periodic_trim, positive, state, state_out, status,
    steps_per_beat, trim_out,
};
use super::pb::{self, simulation_service_server::SimulationService};
use super::runtime::{tenant, CancelOnDrop, Pool, Runtime};
use super::sessions::{decode_into, encode, try_lock, Session, Store};
use hawkmoth::model::dynamics::Model;
use hawkmoth::model::model3::Actuator;
use hawkmoth::model::periodic::Periodic;
use hawkmoth::vehicle::factory::Built;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Instant;
use tokio_stream::wrappers::ReceiverStream;
use tokio_stream::Stream;
use tonic::{Request, Response, Status};

/// Samples per streamed message: 4096 × ~50 bytes ≈ 200 KiB, far below the 4 MiB message limit.
pub const CHUNK: usize = 4096;

/// Samples per streamed message in the packed layout: 16384 × 8 bytes × (1 + the state's width, at most
/// 12) ≈ 1.7 MiB at most, below the 4 MiB message limit; fewer, larger messages cost less per sample.
pub const PACKED_CHUNK: usize = 16384;

/// The samples of a Simulate stream gathered into its next message, in the layout asked for.
enum Chunk {
    Messages(Vec<pb::Sample>),
    Packed(pb::PackedSamples),
}

impl Chunk {
    /// An empty chunk in `layout` for a state of `width` components.
    fn new(layout: pb::SampleLayout, width: usize) -> Chunk {
        match layout {
            pb::SampleLayout::Packed => Chunk::Packed(pb::PackedSamples {
                time: Vec::with_capacity(PACKED_CHUNK),
                width: width as u32,
                values: Vec::with_capacity(PACKED_CHUNK * width),
            }),
            pb::SampleLayout::Unspecified | pb::SampleLayout::Messages => Chunk::Messages(Vec::with_capacity(CHUNK)),
        }
    }

    /// Adds the session's current sample; whether the chunk is now full.
    fn push(&mut self, s: &Session) -> bool {
        match self {
            Chunk::Messages(v) => {
                v.push(pb::Sample { time: s.time(), state: Some(state_out(&s.body())), state_vector: s.x.clone() });
                v.len() == CHUNK
            }
            Chunk::Packed(p) => {
                p.time.push(s.time());
                p.values.extend_from_slice(&s.x);
                p.time.len() == PACKED_CHUNK
            }
        }
    }

    /// The message of the samples so far, leaving the chunk empty.
    fn take(&mut self) -> pb::SimulateResponse {
        match self {
            Chunk::Messages(v) => pb::SimulateResponse { samples: std::mem::take(v), ..Default::default() },
            Chunk::Packed(p) => {
                let packed = pb::PackedSamples {
                    time: std::mem::replace(&mut p.time, Vec::with_capacity(PACKED_CHUNK)),
                    width: p.width,
                    values: std::mem::replace(&mut p.values, Vec::with_capacity(PACKED_CHUNK * p.width as usize)),
                };
                pb::SimulateResponse { packed: Some(packed), ..Default::default() }
            }
        }
    }
}

/// The service.
pub struct Simulation {
    /// Sessions.
    pub store: Arc<Store>,
    /// The server's pools and shutdown.
    pub rt: Runtime,
}

fn status_of(s: &Session) -> i32 {
    if s.diverged.is_some() {
        pb::SessionStatus::Diverged as i32
    } else {
        pb::SessionStatus::Active as i32
    }
}

/// The model enum of a plant, by the name it declares.
fn model_out(p: &dyn Periodic) -> i32 {
    match p.name() {
        "m1" => pb::Model::M1 as i32,
        "m2" => pb::Model::M2 as i32,
        "m3" => pb::Model::M3 as i32,
        _ => pb::Model::Unspecified as i32,
    }
}

/// A session as a message.
pub fn session_out(s: &Session) -> pb::Session {
    let names = |v: &[hawkmoth::model::periodic::Signal], unit: bool| -> Vec<String> {
        v.iter().map(|x| if unit { x.unit } else { x.name }.to_string()).collect()
    };
    pb::Session {
        id: s.id.clone(),
        model: model_out(s.plant.as_ref()),
        time: s.time(),
        state: Some(state_out(&s.body())),
        trim: Some(trim_out(&s.trim)),
        status: status_of(s),
        steps_per_beat: s.steps_per_beat,
        steps: s.steps,
        diverged_reason: s.diverged.clone().unwrap_or_default(),
        state_vector: s.x.clone(),
        state_names: names(s.plant.states(), false),
        state_units: names(s.plant.states(), true),
        input_names: names(s.plant.inputs(), false),
        input_units: names(s.plant.inputs(), true),
        trim_inputs: s.trim_inputs.clone(),
    }
}

/// A session's gusts (`CreateSessionRequest.wind`): gusts only, since a session has no end to generate
/// turbulence for.
fn session_gusts(w: Option<&pb::Wind>) -> Result<Option<Arc<hawkmoth::model::wind::Wind>>, Status> {
    if w.is_some_and(|w| w.turbulence.is_some()) {
        return Err(invalid(
            "wind.turbulence",
            "a session has no end to generate turbulence for: give the wind at each step (StepRequest.wind), or fly a scenario (ScenarioSpec.wind)",
        ));
    }
    super::convert::wind(w, 0.0)
}

/// The inputs of a Step or Simulate: `controls` (Models 1 and 2), `inputs` (any model, checked by it), or
/// the session's trim inputs.
fn inputs_for(s: &Session, controls: Option<[f64; 3]>, inputs: &[f64]) -> Result<Vec<f64>, Status> {
    match (controls, inputs.is_empty()) {
        (Some(_), false) => Err(invalid("inputs", "give `controls` or `inputs`, not both")),
        // `controls` are the stroke controls: only for a model whose inputs they are.
        (Some(_), true) if s.plant.inputs() != hawkmoth::model::dynamics::STROKE_SIGNALS => Err(invalid(
            "controls",
            "this model's inputs are not the stroke controls (Session.input_names): give them as `inputs`",
        )),
        (Some(c), true) => Ok(c.to_vec()),
        (None, false) => {
            s.plant.check_inputs(inputs).map_err(status)?;
            Ok(inputs.to_vec())
        }
        (None, true) => Ok(s.trim_inputs.clone()),
    }
}

/// Builds a session's plant through core's factory: Models 1–2 at the exact or averaged hover, Model 3
/// (`drive` given) driven by its hinge torque about Model 2's exact hover.
fn build(
    params: hawkmoth::model::params::Params,
    model: Model,
    drive: Option<Actuator>,
    exact: bool,
    steps_per_beat: usize,
) -> hawkmoth::Result<Built> {
    use hawkmoth::vehicle::factory::{Flap, PlantSpec, Start};
    hawkmoth::vehicle::factory::build(&PlantSpec {
        params,
        model,
        model3: drive.map(|a| (a, Flap::Torque)),
        start: if exact { Start::Exact } else { Start::Averaged },
        speed: 0.0,
        steps_per_beat,
    })
}

/// Most RK4 steps a `Step` runs on the request's task instead of the blocking pool (at most about 0.1 ms
/// of Model 3).
const INLINE_STEPS: u64 = 64;

/// The RK4 steps a `Step` request asks of session `s`.
fn planned_steps(store: &Store, s: &Session, r: &pb::StepRequest) -> Result<u64, Status> {
    match r.amount {
        Some(pb::step_request::Amount::Duration(d)) => steps_for(store, s, d, "duration"),
        Some(pb::step_request::Amount::WingBeats(b)) if b > 0 => beat_steps(store, s, b),
        _ => Err(invalid("amount", "give a positive duration or wing_beats")),
    }
}

/// The RK4 steps of `beats` whole wing beats of session `s`, within the per-request limit.
fn beat_steps(store: &Store, s: &Session, beats: u32) -> Result<u64, Status> {
    let n = beats as u64 * s.steps_per_beat as u64;
    if n > store.limits.max_steps_per_request {
        Err(Status::resource_exhausted(format!("wing_beats: {beats} beats exceed the per-request step limit")))
    } else {
        Ok(n)
    }
}

/// A `Step` on the locked session `s`; `planned` is its step count when the caller has worked it out.
fn step_locked(
    store: &Store,
    s: &mut Session,
    r: &pb::StepRequest,
    planned: Option<u64>,
    c: Option<[f64; 3]>,
    cancel: &std::sync::atomic::AtomicBool,
) -> Result<pb::StepResponse, Status> {
    s.last_used = Instant::now();
    if let Some(why) = &s.diverged {
        return Err(Status::failed_precondition(format!("session {} has diverged: {why}", s.id)));
    }
    let n = match planned {
        Some(n) => n,
        None => planned_steps(store, s, r)?,
    };
    let u = inputs_for(s, c, &r.inputs)?;
    let wind = air(r.wind.as_ref())?;
    if s.advance(n, &u, wind, cancel, |_| true) {
        return Err(Status::cancelled("step cancelled"));
    }
    Ok(pb::StepResponse {
        time: s.time(),
        state: Some(state_out(&s.body())),
        status: status_of(s),
        diverged_reason: s.diverged.clone().unwrap_or_default(),
        state_vector: s.x.clone(),
    })
}

fn steps_for(store: &Store, s: &Session, seconds: f64, field: &str) -> Result<u64, Status> {
    let n = (positive(field, seconds)? / s.h()).round();
    if n < 1.0 {
        return Err(invalid(field, format!("{seconds} s is shorter than one integration step ({:.3e} s)", s.h())));
    }
    if n > store.limits.max_steps_per_request as f64 {
        return Err(Status::resource_exhausted(format!(
            "{field}: {seconds} s needs {n:.0} steps, more than the {} allowed per request",
            store.limits.max_steps_per_request
        )));
    }
    Ok(n as u64)
}

type SimStream = Pin<Box<dyn Stream<Item = Result<pb::SimulateResponse, Status>> + Send>>;

#[tonic::async_trait]
impl SimulationService for Simulation {
    async fn create_session(
        &self,
        req: Request<pb::CreateSessionRequest>,
    ) -> Result<Response<pb::CreateSessionResponse>, Status> {
        let owner = tenant(&req);
        let r = req.into_inner();
        let (m, is_m3) = model_or_m3(r.model)?;
        let p = params(&r.parameters)?;
        let spb = steps_per_beat(r.steps_per_beat)? as u32;
        let body0 = r.initial_state.as_ref().map(state).transpose()?;
        let exact = periodic_trim(r.trim, true)?;
        if is_m3 && !exact {
            return Err(invalid("trim", "MODEL_M3 starts on Model 2's exact hover orbit only (TRIM_KIND_PERIODIC)"));
        }
        let settings = [
            ("drive_rotor_ratio", r.drive_rotor_ratio, Actuator::DEFAULT_ROTOR_RATIO),
            ("drive_quality", r.drive_quality, Actuator::DEFAULT_QUALITY),
        ];
        let drive = match model3_settings(is_m3, settings)? {
            Some([ratio, quality]) => Some(Actuator::resonant(&p, ratio, quality).map_err(status)?),
            None => None,
        };
        let Built { plant, operating_point: t, start, hold: trim_inputs, .. } = self
            .rt
            .orbit_analysis(owner, if exact { spb as usize } else { 0 }, move || {
                build(p, m, drive, exact, spb as usize)
            })
            .await?;
        let x0 = if r.initial_state_vector.is_empty() {
            let mut x = start;
            if let Some(b) = body0 {
                x[..4].copy_from_slice(&b);
            }
            x
        } else {
            let v = r.initial_state_vector;
            if v.len() != plant.states().len() {
                return Err(invalid(
                    "initial_state_vector",
                    format!("this model has {} states, got {}", plant.states().len(), v.len()),
                ));
            }
            hawkmoth::model::dynamics::validate_state_vector(&v).map_err(status)?;
            v
        };
        let gusts = session_gusts(r.wind.as_ref())?;
        let store = self.store.clone();
        let s = store.insert(owner, |id| Session {
            id,
            owner,
            params: p,
            plant,
            trim: t,
            trim_inputs,
            steps_per_beat: spb,
            steps: 0,
            x: x0,
            diverged: None,
            last_used: Instant::now(),
            cache: Default::default(),
            gusts,
        })?;
        let out = session_out(&s.lock().expect("session lock"));
        Ok(Response::new(pb::CreateSessionResponse { session: Some(out) }))
    }

    async fn get_session(
        &self,
        req: Request<pb::GetSessionRequest>,
    ) -> Result<Response<pb::GetSessionResponse>, Status> {
        let owner = tenant(&req);
        let id = req.into_inner().session_id;
        let s = self.store.get(owner, &id)?;
        let guard = try_lock(&s, &id)?;
        let out = session_out(&guard);
        Ok(Response::new(pb::GetSessionResponse { session: Some(out) }))
    }

    async fn list_sessions(
        &self,
        req: Request<pb::ListSessionsRequest>,
    ) -> Result<Response<pb::ListSessionsResponse>, Status> {
        // A session busy with a step is listed by id only.
        let sessions = self
            .store
            .all(tenant(&req))
            .iter()
            .map(|(id, s)| {
                s.try_lock()
                    .map(|s| session_out(&s))
                    .unwrap_or_else(|_| pb::Session { id: id.clone(), ..Default::default() })
            })
            .collect();
        Ok(Response::new(pb::ListSessionsResponse { sessions }))
    }

    async fn delete_session(
        &self,
        req: Request<pb::DeleteSessionRequest>,
    ) -> Result<Response<pb::DeleteSessionResponse>, Status> {
        let owner = tenant(&req);
        self.store.remove(owner, &req.into_inner().session_id)?;
        Ok(Response::new(pb::DeleteSessionResponse {}))
    }

    async fn step(&self, req: Request<pb::StepRequest>) -> Result<Response<pb::StepResponse>, Status> {
        let owner = tenant(&req);
        let r = req.into_inner();
        let sess = self.store.get(owner, &r.session_id)?;
        let c = r.controls.as_ref().map(controls).transpose()?;
        let store = self.store.clone();
        let cancel = CancelOnDrop::new();
        let flag = cancel.flag();
        // A short step on a free session runs on the request's own task: handing a few RK4 steps (a
        // microsecond each) to the blocking pool and back costs more than the work. A longer one, or one
        // whose session is busy, goes through the bounded pool.
        let inline = match sess.try_lock() {
            Ok(mut s) => match planned_steps(&store, &s, &r) {
                Ok(n) if n <= INLINE_STEPS => Some(step_locked(&store, &mut s, &r, Some(n), c, &flag)),
                _ => None,
            },
            Err(_) => None,
        };
        let out = match inline {
            Some(out) => out?,
            None => {
                self.rt
                    .blocking(move || {
                        let mut s = sess.lock().expect("session lock");
                        Ok(step_locked(&store, &mut s, &r, None, c, &flag))
                    })
                    .await??
            }
        };
        drop(cancel);
        Ok(Response::new(out))
    }

    type SimulateStream = SimStream;

    async fn simulate(&self, req: Request<pb::SimulateRequest>) -> Result<Response<Self::SimulateStream>, Status> {
        let owner = tenant(&req);
        let r = req.into_inner();
        let sess = self.store.get(owner, &r.session_id)?;
        let c = r.controls.as_ref().map(controls).transpose()?;
        let decimate = r.decimate.max(1) as u64;
        let layout = pb::SampleLayout::try_from(r.layout).map_err(|_| invalid("layout", "unknown sample layout"))?;
        let (n, u) = {
            let s = try_lock(&sess, &r.session_id)?;
            if let Some(why) = &s.diverged {
                return Err(Status::failed_precondition(format!("session {} has diverged: {why}", s.id)));
            }
            let n = match (r.wing_beats, r.horizon) {
                (0, horizon) => steps_for(&self.store, &s, horizon, "horizon")?,
                (beats, 0.0) => beat_steps(&self.store, &s, beats)?,
                _ => return Err(invalid("wing_beats", "give horizon or wing_beats, not both")),
            };
            (n, inputs_for(&s, c, &r.inputs)?)
        };
        let wind = air(r.wind.as_ref())?;
        let (tx, rx) = tokio::sync::mpsc::channel::<Result<pb::SimulateResponse, Status>>(4);
        // Through the same bounded pool as every other heavy call: the stream's work holds a slot.
        let permit = self.rt.permit(Pool::Simulation).await?;
        let rt = self.rt.clone();
        tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let mut s = sess.lock().expect("session lock");
            s.last_used = Instant::now();
            let never = std::sync::atomic::AtomicBool::new(false);
            let stopped = |tx: &tokio::sync::mpsc::Sender<_>| tx.is_closed() || rt.shutting_down();
            let mut chunk = Chunk::new(layout, s.x.len());
            let mut k = 0u64;
            let mut gone = false;
            s.advance(n, &u, wind, &never, |s| {
                k += 1;
                // The client went away (or the server is stopping): stop within 1024 steps, whatever the decimation.
                if k % 1024 == 0 && stopped(&tx) {
                    gone = true;
                    return false;
                }
                if k % decimate == 0 && chunk.push(s) && tx.blocking_send(Ok(chunk.take())).is_err() {
                    gone = true; // the client went away: stop working
                    return false;
                }
                true
            });
            if !gone {
                let last = pb::SimulateResponse {
                    done: true,
                    status: status_of(&s),
                    diverged_reason: s.diverged.clone().unwrap_or_default(),
                    ..chunk.take()
                };
                let _ = tx.blocking_send(Ok(last));
            }
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }

    async fn save_state(&self, req: Request<pb::SaveStateRequest>) -> Result<Response<pb::SaveStateResponse>, Status> {
        let owner = tenant(&req);
        let id = req.into_inner().session_id;
        let s = self.store.get(owner, &id)?;
        let guard = try_lock(&s, &id)?;
        let bytes = encode(&guard);
        Ok(Response::new(pb::SaveStateResponse { state: bytes }))
    }

    async fn restore_state(
        &self,
        req: Request<pb::RestoreStateRequest>,
    ) -> Result<Response<pb::RestoreStateResponse>, Status> {
        let owner = tenant(&req);
        let r = req.into_inner();
        let sess = self.store.get(owner, &r.session_id)?;
        let mut s = try_lock(&sess, &r.session_id)?;
        decode_into(&mut s, &r.state)?;
        s.last_used = Instant::now();
        Ok(Response::new(pb::RestoreStateResponse { session: Some(session_out(&s)) }))
    }
}
