//! Server-side sessions: a bounded map of vehicles, each behind its own lock, reaped when idle.

use super::convert::invalid;
use super::runtime::Tenant;
use hawkmoth::analysis::trim::Trim;
use hawkmoth::model::params::Params;
use hawkmoth::model::phase::PhaseCache;
use hawkmoth::model::wind::Air;
use hawkmoth::{
    integrate::stepper::{AnyStepper, Grid},
    model::periodic::Periodic,
};
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use tonic::Status;

/// One vehicle, of whichever model: its state and inputs are the model's declared ones.
pub struct Session {
    /// Identifier.
    pub id: String,
    /// The tenant that created it: the only one that sees it.
    pub owner: Tenant,
    /// Parameters it was created with.
    pub params: Params,
    /// The time-periodic plant.
    pub plant: Arc<dyn Periodic>,
    /// Its hover trim (body state and stroke controls; Model 3's is Model 2's exact hover).
    pub trim: Trim,
    /// The model's inputs that hold the trim (the default of Step and Simulate).
    pub trim_inputs: Vec<f64>,
    /// RK4 steps per wing beat.
    pub steps_per_beat: u32,
    /// Steps taken; time is `steps · T / steps_per_beat`, so steps stay phase-locked to the beat.
    pub steps: u64,
    /// Current state, of the model's declared length.
    pub x: Vec<f64>,
    /// Why it diverged, if it did.
    pub diverged: Option<String>,
    /// Last request that touched it.
    pub last_used: Instant,
    /// The wing's kinematics per phase of its grid, kept between requests (core's `phase`).
    pub cache: PhaseCache,
    /// Gusts it meets as its time runs (`CreateSessionRequest.wind`).
    pub gusts: Option<Arc<hawkmoth::model::wind::Wind>>,
}

impl Session {
    /// The session's time grid.
    pub fn grid(&self) -> Grid {
        Grid::new(self.plant.period(), self.steps_per_beat as usize)
    }

    /// Step length (s).
    pub fn h(&self) -> f64 {
        self.grid().h()
    }

    /// Current time (s), as every stepper reads it ([`Grid::time`]: 3 beats at 30 Hz read 0.1 s).
    pub fn time(&self) -> f64 {
        self.grid().time(self.steps)
    }

    /// The body state `[u, w, θ, q]` (the first four of every model's state).
    pub fn body(&self) -> [f64; 4] {
        [self.x[0], self.x[1], self.x[2], self.x[3]]
    }

    /// Advances `n` RK4 steps with inputs `u` and the wind `air` held (checked by the caller), calling
    /// `each` after every step; stops at divergence or when `cancel` is set. Returns whether it was cancelled.
    pub fn advance(
        &mut self,
        n: u64,
        u: &[f64],
        air: Air,
        cancel: &AtomicBool,
        each: impl FnMut(&Session) -> bool,
    ) -> bool {
        let cache = std::mem::take(&mut self.cache);
        let Ok(mut stepper) = AnyStepper::with_cache(self.grid(), self.steps, self.x.clone(), cache) else {
            self.diverged = Some("the session's state has an unusable length".into());
            return false;
        };
        let cancelled = self.advance_with(&mut stepper, n, u, air, cancel, each);
        self.cache = stepper.into_cache();
        cancelled
    }

    fn advance_with(
        &mut self,
        stepper: &mut AnyStepper,
        n: u64,
        u: &[f64],
        air: Air,
        cancel: &AtomicBool,
        mut each: impl FnMut(&Session) -> bool,
    ) -> bool {
        let plant = self.plant.clone();
        for k in 0..n {
            if k % 1024 == 0 && cancel.load(Ordering::Relaxed) {
                return true;
            }
            let t = stepper.time();
            let gust = self.gusts.as_ref().map_or([0.0; 2], |w| w.at(t));
            let held = Air::new(air.horizontal + gust[0], air.vertical + gust[1]);
            match stepper.step(plant.as_ref(), u, held) {
                Ok(_) => {}
                // The caller went away or the server is stopping: the state stays at the last step.
                Err(hawkmoth::Error::Cancelled) => return true,
                Err(e) => {
                    self.diverged = Some(e.to_string());
                    return false;
                }
            }
            self.x.copy_from_slice(stepper.state());
            self.steps = stepper.k();
            if !each(self) {
                return true;
            }
        }
        false
    }
}

/// Limits of the store.
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    /// Most sessions at once.
    pub max_sessions: usize,
    /// Sessions untouched this long are dropped.
    pub idle_timeout: Duration,
    /// Most RK4 steps one request may ask for.
    pub max_steps_per_request: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Limits { max_sessions: 1024, idle_timeout: Duration::from_secs(900), max_steps_per_request: 10_000_000 }
    }
}

/// One stored session: its owner beside it, so a lookup can refuse another tenant without locking it.
type Entry = (Tenant, Arc<Mutex<Session>>);

/// The session store.
pub struct Store {
    sessions: Mutex<HashMap<String, Entry>>,
    next: AtomicU64,
    /// Keys for the ids: random per process (the standard library seeds them from the OS).
    keys: std::collections::hash_map::RandomState,
    /// Limits.
    pub limits: Limits,
}

impl Store {
    /// An empty store.
    pub fn new(limits: Limits) -> Self {
        Store {
            sessions: Mutex::new(HashMap::new()),
            next: AtomicU64::new(1),
            keys: std::collections::hash_map::RandomState::new(),
            limits,
        }
    }

    /// An unguessable id: 128 bits of keyed SipHash over a counter (the keys never leave the process).
    fn fresh_id(&self) -> String {
        use std::hash::BuildHasher;
        let n = self.next.fetch_add(1, Ordering::Relaxed);
        let (a, b) = (self.keys.hash_one((n, 0u8)), self.keys.hash_one((n, 1u8)));
        format!("s{a:016x}{b:016x}")
    }

    /// Inserts a new session of `owner` built by `make` (given its id), or `RESOURCE_EXHAUSTED` at the limit.
    pub fn insert(&self, owner: Tenant, make: impl FnOnce(String) -> Session) -> Result<Arc<Mutex<Session>>, Status> {
        let mut map = self.sessions.lock().expect("session map lock");
        if map.len() >= self.limits.max_sessions {
            return Err(Status::resource_exhausted(format!(
                "session limit reached ({} sessions); delete some or wait for idle ones to expire",
                self.limits.max_sessions
            )));
        }
        let id = self.fresh_id();
        let s = Arc::new(Mutex::new(make(id.clone())));
        map.insert(id, (owner, s.clone()));
        Ok(s)
    }

    fn not_found(id: &str) -> Status {
        Status::not_found(format!("no session `{}`", hawkmoth::echo(id)))
    }

    /// A session of `owner` by id, or `NOT_FOUND` (also for another tenant's: it does not learn it exists).
    pub fn get(&self, owner: Tenant, id: &str) -> Result<Arc<Mutex<Session>>, Status> {
        if id.is_empty() {
            return Err(invalid("session_id", "must not be empty"));
        }
        match self.sessions.lock().expect("session map lock").get(id) {
            Some((o, s)) if *o == owner => Ok(s.clone()),
            _ => Err(Self::not_found(id)),
        }
    }

    /// Removes a session of `owner`, or `NOT_FOUND`.
    pub fn remove(&self, owner: Tenant, id: &str) -> Result<(), Status> {
        let mut map = self.sessions.lock().expect("session map lock");
        match map.get(id) {
            Some((o, _)) if *o == owner => {
                map.remove(id);
                Ok(())
            }
            _ => Err(Self::not_found(id)),
        }
    }

    /// The sessions of `owner` with their ids, sorted by id.
    pub fn all(&self, owner: Tenant) -> Vec<(String, Arc<Mutex<Session>>)> {
        let map = self.sessions.lock().expect("session map lock");
        let mut v: Vec<_> =
            map.iter().filter(|(_, (o, _))| *o == owner).map(|(k, (_, s))| (k.clone(), s.clone())).collect();
        v.sort_by(|a, b| a.0.cmp(&b.0));
        v
    }

    /// Drops sessions idle for longer than the timeout; returns how many.
    pub fn reap(&self) -> usize {
        let mut map = self.sessions.lock().expect("session map lock");
        let before = map.len();
        let timeout = self.limits.idle_timeout;
        map.retain(|_, (_, s)| s.try_lock().map(|s| s.last_used.elapsed() < timeout).unwrap_or(true));
        before - map.len()
    }
}

/// Locks a session without blocking the async runtime: a session busy with a long step answers
/// `UNAVAILABLE` (retry later) instead of stalling a runtime thread.
pub fn try_lock<'a>(s: &'a Mutex<Session>, id: &str) -> Result<std::sync::MutexGuard<'a, Session>, Status> {
    s.try_lock()
        .map_err(|_| Status::unavailable(format!("session `{id}` is busy with another request; retry when it returns")))
}

/// Saved-state format: magic, version, then fixed fields, little endian.
const MAGIC: &[u8; 4] = b"HMS\0";
const VERSION: u16 = 3;
// The latest session time a saved state may carry is core's MAX_TIME, the FMUs' latest start time too.
use hawkmoth::model::limits::MAX_TIME;

/// A 64-bit FNV-1a fingerprint of the configuration (the plant with every parameter, drive and table it
/// was built from, and the grid), so state is only restored where it belongs.
pub fn fingerprint(plant: &dyn Periodic, steps_per_beat: u32) -> u64 {
    checksum(format!("{plant:?}|{steps_per_beat}").as_bytes())
}

use hawkmoth::checksum::fnv1a as checksum;

/// Serialises the dynamic state of a session: magic, version, configuration fingerprint, step counter,
/// state length and state, diverged flag, then a checksum over all of it.
pub fn encode(s: &Session) -> Vec<u8> {
    let mut v = Vec::with_capacity(64);
    v.extend_from_slice(MAGIC);
    v.extend_from_slice(&VERSION.to_le_bytes());
    v.extend_from_slice(&fingerprint(s.plant.as_ref(), s.steps_per_beat).to_le_bytes());
    v.extend_from_slice(&s.steps.to_le_bytes());
    v.push(s.x.len() as u8);
    for x in &s.x {
        v.extend_from_slice(&x.to_le_bytes());
    }
    v.push(u8::from(s.diverged.is_some()));
    let sum = checksum(&v);
    v.extend_from_slice(&sum.to_le_bytes());
    v
}

/// Restores bytes from [`encode`] into `s`, checking magic, version, fingerprint, checksum and every field;
/// on refusal the session is unchanged.
pub fn decode_into(s: &mut Session, bytes: &[u8]) -> Result<(), Status> {
    let bad = |why: &str| invalid("state", why);
    if bytes.len() < 23 || &bytes[..4] != MAGIC {
        return Err(bad("not a hawkmoth saved state"));
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != VERSION {
        return Err(bad(&format!("saved-state version {version} is not supported (this server writes {VERSION})")));
    }
    // The layout the blob declares (its state length), its checksum, then whether it fits this session.
    let saved_n = bytes[22] as usize;
    let len = 23 + 8 * saved_n + 1;
    if bytes.len() != len + 8 {
        return Err(bad("saved state is truncated or has trailing bytes"));
    }
    if u64::from_le_bytes(bytes[len..].try_into().expect("8 bytes")) != checksum(&bytes[..len]) {
        return Err(bad("saved state is corrupt or was edited (checksum mismatch)"));
    }
    let n = s.x.len();
    if saved_n != n {
        return Err(Status::failed_precondition(format!(
            "saved state has {saved_n} states, this session's model has {n}: it belongs to a session of another model"
        )));
    }
    let fp = u64::from_le_bytes(bytes[6..14].try_into().expect("8 bytes"));
    if fp != fingerprint(s.plant.as_ref(), s.steps_per_beat) {
        return Err(Status::failed_precondition(
            "saved state belongs to a session with another model, parameters or step",
        ));
    }
    let steps = u64::from_le_bytes(bytes[14..22].try_into().expect("8 bytes"));
    let x: Vec<f64> =
        bytes[23..23 + 8 * n].chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
    hawkmoth::model::dynamics::validate_state_vector(&x).map_err(|e| bad(&e.to_string()))?;
    let time = steps as f64 * s.h();
    if time > MAX_TIME {
        return Err(bad(&format!(
            "saved step counter {steps} means t = {time:e} s, beyond the {MAX_TIME:e} s a session may reach"
        )));
    }
    let flag = bytes[len - 1];
    if flag > 1 {
        return Err(bad("saved diverged flag is neither 0 nor 1"));
    }
    s.steps = steps;
    s.x = x;
    s.diverged = (flag != 0).then(|| "restored a diverged state".to_string());
    Ok(())
}
