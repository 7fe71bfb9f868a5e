//! A Rust client of the hawkmoth service: trim, linearise, fly a session, run a closed-loop scenario.
//!
//! ```sh
//! cargo run --release -p hawkmoth-service -- serve &       # in another terminal
//! cargo run --release -p hawkmoth-grpc --example client -- 127.0.0.1:50051
//! ```

#[allow(clippy::all, missing_docs)]
mod pb {
    tonic::include_proto!("hawkmoth.v1");
}

use pb::analysis_service_client::AnalysisServiceClient;
use pb::control_service_client::ControlServiceClient;
use pb::simulation_service_client::SimulationServiceClient;

#[tokio::main(flavor = "current_thread")]
async fn main() -> Result<(), Box<dyn std::error::Error>> {
    let addr = std::env::args().nth(1).unwrap_or_else(|| "127.0.0.1:50051".into());
    let channel = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))?.connect().await?;

    let mut analysis = AnalysisServiceClient::new(channel.clone());
    let trim = analysis
        .compute_trim(pb::ComputeTrimRequest { model: pb::Model::M1 as i32, ..Default::default() })
        .await?
        .into_inner();
    let c = trim.trim.and_then(|t| t.controls).unwrap_or_default();
    println!("hover trim: alpha_m = {:.3} deg", c.alpha_m.to_degrees());

    let lin = analysis
        .linearize(pb::LinearizeRequest { model: pb::Model::M2 as i32, ..Default::default() })
        .await?
        .into_inner();
    for p in &lin.poles {
        println!("model 2 pole {:+.3} {:+.3}j (damping {:.3})", p.re, p.im, p.damping);
    }

    let mut sim = SimulationServiceClient::new(channel.clone());
    let s = sim.create_session(pb::CreateSessionRequest::default()).await?.into_inner().session.unwrap_or_default();
    let step = pb::StepRequest {
        session_id: s.id.clone(),
        amount: Some(pb::step_request::Amount::WingBeats(30)),
        ..Default::default()
    };
    let r = sim.step(step).await?.into_inner();
    let x = r.state.unwrap_or_default();
    println!(
        "after 30 beats open loop: t = {:.3} s, theta = {:.2} deg, q = {:.2} rad/s",
        r.time,
        x.theta.to_degrees(),
        x.q
    );
    sim.delete_session(pb::DeleteSessionRequest { session_id: s.id }).await?;

    let mut control = ControlServiceClient::new(channel);
    let spec =
        pb::ScenarioSpec { fidelity: pb::Fidelity::Periodic as i32, u_ref: 0.5, duration: 5.0, ..Default::default() };
    let mut stream = control.run_scenario(pb::RunScenarioRequest { scenario: Some(spec) }).await?.into_inner();
    let mut n = 0;
    while let Some(msg) = stream.message().await? {
        n += msg.samples.len();
        if let Some(sum) = msg.summary {
            println!(
                "0.5 m/s step on the periodic model: {n} samples, followed = {}, last-second mean climb-speed deviation = {:.3} m/s",
                sum.followed == Some(true),
                sum.final_mean_deviation.map_or(f64::NAN, |m| m.u)
            );
        }
    }
    Ok(())
}
