//! A bounded fuzz harness for the service's request decoding and handling: random bytes decoded as each
//! request type (most fail to decode; those that decode carry random field values) and mutations of valid
//! requests (a byte flipped, a field overwritten with a hostile value) are sent to an in-process server on
//! loopback. No call may be answered `INTERNAL` or `UNKNOWN` (those are our bugs), every OK response must
//! be free of NaN and infinity, and the server must answer a health check at the end. Deterministic (fixed
//! seed); each call has a 1 s deadline, so heavy random requests are cut off (and stop: cancellation).

use hawkmoth_grpc::pb;

mod common;
use prost::Message;
use std::time::Duration;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
}

const SEED: u64 = 0x00c0_ffee_5eed_0001;
const CASES: usize = 40;

/// A random request of type `M`: random bytes until one decodes, or a mutation of `valid`.
fn request<M: Message + Default>(rng: &mut Rng, valid: &M) -> M {
    if rng.next() % 2 == 0 {
        let mut b = valid.encode_to_vec();
        if !b.is_empty() {
            let at = (rng.next() as usize) % b.len();
            b[at] ^= 1 << (rng.next() % 8);
        }
        if let Ok(m) = M::decode(&b[..]) {
            return m;
        }
    }
    for _ in 0..50 {
        let n = (rng.next() % 48) as usize;
        if let Ok(m) = M::decode(&rng.bytes(n)[..]) {
            return m;
        }
    }
    M::default()
}

fn verdict<T: std::fmt::Debug>(what: &str, r: Result<tonic::Response<T>, tonic::Status>) {
    match r {
        Ok(resp) => {
            let text = format!("{:?}", resp.get_ref());
            assert!(!text.contains("NaN") && !text.contains("inf"), "{what}: OK with a non-finite value: {text:.300}");
        }
        Err(s) => assert!(
            !matches!(s.code(), tonic::Code::Internal | tonic::Code::Unknown),
            "{what}: {:?} {}",
            s.code(),
            s.message()
        ),
    }
}

/// [`verdict`] on a streaming call: its opening status and every message or status after it.
async fn stream<T: std::fmt::Debug>(what: &str, r: Result<tonic::Response<tonic::Streaming<T>>, tonic::Status>) {
    let mut s = match r {
        Ok(s) => s.into_inner(),
        Err(e) => return verdict::<T>(what, Err(e)),
    };
    loop {
        match s.message().await {
            Ok(Some(msg)) => verdict(what, Ok(tonic::Response::new(msg))),
            Ok(None) => return,
            Err(e) => return verdict::<T>(what, Err(e)),
        }
    }
}

fn deadline<T>(m: T) -> tonic::Request<T> {
    let mut r = tonic::Request::new(m);
    r.set_timeout(Duration::from_secs(1));
    r
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn random_and_mutated_requests_get_precise_statuses_and_the_server_lives() {
    let server = common::start().await;
    let ch = server.channel.clone();
    let mut sim = pb::simulation_service_client::SimulationServiceClient::new(ch.clone());
    let mut ana = pb::analysis_service_client::AnalysisServiceClient::new(ch.clone());
    let mut ctl = pb::control_service_client::ControlServiceClient::new(ch.clone());
    let session = sim.create_session(pb::CreateSessionRequest::default()).await.unwrap().into_inner().session.unwrap();
    let saved =
        sim.save_state(pb::SaveStateRequest { session_id: session.id.clone() }).await.unwrap().into_inner().state;
    let mut rng = Rng(SEED);
    let p = |name: &str, value: f64| vec![pb::ParameterOverride { name: name.into(), value }];
    for case in 0..CASES {
        let m = request(
            &mut rng,
            &pb::ComputeTrimRequest { model: 2, kind: 2, parameters: p("wing_mass", 4e-5), ..Default::default() },
        );
        verdict("ComputeTrim", ana.compute_trim(deadline(m)).await);
        let m = request(&mut rng, &pb::LinearizeRequest { model: 2, order: 1, ..Default::default() });
        verdict("Linearize", ana.linearize(deadline(m)).await);
        let m = request(&mut rng, &pb::LinearizeBeatMapRequest { model: 2, ..Default::default() });
        verdict("LinearizeBeatMap", ana.linearize_beat_map(deadline(m)).await);
        let m = request(&mut rng, &pb::DesignLqrRequest { model: 1, r: vec![1.0, 2.0, 3.0], ..Default::default() });
        verdict("DesignLqr", ctl.design_lqr(deadline(m)).await);
        let m = request(&mut rng, &pb::CreateSessionRequest { model: 3, steps_per_beat: 50, ..Default::default() });
        let created = sim.create_session(deadline(m)).await;
        if let Ok(r) = &created {
            let id = r.get_ref().session.as_ref().map(|s| s.id.clone()).unwrap_or_default();
            let _ = sim.delete_session(pb::DeleteSessionRequest { session_id: id }).await;
        }
        verdict("CreateSession", created);
        let valid_step = pb::StepRequest {
            session_id: session.id.clone(),
            amount: Some(pb::step_request::Amount::WingBeats(1)),
            inputs: vec![0.0, 0.6, 0.0],
            ..Default::default()
        };
        verdict("Step", sim.step(deadline(request(&mut rng, &valid_step))).await);
        let m = request(&mut rng, &pb::RestoreStateRequest { session_id: session.id.clone(), state: saved.clone() });
        verdict("RestoreState", sim.restore_state(deadline(m)).await);
        let spec = pb::ScenarioSpec { u_ref: 0.1, duration: 0.2, ..Default::default() };
        let m = request(&mut rng, &pb::RunScenarioRequest { scenario: Some(spec.clone()) });
        stream("RunScenario", ctl.run_scenario(deadline(m)).await).await;
        let m = request(
            &mut rng,
            &pb::RunSweepRequest { scenario: Some(spec), parameter: "wing_mass".into(), values: vec![1e-5, 2e-5] },
        );
        stream("RunSweep", ctl.run_sweep(deadline(m)).await).await;
        if case % 4 == 0 {
            // A map point costs about a second: a quarter of the cases, each cut off by its deadline.
            let valid = pb::ComputeValidityMapRequest {
                wing_masses: vec![4.7e-5],
                frequencies_hz: vec![30.0],
                ..Default::default()
            };
            stream("ComputeValidityMap", ana.compute_validity_map(deadline(request(&mut rng, &valid))).await).await;
        }
        // The session may have been restored into any state or have diverged; a fresh one keeps the cases going.
        let _ =
            sim.restore_state(pb::RestoreStateRequest { session_id: session.id.clone(), state: saved.clone() }).await;
    }
    let mut health = tonic_health::pb::health_client::HealthClient::new(ch);
    let h = health.check(tonic_health::pb::HealthCheckRequest { service: String::new() }).await.unwrap().into_inner();
    assert_eq!(h.status, tonic_health::pb::health_check_response::ServingStatus::Serving as i32);
    server.stop().await;
}
