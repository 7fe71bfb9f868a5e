//! Bounded load benchmark of the service on loopback: `Step` latency (p50/p99) and throughput with 1 and
//! 16 concurrent clients, and `Simulate` samples per second. Sends traffic only to the address given
//! (a loopback address; anything else is refused) and stops after a fixed number of calls.
//!
//! ```sh
//! bench/service.sh          # starts a server on a free loopback port and runs this against it
//! ```

#[allow(clippy::all, missing_docs)]
mod pb {
    tonic::include_proto!("hawkmoth.v1");
}

use pb::simulation_service_client::SimulationServiceClient;
use std::time::{Duration, Instant};

const CALLS_PER_CLIENT: usize = 2000;

async fn session(c: &mut SimulationServiceClient<tonic::transport::Channel>) -> Result<String, tonic::Status> {
    Ok(c.create_session(pb::CreateSessionRequest::default()).await?.into_inner().session.unwrap_or_default().id)
}

/// One client: `CALLS_PER_CLIENT` one-RK4-step calls; returns each call's latency.
async fn stepper(ch: tonic::transport::Channel) -> Result<Vec<Duration>, tonic::Status> {
    let mut c = SimulationServiceClient::new(ch);
    let id = session(&mut c).await?;
    let mut lat = Vec::with_capacity(CALLS_PER_CLIENT);
    for _ in 0..CALLS_PER_CLIENT {
        let req = pb::StepRequest {
            session_id: id.clone(),
            amount: Some(pb::step_request::Amount::Duration(1.0 / 3000.0)),
            ..Default::default()
        };
        let t0 = Instant::now();
        c.step(req).await?;
        lat.push(t0.elapsed());
    }
    c.delete_session(pb::DeleteSessionRequest { session_id: id }).await?;
    Ok(lat)
}

/// The transport's own cost: `CALLS_PER_CLIENT` health checks (the cheapest unary call the server has) on
/// one connection, as the baseline the `Step` latency is read against.
async fn baseline(ch: tonic::transport::Channel) -> Result<Vec<Duration>, tonic::Status> {
    let mut c = tonic_health::pb::health_client::HealthClient::new(ch);
    let mut lat = Vec::with_capacity(CALLS_PER_CLIENT);
    for _ in 0..CALLS_PER_CLIENT {
        let t0 = Instant::now();
        c.check(tonic_health::pb::HealthCheckRequest { service: String::new() }).await?;
        lat.push(t0.elapsed());
    }
    Ok(lat)
}

fn pct(v: &mut [Duration], p: f64) -> Duration {
    v.sort();
    v[((v.len() as f64 - 1.0) * p).round() as usize]
}

/// The client on one thread, then on a thread pool: a client's latency is mostly its own runtime's (a
/// pool hands every response from the connection's thread to the caller's, a wake-up across threads that
/// costs more than the server's whole answer on loopback), so both are measured, each against its own
/// baseline.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let addr: std::net::SocketAddr = std::env::args().nth(1).unwrap_or_else(|| "127.0.0.1:50051".into()).parse()?;
    if !addr.ip().is_loopback() {
        return Err("the load benchmark only targets loopback addresses".into());
    }
    println!("client on one thread (tokio current-thread runtime):");
    tokio::runtime::Builder::new_current_thread().enable_all().build()?.block_on(suite(addr))?;
    println!(
        "client on a thread pool (tokio multi-thread runtime, {} workers):",
        std::thread::available_parallelism()?
    );
    tokio::runtime::Builder::new_multi_thread().enable_all().build()?.block_on(suite(addr))
}

/// The health-check baseline, `Step` with 1 and 16 clients, and one `Simulate` stream.
async fn suite(addr: std::net::SocketAddr) -> Result<(), Box<dyn std::error::Error>> {
    let ch = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))?.connect().await?;
    let mut base = baseline(ch.clone()).await?;
    let base_p50 = pct(&mut base, 0.5);
    println!(
        "  baseline (health Check, 1 client): p50 {:.0} µs, p99 {:.0} µs",
        base_p50.as_secs_f64() * 1e6,
        pct(&mut base, 0.99).as_secs_f64() * 1e6
    );
    for clients in [1usize, 16] {
        let t0 = Instant::now();
        let mut tasks = Vec::new();
        for _ in 0..clients {
            // One HTTP/2 connection per client, as separate processes would have.
            let ch = tonic::transport::Endpoint::from_shared(format!("http://{addr}"))?.connect().await?;
            tasks.push(tokio::spawn(stepper(ch)));
        }
        let mut all = Vec::new();
        for t in tasks {
            all.extend(t.await??);
        }
        let wall = t0.elapsed();
        let n = all.len();
        let p50 = pct(&mut all, 0.5);
        println!(
            "  Step, {clients:>2} client(s): {n} calls in {:.2} s = {:.0} calls/s; p50 {:.0} µs ({:.2}× baseline), p99 {:.0} µs",
            wall.as_secs_f64(),
            n as f64 / wall.as_secs_f64(),
            p50.as_secs_f64() * 1e6,
            p50.as_secs_f64() / base_p50.as_secs_f64(),
            pct(&mut all, 0.99).as_secs_f64() * 1e6
        );
    }
    // One Simulate stream per layout, and the same steps with one sample in 10⁹ (the integration alone), in
    // turn on fresh sessions: each layout's rate beside the rate the model steps at.
    let mut c = SimulationServiceClient::new(ch);
    let mut runs = Vec::new();
    for (name, layout, decimate) in [
        ("messages", pb::SampleLayout::Messages, 1),
        ("packed", pb::SampleLayout::Packed, 1),
        ("integration alone", pb::SampleLayout::Packed, 1_000_000_000),
    ] {
        let id = session(&mut c).await?;
        let t0 = Instant::now();
        let req = pb::SimulateRequest {
            session_id: id.clone(),
            horizon: 600.0,
            decimate,
            layout: layout as i32,
            ..Default::default()
        };
        let mut stream = c.simulate(req).await?.into_inner();
        let mut n = 0usize;
        while let Some(m) = stream.message().await? {
            n += m.samples.len() + m.packed.map_or(0, |p| p.time.len());
        }
        runs.push((name, n, t0.elapsed().as_secs_f64()));
        c.delete_session(pb::DeleteSessionRequest { session_id: id }).await?;
    }
    // Every RK4 step is a sample in the first two runs.
    let (steps, alone) = (runs[0].1 as f64, runs[2].2);
    for &(name, n, wall) in &runs[..2] {
        println!(
            "  Simulate, {name}: {n} samples (600 s of flight, every RK4 step) in {wall:.3} s = {:.2} M samples/s \
             ({:.2}× the time of the integration alone)",
            n as f64 / wall / 1e6,
            wall / alone
        );
    }
    println!(
        "  Simulate, the integration alone: the same {steps} steps in {alone:.3} s = {:.2} M steps/s",
        steps / alone / 1e6
    );
    Ok(())
}
