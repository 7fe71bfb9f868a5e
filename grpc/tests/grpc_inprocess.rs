//! The gRPC server started in-process on a free loopback port, driven by a tonic client: the same numbers
//! as core, precise status codes, the Model 2 scenario, health; then a clean shutdown.

use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth_grpc::pb;

mod common;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_server_in_process_answers_like_core() {
    let server = common::start().await;
    let ch = server.channel.clone();

    // The exact hover of Model 2, bit for bit what core computes.
    let mut ana = pb::analysis_service_client::AnalysisServiceClient::new(ch.clone());
    let req = pb::ComputeTrimRequest {
        model: pb::Model::M2 as i32,
        kind: pb::TrimKind::Periodic as i32,
        ..Default::default()
    };
    let got = ana.compute_trim(req.clone()).await.unwrap().into_inner();
    let core = hawkmoth::analysis::beatmap::hover(&Plant::new(Params::default(), Model::M2).unwrap(), 100).unwrap();
    assert_eq!(got.trim.unwrap().controls.unwrap().alpha_m, core.controls[1]);
    assert_eq!(got.orbit_start.unwrap().q, core.map.start[3]);

    // No hover orbit: INVALID_ARGUMENT naming the control; a bad feedback enum: INVALID_ARGUMENT too.
    let heavy = pb::ComputeTrimRequest {
        parameters: vec![pb::ParameterOverride { name: "wing_mass".into(), value: 7e-5 }],
        ..req
    };
    let e = ana.compute_trim(heavy).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument, "{e:?}");
    assert!(e.message().contains("alpha_m"), "{}", e.message());
    let mut ctl = pb::control_service_client::ControlServiceClient::new(ch.clone());
    let bad = pb::ScenarioSpec { model: pb::Model::M2 as i32, feedback: 99, ..Default::default() };
    let e = ctl.run_scenario(pb::RunScenarioRequest { scenario: Some(bad) }).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);

    // The default scenario flies Model 2 (exact hover, beat-map servo) and follows a horizontal step.
    let spec = pb::ScenarioSpec { model: pb::Model::M2 as i32, w_ref: 0.3, ..Default::default() };
    let mut stream = ctl.run_scenario(pb::RunScenarioRequest { scenario: Some(spec) }).await.unwrap().into_inner();
    let mut summary = None;
    while let Some(m) = stream.message().await.unwrap() {
        summary = m.summary.or(summary);
    }
    let summary = summary.unwrap();
    assert!(summary.followed == Some(true) && !summary.diverged, "{summary:?}");
    let mean = summary.final_mean_deviation.expect("a 5 s run has a last-second mean");
    assert!((mean.w - 0.3).abs() < 0.03 && mean.u.abs() < 0.01, "{mean:?}");

    // Health, then a clean stop.
    let mut health = tonic_health::pb::health_client::HealthClient::new(ch);
    let h = health.check(tonic_health::pb::HealthCheckRequest { service: String::new() }).await.unwrap();
    assert_eq!(h.into_inner().status, tonic_health::pb::health_check_response::ServingStatus::Serving as i32);
    tokio::time::timeout(std::time::Duration::from_secs(10), server.stop()).await.unwrap();
}

/// A unary call still computing at the client's deadline is answered DEADLINE_EXCEEDED, every time (tonic's
/// own timer would say CANCELLED), and its work stops.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_passed_deadline_is_deadline_exceeded() {
    let server = common::start().await;
    let mut sim = pb::simulation_service_client::SimulationServiceClient::new(server.channel.clone());
    let mut answered = 0;
    for _ in 0..5 {
        let s = sim.create_session(pb::CreateSessionRequest::default()).await.unwrap().into_inner().session.unwrap();
        // 9e6 RK4 steps: seconds of work.
        let long = pb::StepRequest {
            session_id: s.id.clone(),
            amount: Some(pb::step_request::Amount::Duration(3000.0)),
            ..Default::default()
        };
        let mut req = tonic::Request::new(long);
        req.set_timeout(std::time::Duration::from_millis(200));
        let t0 = std::time::Instant::now();
        let e = sim.step(req).await.unwrap_err();
        // tonic's channel reads grpc-timeout too, and when its own timer fires before the server's answer
        // arrives it reports CANCELLED "Timeout expired" locally, with a transport error as the source.
        // What the server itself answers must be DEADLINE_EXCEEDED.
        let local = e.code() == tonic::Code::Cancelled && std::error::Error::source(&e).is_some();
        if !local {
            assert_eq!(e.code(), tonic::Code::DeadlineExceeded, "{e:?}");
            answered += 1;
        }
        assert!(t0.elapsed() < std::time::Duration::from_secs(1), "{:?}", t0.elapsed());
        // The work stops: the session is stepped part of the way, then left alone.
        let steps = loop {
            match sim.get_session(pb::GetSessionRequest { session_id: s.id.clone() }).await {
                Ok(r) => break r.into_inner().session.unwrap().steps,
                Err(busy) => {
                    assert_eq!(busy.code(), tonic::Code::Unavailable, "{busy:?}");
                    assert!(t0.elapsed() < std::time::Duration::from_secs(3), "the step kept running");
                    tokio::time::sleep(std::time::Duration::from_millis(10)).await;
                }
            }
        };
        assert!(steps > 0 && steps < 9_000_000, "{steps}");
        sim.delete_session(pb::DeleteSessionRequest { session_id: s.id }).await.unwrap();
    }
    assert!(answered > 0, "the client's own timer beat the server's answer every time");
    tokio::time::timeout(std::time::Duration::from_secs(10), server.stop()).await.unwrap();
}

/// Each server owns its pools and its shutdown: a server started after another shut down in the same
/// process answers every call (with process-wide pools it refused them all as "shutting down").
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_second_server_works_after_the_first_shut_down() {
    let trim = pb::ComputeTrimRequest { model: pb::Model::M1 as i32, ..Default::default() };
    let first = common::start().await;
    let mut ana = pb::analysis_service_client::AnalysisServiceClient::new(first.channel.clone());
    let a = ana.compute_trim(trim.clone()).await.unwrap().into_inner();
    tokio::time::timeout(std::time::Duration::from_secs(10), first.stop()).await.unwrap();

    let second = common::start().await;
    let mut ana = pb::analysis_service_client::AnalysisServiceClient::new(second.channel.clone());
    let b = ana.compute_trim(trim).await.expect("the second server answers").into_inner();
    assert_eq!(a, b);
    let mut sim = pb::simulation_service_client::SimulationServiceClient::new(second.channel.clone());
    let s = sim.create_session(pb::CreateSessionRequest::default()).await.expect("a session").into_inner();
    let step = pb::StepRequest {
        session_id: s.session.expect("the session").id,
        amount: Some(pb::step_request::Amount::WingBeats(300)),
        ..Default::default()
    };
    sim.step(step).await.expect("a step in the second server's pool");
    tokio::time::timeout(std::time::Duration::from_secs(10), second.stop()).await.unwrap();
}

/// `Simulate` in the packed layout sends the same samples as in messages, to the bit, for a Model 1 session
/// and for a Model 3 one (whose state is longer: the flap's angle and rate); an unknown layout is
/// INVALID_ARGUMENT.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn packed_samples_are_the_messages_numbers() {
    let server = common::start().await;
    let mut sim = pb::simulation_service_client::SimulationServiceClient::new(server.channel.clone());
    for create in [
        pb::CreateSessionRequest::default(),
        pb::CreateSessionRequest { model: pb::Model::M3 as i32, ..Default::default() },
    ] {
        let mut runs = Vec::new();
        for layout in [pb::SampleLayout::Unspecified, pb::SampleLayout::Packed] {
            let s = sim.create_session(create.clone()).await.unwrap().into_inner().session.unwrap();
            let req = pb::SimulateRequest {
                session_id: s.id.clone(),
                horizon: 0.7,
                decimate: 3,
                layout: layout as i32,
                ..Default::default()
            };
            let (mut time, mut values, mut width) = (Vec::new(), Vec::new(), s.state_names.len());
            let mut stream = sim.simulate(req).await.unwrap().into_inner();
            let mut done = false;
            while let Some(m) = stream.message().await.unwrap() {
                assert!(!done, "nothing after the last chunk");
                done = m.done;
                for x in &m.samples {
                    time.push(x.time);
                    values.extend_from_slice(&x.state_vector);
                }
                if let Some(p) = m.packed {
                    assert!(m.samples.is_empty());
                    width = p.width as usize;
                    assert_eq!(p.values.len(), p.time.len() * width);
                    time.extend(p.time);
                    values.extend(p.values);
                }
            }
            assert!(done && width == s.state_names.len() && time.len() > 100, "{width} {}", time.len());
            assert!(create.model != pb::Model::M3 as i32 || width > 4, "{width}");
            runs.push((time, values));
            sim.delete_session(pb::DeleteSessionRequest { session_id: s.id }).await.unwrap();
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&runs[0].0), bits(&runs[1].0));
        assert_eq!(bits(&runs[0].1), bits(&runs[1].1));
    }
    let s = sim.create_session(pb::CreateSessionRequest::default()).await.unwrap().into_inner().session.unwrap();
    let bad = pb::SimulateRequest { session_id: s.id, horizon: 0.1, layout: 7, ..Default::default() };
    let e = sim.simulate(bad).await.unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument, "{e:?}");
    assert!(e.message().contains("layout"), "{}", e.message());
}
