//! Trade studies of section 4.3: hinge offset `l₁` (Table 4.6) and body inertia `I_by` (Table 4.7).

use crate::analysis::averaging::{Averaged, Order};
use crate::analysis::trim::trim;
use crate::error::Result;
use crate::model::dynamics::{Model, Plant};
use crate::model::params::Params;
use crate::{analysis::linearize::linearize, analysis::numeric::Pole};
use crate::{
    flight::{fidelity::Fidelity, open_loop::simulate},
    integrate::sampled::SimSettings,
};
use serde::Serialize;

/// One point of a trade study.
#[derive(Debug, Clone, Serialize)]
pub struct TradePoint {
    /// The varied value: fraction of nominal `l₁`, or `I_by` (kg m²).
    pub value: f64,
    /// Trim controls `[φ₀, α_m, α₀]` (rad).
    pub controls: [f64; 3],
    /// Open-loop poles of the averaged linearisation.
    pub poles: Vec<Pole>,
    /// Largest `|q|` (rad/s) of the time-periodic model over the first three beats from the trim.
    pub max_abs_q_3_beats: f64,
}

fn point(params: Params, model: Model, value: f64, nodes: usize) -> Result<TradePoint> {
    let avg = Averaged::new(Plant::new(params, model)?, Order::First, nodes)?;
    let t = trim(&avg, 0.0)?;
    let ss = linearize(&avg, &t);
    let s = SimSettings { duration: 3.0 * avg.plant().period(), steps_per_beat: 200, decimate: 1 };
    let tr = simulate(Fidelity::Periodic, &avg, &ss, &t.state, &t.controls, &s)?;
    let max_q = tr.samples.iter().map(|s| s.x[3].abs()).fold(0.0, f64::max);
    Ok(TradePoint { value, controls: t.controls, poles: ss.poles()?, max_abs_q_3_beats: max_q })
}

/// Table 4.6: `l₁` from the base value down to zero, as fractions `1.0, 0.9, …, 0.0`.
pub fn hinge_offset_sweep(base: Params, model: Model, nodes: usize) -> Result<Vec<TradePoint>> {
    (0..=10)
        .rev()
        .map(|k| {
            let frac = k as f64 / 10.0;
            let mut p = base;
            p.vehicle.hinge_offset = base.vehicle.hinge_offset * frac;
            point(p, model, frac, nodes)
        })
        .collect()
}

/// Table 4.7: `I_by` = 1e-7, 1e-6, 1e-5, 1e-4 kg m².
pub fn body_inertia_sweep(base: Params, model: Model, nodes: usize) -> Result<Vec<TradePoint>> {
    [1e-7, 1e-6, 1e-5, 1e-4]
        .into_iter()
        .map(|i| {
            let mut p = base;
            p.vehicle.body_inertia_y = i;
            point(p, model, i, nodes)
        })
        .collect()
}
