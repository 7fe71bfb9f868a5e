//! `hawkmoth.v1.AnalysisService`: trim and averaged linearisation.

use super::convert::{
    averaging, invalid, matrix, matrix_of, model, model_or_m3, order, params, periodic_trim, poles_out, state_out,
    steps_per_beat, trim_out,
};
use super::pb::{self, analysis_service_server::AnalysisService};
use super::runtime::{deadline_of, tenant, until, Runtime, Tenant};
use hawkmoth::analysis::averaging::Averaged;
use hawkmoth::analysis::beatmap::hover_trim;
use hawkmoth::analysis::beatmap::{exact_level_flight, hover};
use hawkmoth::analysis::linearize::linearize;
use hawkmoth::analysis::trim::{trim_with, Unknowns};
use hawkmoth::model::dynamics::Plant;
use tonic::{Request, Response, Status};

/// The service.
pub struct Analysis {
    /// The server's pools and shutdown.
    pub rt: Runtime,
}

fn speed(v: f64) -> Result<f64, Status> {
    hawkmoth::analysis::trim::check_speed(v).map_err(super::convert::status)
}

fn unknowns(free_pitch: bool) -> Unknowns {
    if free_pitch {
        Unknowns::PitchAndStroke
    } else {
        Unknowns::Controls
    }
}

/// Model 3's hover with its inner loop (what `hawkmoth model3` reports), at `hawkmoth model3`'s default
/// drive and inner loop: the beat-mean state and controls, the orbit start, the pitch-rate ripple and the
/// Floquet exponents of the 8-state one-beat map (inner loop closed, outer loop open).
async fn trim_model3(
    rt: &Runtime,
    who: Tenant,
    r: &pb::ComputeTrimRequest,
) -> Result<Response<pb::ComputeTrimResponse>, Status> {
    use hawkmoth::{
        control::flap_loop::FlapLoop,
        flight::model3::hover3,
        model::model3::{Actuator, Plant3},
    };
    // As `hawkmoth trim --model m3`: only the periodic kind, asked for by name (an unset kind means the
    // averaged trim for the other models, which Model 3 has not).
    if r.kind != pb::TrimKind::Periodic as i32 || r.free_pitch || r.order > 1 || r.speed != 0.0 {
        return Err(invalid(
            "kind",
            "MODEL_M3 is trimmed on its exact periodic hover only (PERIODIC, no order, free_pitch or speed)",
        ));
    }
    let (p, n) = (params(&r.parameters)?, steps_per_beat(r.steps_per_beat)?);
    let h = rt
        .orbit_analysis(who, n, move || {
            let m3 = Plant3::new(p, Actuator::default_for(&p)?)?;
            let lp = FlapLoop::design_default(&m3)?;
            let h = hover3(&m3, &lp, n)?;
            Ok((h, m3.period()))
        })
        .await?;
    let (h, period) = h;
    let m = h.beat_mean;
    let t = hawkmoth::analysis::trim::Trim {
        state: [m[0], m[1], m[2], m[3]],
        controls: h.controls,
        residual: 0.0,
        iterations: 0,
    };
    let s = h.start;
    Ok(Response::new(pb::ComputeTrimResponse {
        trim: Some(trim_out(&t)),
        orbit_start: Some(state_out(&[s[0], s[1], s[2], s[3]])),
        q_ripple: h.q_ripple,
        floquet_exponents: poles_out(&hawkmoth::analysis::numeric::exponents_of(&h.multipliers, period)),
    }))
}

/// Most grid points of one validity map (each costs about a second of one core).
pub const MAX_MAP_POINTS: usize = 400;

type MapStream =
    std::pin::Pin<Box<dyn tokio_stream::Stream<Item = Result<pb::ComputeValidityMapResponse, Status>> + Send>>;

fn map_point_out(index: usize, p: &hawkmoth::studies::validity::MapPoint) -> pb::ComputeValidityMapResponse {
    let [c, bm, bp] = p.max_stable_crossover;
    pb::ComputeValidityMapResponse {
        index: index as u32,
        wing_mass: p.wing_mass,
        frequency_hz: p.frequency_hz,
        no_orbit_reason: p.no_orbit.clone().unwrap_or_default(),
        exact_alpha_m_deg: p.exact_alpha_m_deg,
        m1_exact_alpha_m_deg: p.m1_exact_alpha_m_deg,
        m1_m2_gap_deg: p.m1_m2_gap_deg,
        first_order_alpha_m_deg: p.first_order_alpha_m_deg,
        second_order_alpha_m_deg: p.second_order_alpha_m_deg,
        first_order_error_deg: p.first_order_error_deg,
        second_order_error_deg: p.second_order_error_deg,
        m1_first_order_error_deg: p.m1_first_order_error_deg,
        m1_second_order_error_deg: p.m1_second_order_error_deg,
        floquet_max_real: p.floquet_max_real,
        averaged_max_real: p.averaged_max_real,
        growth_rate_error: p.growth_rate_error,
        omega_over_wn: p.omega_over_wn,
        max_stable_crossover_continuous: c,
        max_stable_crossover_beat_mean: bm,
        max_stable_crossover_beat_map: bp,
        momentum_alpha_m_deg: p.momentum_alpha_m_deg,
        momentum_error_deg: p.momentum_error_deg,
        momentum_growth_rate_error: p.momentum_growth_rate_error,
    }
}

/// The grid of a map request: the default one where a list is empty; every point's parameters checked.
fn map_grid(
    r: &pb::ComputeValidityMapRequest,
    base: &hawkmoth::model::params::Params,
) -> Result<hawkmoth::studies::validity::MapGrid, Status> {
    let mut g = hawkmoth::studies::validity::MapGrid::default_grid();
    if !r.wing_masses.is_empty() {
        g.wing_masses = r.wing_masses.clone();
    }
    if !r.frequencies_hz.is_empty() {
        g.frequencies_hz = r.frequencies_hz.clone();
    }
    g.steps_per_beat = steps_per_beat(r.steps_per_beat)?;
    let n = g.wing_masses.len() * g.frequencies_hz.len();
    if n > MAX_MAP_POINTS {
        return Err(Status::resource_exhausted(format!(
            "a map has at most {MAX_MAP_POINTS} grid points, asked for {n}"
        )));
    }
    for &m in &g.wing_masses {
        for &f in &g.frequencies_hz {
            hawkmoth::studies::validity::point_params(*base, m, f).validate().map_err(super::convert::status)?;
        }
    }
    Ok(g)
}

#[tonic::async_trait]
impl AnalysisService for Analysis {
    type ComputeValidityMapStream = MapStream;

    async fn compute_validity_map(
        &self,
        req: Request<pb::ComputeValidityMapRequest>,
    ) -> Result<Response<Self::ComputeValidityMapStream>, Status> {
        let deadline = deadline_of(&req);
        let r = req.into_inner();
        let base = params(&r.parameters)?;
        let grid = std::sync::Arc::new(map_grid(&r, &base)?);
        let (tx, rx) = tokio::sync::mpsc::channel(16);
        let nf = grid.frequencies_hz.len();
        let cells: Vec<(usize, f64, f64)> = grid
            .wing_masses
            .iter()
            .enumerate()
            .flat_map(|(j, &m)| grid.frequencies_hz.iter().enumerate().map(move |(i, &f)| (j * nf + i, m, f)))
            .collect();
        for (index, m, f) in cells {
            let (tx, grid, rt) = (tx.clone(), grid.clone(), self.rt.clone());
            tokio::spawn(async move {
                // A client that stops reading cancels the points still running; the scenario pool bounds
                // how many run at once.
                let work = tokio::select! {
                    r = rt.scenario_job(move || hawkmoth::studies::validity::map_point(base, m, f, &grid)) => r,
                    _ = tx.closed() => return,
                    _ = until(deadline) => Err(Status::deadline_exceeded("the map's deadline passed")),
                };
                let _ = tx.send(work.map(|p| map_point_out(index, &p))).await;
            });
        }
        Ok(Response::new(Box::pin(tokio_stream::wrappers::ReceiverStream::new(rx))))
    }

    async fn compute_trim(
        &self,
        req: Request<pb::ComputeTrimRequest>,
    ) -> Result<Response<pb::ComputeTrimResponse>, Status> {
        let who = tenant(&req);
        let r = req.into_inner();
        if model_or_m3(r.model)?.1 {
            return trim_model3(&self.rt, who, &r).await;
        }
        let (m, p, o, v) = (model(r.model)?, params(&r.parameters)?, order(r.order)?, speed(r.speed)?);
        if periodic_trim(r.kind, false)? {
            if r.free_pitch || r.order > 1 || r.averaging != pb::Averaging::Unspecified as i32 {
                return Err(invalid("kind", "a PERIODIC trim takes neither order, free_pitch nor averaging"));
            }
            let n = steps_per_beat(r.steps_per_beat)?;
            let h = self.rt.orbit_analysis(who, n, move || exact_level_flight(&Plant::new(p, m)?, v, n)).await?;
            return Ok(Response::new(pb::ComputeTrimResponse {
                trim: Some(trim_out(&hover_trim(&h))),
                orbit_start: Some(state_out(&h.map.start)),
                q_ripple: h.q_ripple,
                floquet_exponents: poles_out(&h.map.exponents().map_err(super::convert::status)?),
            }));
        }
        let a = averaging(r.averaging)?;
        let t = self
            .rt
            .analysis(move || {
                let avg = Averaged::with_default_nodes(Plant::new(p, m)?, o).with_coordinates(a)?;
                trim_with(&avg, v, unknowns(r.free_pitch))
            })
            .await?;
        Ok(Response::new(pb::ComputeTrimResponse { trim: Some(trim_out(&t)), ..Default::default() }))
    }

    async fn linearize_beat_map(
        &self,
        req: Request<pb::LinearizeBeatMapRequest>,
    ) -> Result<Response<pb::LinearizeBeatMapResponse>, Status> {
        let who = tenant(&req);
        let r = req.into_inner();
        let (m, p, n) = (model(r.model)?, params(&r.parameters)?, steps_per_beat(r.steps_per_beat)?);
        let h = self.rt.orbit_analysis(who, n, move || hover(&Plant::new(p, m)?, n)).await?;
        let map = &h.map;
        let multipliers: Vec<hawkmoth::analysis::numeric::Pole> = map
            .multipliers()
            .map_err(super::convert::status)?
            .iter()
            .map(|&(re, im)| hawkmoth::analysis::numeric::Pole::new(re, im))
            .collect();
        Ok(Response::new(pb::LinearizeBeatMapResponse {
            trim: Some(trim_out(&hover_trim(&h))),
            orbit_start: Some(state_out(&map.start)),
            period: map.period,
            phi: Some(matrix_of(&map.phi)),
            gamma: Some(matrix_of(&map.gamma)),
            c_mean: Some(matrix_of(&map.c_mean)),
            d_mean: Some(matrix_of(&map.d_mean)),
            floquet_multipliers: poles_out(&multipliers),
            floquet_exponents: poles_out(&map.exponents().map_err(super::convert::status)?),
        }))
    }

    async fn linearize(&self, req: Request<pb::LinearizeRequest>) -> Result<Response<pb::LinearizeResponse>, Status> {
        let r = req.into_inner();
        let (m, p, o, v) = (model(r.model)?, params(&r.parameters)?, order(r.order)?, speed(r.speed)?);
        let a = averaging(r.averaging)?;
        let ss = self
            .rt
            .analysis(move || {
                let avg = Averaged::with_default_nodes(Plant::new(p, m)?, o).with_coordinates(a)?;
                let t = trim_with(&avg, v, unknowns(r.free_pitch))?;
                Ok(linearize(&avg, &t))
            })
            .await?;
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
        Ok(Response::new(pb::LinearizeResponse {
            a: Some(matrix(&ss.a)),
            b: Some(matrix(&ss.b)),
            c: Some(matrix(&ss.c)),
            d: Some(matrix(&ss.d)),
            b_wind: Some(matrix(&ss.b_wind)),
            state_names: names(&ss.states),
            state_units: names(&ss.state_units),
            input_names: names(&ss.inputs),
            output_names: names(&ss.outputs),
            operating_point: Some(trim_out(&ss.operating_point)),
            poles: poles_out(&ss.poles().map_err(super::convert::status)?),
        }))
    }
}
