//! `hawkmoth.v1.AnalysisService`: trim and averaged linearisation.

use super::convert::{invalid, matrix, model, order, params, poles_out, trim_out};
use super::pb::{self, analysis_service_server::AnalysisService};
use super::server::blocking;
use hawkmoth::averaging::Averaged;
use hawkmoth::dynamics::Plant;
use hawkmoth::linearize::linearize;
use hawkmoth::trim::{trim_with, Unknowns};
use tonic::{Request, Response, Status};

/// The service.
pub struct Analysis;

fn speed(v: f64) -> Result<f64, Status> {
    if v.is_finite() && v.abs() <= 10.0 {
        Ok(v)
    } else {
        Err(invalid("speed", format!("must be finite with |speed| <= 10 m/s, got {v}")))
    }
}

fn unknowns(free_pitch: bool) -> Unknowns {
    if free_pitch {
        Unknowns::PitchAndStroke
    } else {
        Unknowns::Controls
    }
}

#[tonic::async_trait]
impl AnalysisService for Analysis {
    async fn compute_trim(
        &self,
        req: Request<pb::ComputeTrimRequest>,
    ) -> Result<Response<pb::ComputeTrimResponse>, Status> {
        let r = req.into_inner();
        let (m, p, o, v) = (model(r.model)?, params(&r.parameters)?, order(r.order)?, speed(r.speed)?);
        let t = blocking(move || {
            let avg = Averaged::with_default_nodes(Plant::new(p, m)?, o);
            trim_with(&avg, v, unknowns(r.free_pitch))
        })
        .await?;
        Ok(Response::new(pb::ComputeTrimResponse { trim: Some(trim_out(&t)) }))
    }

    async fn linearize(&self, req: Request<pb::LinearizeRequest>) -> Result<Response<pb::LinearizeResponse>, Status> {
        let r = req.into_inner();
        let (m, p, o, v) = (model(r.model)?, params(&r.parameters)?, order(r.order)?, speed(r.speed)?);
        let ss = blocking(move || {
            let avg = Averaged::with_default_nodes(Plant::new(p, m)?, o);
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
            state_names: names(&ss.states),
            state_units: names(&ss.state_units),
            input_names: names(&ss.inputs),
            output_names: names(&ss.outputs),
            operating_point: Some(trim_out(&ss.operating_point)),
            poles: poles_out(&ss.poles()),
        }))
    }
}
