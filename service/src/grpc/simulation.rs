//! `hawkmoth.v1.SimulationService`: sessions stepping the time-periodic model.

use super::convert::{
    controls, invalid, model, model_out, params, periodic_trim, positive, state, state_out, steps_per_beat, trim_out,
};
use super::pb::{self, simulation_service_server::SimulationService};
use super::server::{blocking, CancelOnDrop};
use super::sessions::{decode_into, encode, try_lock, Session, Store};
use hawkmoth::averaging::Averaged;
use hawkmoth::dynamics::Plant;
use hawkmoth::trim::trim;
use std::pin::Pin;
use std::sync::Arc;
use std::time::Instant;
use tokio_stream::wrappers::ReceiverStream;
use tokio_stream::Stream;
use tonic::{Request, Response, Status};

/// Samples per streamed message: 4096 × ~50 bytes ≈ 200 KiB, far below the 4 MiB message limit.
pub const CHUNK: usize = 4096;

/// The service.
pub struct Simulation {
    /// Sessions.
    pub store: Arc<Store>,
}

fn status_of(s: &Session) -> i32 {
    if s.diverged.is_some() {
        pb::SessionStatus::Diverged as i32
    } else {
        pb::SessionStatus::Active as i32
    }
}

/// A session as a message.
pub fn session_out(s: &Session) -> pb::Session {
    pb::Session {
        id: s.id.clone(),
        model: model_out(s.plant.model()),
        time: s.time(),
        state: Some(state_out(&s.x)),
        trim: Some(trim_out(&s.trim)),
        status: status_of(s),
        steps_per_beat: s.steps_per_beat,
        steps: s.steps,
        diverged_reason: s.diverged.clone().unwrap_or_default(),
    }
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
        let r = req.into_inner();
        let m = model(r.model)?;
        let p = params(&r.parameters)?;
        let spb = steps_per_beat(r.steps_per_beat)? as u32;
        let x0 = r.initial_state.as_ref().map(state).transpose()?;
        let exact = periodic_trim(r.trim, true)?;
        let (plant, t, start) = blocking(move || {
            let plant = Plant::new(p, m)?;
            if exact {
                let h = hawkmoth::beatmap::hover(&plant, spb as usize)?;
                Ok((plant, hawkmoth::flight::hover_trim(&h), h.map.start))
            } else {
                let t = trim(&Averaged::first(plant.clone()), 0.0)?;
                Ok((plant, t, t.state))
            }
        })
        .await?;
        let store = self.store.clone();
        let s = store.insert(|id| Session {
            id,
            params: p,
            plant,
            trim: t,
            steps_per_beat: spb,
            steps: 0,
            x: x0.unwrap_or(start),
            diverged: None,
            last_used: Instant::now(),
        })?;
        let out = session_out(&s.lock().expect("session lock"));
        Ok(Response::new(pb::CreateSessionResponse { session: Some(out) }))
    }

    async fn get_session(
        &self,
        req: Request<pb::GetSessionRequest>,
    ) -> Result<Response<pb::GetSessionResponse>, Status> {
        let id = req.into_inner().session_id;
        let s = self.store.get(&id)?;
        let guard = try_lock(&s, &id)?;
        let out = session_out(&guard);
        Ok(Response::new(pb::GetSessionResponse { session: Some(out) }))
    }

    async fn list_sessions(
        &self,
        _: Request<pb::ListSessionsRequest>,
    ) -> Result<Response<pb::ListSessionsResponse>, Status> {
        // A session busy with a step is listed by id only.
        let sessions = self
            .store
            .all()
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
        self.store.remove(&req.into_inner().session_id)?;
        Ok(Response::new(pb::DeleteSessionResponse {}))
    }

    async fn step(&self, req: Request<pb::StepRequest>) -> Result<Response<pb::StepResponse>, Status> {
        let r = req.into_inner();
        let sess = self.store.get(&r.session_id)?;
        let c = r.controls.as_ref().map(controls).transpose()?;
        let store = self.store.clone();
        let cancel = CancelOnDrop::new();
        let flag = cancel.flag();
        let out = blocking(move || {
            let mut s = sess.lock().expect("session lock");
            s.last_used = Instant::now();
            if let Some(why) = &s.diverged {
                return Ok(Err(Status::failed_precondition(format!("session {} has diverged: {why}", s.id))));
            }
            let n = match r.amount {
                Some(pb::step_request::Amount::Duration(d)) => steps_for(&store, &s, d, "duration"),
                Some(pb::step_request::Amount::WingBeats(b)) if b > 0 => {
                    let n = b as u64 * s.steps_per_beat as u64;
                    if n > store.limits.max_steps_per_request {
                        Err(Status::resource_exhausted(format!(
                            "wing_beats: {b} beats exceed the per-request step limit"
                        )))
                    } else {
                        Ok(n)
                    }
                }
                _ => Err(invalid("amount", "give a positive duration or wing_beats")),
            };
            let n = match n {
                Ok(n) => n,
                Err(e) => return Ok(Err(e)),
            };
            let c = c.unwrap_or(s.trim.controls);
            if s.advance(n, &c, &flag, |_| true) {
                return Ok(Err(Status::cancelled("step cancelled")));
            }
            Ok(Ok(pb::StepResponse {
                time: s.time(),
                state: Some(state_out(&s.x)),
                status: status_of(&s),
                diverged_reason: s.diverged.clone().unwrap_or_default(),
            }))
        })
        .await??;
        drop(cancel);
        Ok(Response::new(out))
    }

    type SimulateStream = SimStream;

    async fn simulate(&self, req: Request<pb::SimulateRequest>) -> Result<Response<Self::SimulateStream>, Status> {
        let r = req.into_inner();
        let sess = self.store.get(&r.session_id)?;
        let c = r.controls.as_ref().map(controls).transpose()?;
        let decimate = r.decimate.max(1) as u64;
        let n = {
            let s = try_lock(&sess, &r.session_id)?;
            if let Some(why) = &s.diverged {
                return Err(Status::failed_precondition(format!("session {} has diverged: {why}", s.id)));
            }
            steps_for(&self.store, &s, r.horizon, "horizon")?
        };
        let (tx, rx) = tokio::sync::mpsc::channel::<Result<pb::SimulateResponse, Status>>(4);
        // Through the same bounded pool as every other heavy call: the stream's work holds a slot.
        let permit = super::server::job_permit().await?;
        tokio::task::spawn_blocking(move || {
            let _permit = permit;
            let mut s = sess.lock().expect("session lock");
            s.last_used = Instant::now();
            let c = c.unwrap_or(s.trim.controls);
            let never = std::sync::atomic::AtomicBool::new(false);
            let mut chunk = Vec::with_capacity(CHUNK);
            let mut k = 0u64;
            let mut gone = false;
            s.advance(n, &c, &never, |s| {
                k += 1;
                if k % decimate == 0 {
                    chunk.push(pb::Sample { time: s.time(), state: Some(state_out(&s.x)) });
                    if chunk.len() == CHUNK {
                        let msg = pb::SimulateResponse { samples: std::mem::take(&mut chunk), ..Default::default() };
                        if tx.blocking_send(Ok(msg)).is_err() {
                            gone = true; // the client went away: stop working
                            return false;
                        }
                    }
                }
                true
            });
            if !gone {
                let last = pb::SimulateResponse {
                    samples: chunk,
                    done: true,
                    status: status_of(&s),
                    diverged_reason: s.diverged.clone().unwrap_or_default(),
                };
                let _ = tx.blocking_send(Ok(last));
            }
        });
        Ok(Response::new(Box::pin(ReceiverStream::new(rx))))
    }

    async fn save_state(&self, req: Request<pb::SaveStateRequest>) -> Result<Response<pb::SaveStateResponse>, Status> {
        let id = req.into_inner().session_id;
        let s = self.store.get(&id)?;
        let guard = try_lock(&s, &id)?;
        let bytes = encode(&guard);
        Ok(Response::new(pb::SaveStateResponse { state: bytes }))
    }

    async fn restore_state(
        &self,
        req: Request<pb::RestoreStateRequest>,
    ) -> Result<Response<pb::RestoreStateResponse>, Status> {
        let r = req.into_inner();
        let sess = self.store.get(&r.session_id)?;
        let mut s = try_lock(&sess, &r.session_id)?;
        decode_into(&mut s, &r.state)?;
        s.last_used = Instant::now();
        Ok(Response::new(pb::RestoreStateResponse { session: Some(session_out(&s)) }))
    }
}
