//! Validity maps over the vehicle's design space: where averaging holds, where wing mass matters, and how
//! fast a controller may be, answered on a grid of wing mass × flapping frequency from the exact periodic
//! hover orbit (the model that averaging approximates) and its Floquet exponents.
//!
//! Along the grid the vehicle is the thesis's (body, wing planform, stroke amplitude `φ_m`, stroke plane)
//! with only the mass of each wing `M_w` and the flapping frequency changed: the design question "this
//! body, these wings, how fast must they beat". Every point is computed by the same functions as the
//! single-point commands (`hawkmoth trim --periodic`, `floquet`, `study floquet`), so at the hawkmoth's
//! own point the map holds their numbers to the bit.

use crate::analysis::averaging::{Averaged, Coordinates, Gauge, Order};
use crate::analysis::beatmap::{hover, ExactHover};
use crate::analysis::linearize::linearize;
use crate::analysis::trim::trim;
use crate::error::Result;
use crate::model::dynamics::{Model, Plant};
use crate::model::params::Params;
use crate::studies::robustness::floquet_bandwidth;
use serde::Serialize;

/// The grid and the settings of a map.
#[derive(Debug, Clone, Serialize)]
pub struct MapGrid {
    /// Mass of one wing (kg), rows.
    pub wing_masses: Vec<f64>,
    /// Flapping frequencies (Hz), columns.
    pub frequencies_hz: Vec<f64>,
    /// RK4 steps per beat of the periodic orbits.
    pub steps_per_beat: usize,
    /// Input crossovers tried by the closed-loop Floquet search at the thesis's 30 Hz (rad/s); at another
    /// frequency they scale with it, so the search covers the same fractions of `ω`.
    pub crossovers_at_30_hz: Vec<f64>,
}

impl MapGrid {
    /// The default map: wing masses 0–100 mg (0 to 6.4 % of the body mass per wing, past the heaviest
    /// that hovers at 30 Hz) × 20–120 Hz, 100 steps per beat, the `study floquet` crossovers.
    pub fn default_grid() -> MapGrid {
        MapGrid {
            wing_masses: [0.0, 10.0, 20.0, 30.0, 47.0, 60.0, 80.0, 100.0].map(mg_to_kg).to_vec(),
            frequencies_hz: vec![20.0, 25.0, 30.0, 35.0, 40.0, 50.0, 60.0, 80.0, 100.0, 120.0],
            steps_per_beat: 100,
            crossovers_at_30_hz: crate::studies::robustness::floquet_crossovers(),
        }
    }
}

/// Milligrams to kilograms, correctly rounded (so 47 mg is the default wing mass's bits).
pub fn mg_to_kg(mg: f64) -> f64 {
    mg / 1e6
}

/// The exact hover orbit of Model 2 at one point, and what the averaged models make of it (in the thesis's
/// coordinates at first and second order, and in momentum coordinates at first order).
#[derive(Debug, Clone, Serialize)]
pub struct MapPoint {
    /// Mass of one wing (kg).
    pub wing_mass: f64,
    /// `M_w / M_b` (%), per wing.
    pub wing_mass_percent: f64,
    /// Flapping frequency (Hz).
    pub frequency_hz: f64,
    /// Why Model 2 has no hover orbit here (`None`: it has one).
    pub no_orbit: Option<String>,
    /// Pitch magnitude of Model 2's exact hover (deg).
    pub exact_alpha_m_deg: Option<f64>,
    /// Model 1's (massless wings) exact hover `α_m` at the same frequency (deg).
    pub m1_exact_alpha_m_deg: Option<f64>,
    /// Model 2 minus Model 1 exact hover `α_m` (deg): what neglecting the wing mass costs.
    pub m1_m2_gap_deg: Option<f64>,
    /// First-order averaged hover `α_m` of Model 2, eq. 3.12 (deg).
    pub first_order_alpha_m_deg: Option<f64>,
    /// Second-order averaged hover `α_m` of Model 2, zero-mean gauge (deg); `None` where its trim has no
    /// solution.
    pub second_order_alpha_m_deg: Option<f64>,
    /// First order minus exact (deg).
    pub first_order_error_deg: Option<f64>,
    /// Second order minus exact (deg).
    pub second_order_error_deg: Option<f64>,
    /// Model 1's first order minus its exact `α_m` (deg): the averaging error without wing mass.
    pub m1_first_order_error_deg: Option<f64>,
    /// Model 1's second order (zero-mean gauge) minus its exact `α_m` (deg).
    pub m1_second_order_error_deg: Option<f64>,
    /// First-order averaged hover `α_m` of Model 2 in momentum coordinates (deg).
    pub momentum_alpha_m_deg: Option<f64>,
    /// Momentum-coordinate first order minus exact (deg).
    pub momentum_error_deg: Option<f64>,
    /// Momentum-coordinate averaged minus Floquet growth rate, largest real part (1/s).
    pub momentum_growth_rate_error: Option<f64>,
    /// Largest real part of the exact hover's Floquet exponents (1/s): the open-loop growth rate.
    pub floquet_max_real: Option<f64>,
    /// Largest real part of the first-order averaged poles at the averaged trim (1/s).
    pub averaged_max_real: Option<f64>,
    /// Averaged minus Floquet growth rate (1/s).
    pub growth_rate_error: Option<f64>,
    /// `ω / ω_n` with `ω_n` the largest natural frequency of the averaged poles (Taha et al.'s measure).
    pub omega_over_wn: Option<f64>,
    /// Per feedback kind (continuous, beat-mean, beat-map), the largest input crossover (rad/s) whose
    /// periodic closed loop is stable (closed-loop Floquet), as `study floquet --model m2` finds it.
    pub max_stable_crossover: [Option<f64>; 3],
    /// The continuous design's largest stable crossover over `ω`.
    pub continuous_crossover_over_omega: Option<f64>,
    /// Wall time of this point (s).
    pub seconds: f64,
}

impl MapPoint {
    /// The names [`Self::quantity`] knows, in the order tables list them.
    pub const QUANTITIES: [&'static str; 17] = [
        "exact_alpha_m_deg",
        "m1_exact_alpha_m_deg",
        "m1_m2_gap_deg",
        "first_order_alpha_m_deg",
        "second_order_alpha_m_deg",
        "first_order_error_deg",
        "second_order_error_deg",
        "m1_first_order_error_deg",
        "m1_second_order_error_deg",
        "momentum_alpha_m_deg",
        "momentum_error_deg",
        "floquet_max_real",
        "averaged_max_real",
        "growth_rate_error",
        "momentum_growth_rate_error",
        "omega_over_wn",
        "continuous_crossover_over_omega",
    ];

    /// A mapped quantity by its field name (`exact_alpha_m_deg`, `first_order_error_deg`, ...), for tables
    /// and plots that pick quantities by name; `None` where it does not exist here or the name is not one.
    pub fn quantity(&self, name: &str) -> Option<f64> {
        match name {
            "exact_alpha_m_deg" => self.exact_alpha_m_deg,
            "m1_exact_alpha_m_deg" => self.m1_exact_alpha_m_deg,
            "m1_m2_gap_deg" => self.m1_m2_gap_deg,
            "first_order_alpha_m_deg" => self.first_order_alpha_m_deg,
            "second_order_alpha_m_deg" => self.second_order_alpha_m_deg,
            "first_order_error_deg" => self.first_order_error_deg,
            "second_order_error_deg" => self.second_order_error_deg,
            "m1_first_order_error_deg" => self.m1_first_order_error_deg,
            "m1_second_order_error_deg" => self.m1_second_order_error_deg,
            "momentum_alpha_m_deg" => self.momentum_alpha_m_deg,
            "momentum_error_deg" => self.momentum_error_deg,
            "momentum_growth_rate_error" => self.momentum_growth_rate_error,
            "floquet_max_real" => self.floquet_max_real,
            "averaged_max_real" => self.averaged_max_real,
            "growth_rate_error" => self.growth_rate_error,
            "omega_over_wn" => self.omega_over_wn,
            "continuous_crossover_over_omega" => self.continuous_crossover_over_omega,
            _ => None,
        }
    }
}

/// The map.
#[derive(Debug, Clone, Serialize)]
pub struct ValidityMap {
    /// The grid.
    pub grid: MapGrid,
    /// Body mass (kg), for the per-cent axis.
    pub body_mass: f64,
    /// Points, row by row (wing mass outer, frequency inner).
    pub points: Vec<MapPoint>,
}

fn deg(c: &[f64; 3]) -> f64 {
    c[1].to_degrees()
}

/// The parameters of grid point `(wing_mass, frequency_hz)` on `base`.
pub fn point_params(base: Params, wing_mass: f64, frequency_hz: f64) -> Params {
    let mut p = base;
    p.vehicle.wing_mass = wing_mass;
    p.stroke.frequency_hz = frequency_hz;
    p
}

/// One grid point. A point without a hover orbit is marked ([`MapPoint::no_orbit`]) and the quantities
/// that need it are `None`; nothing here fails the map.
pub fn map_point(base: Params, wing_mass: f64, frequency_hz: f64, grid: &MapGrid) -> Result<MapPoint> {
    let start = std::time::Instant::now();
    let params = point_params(base, wing_mass, frequency_hz);
    params.validate()?;
    let n = grid.steps_per_beat;
    let m2 = Plant::new(params, Model::M2)?;
    let m1 = Plant::new(params, Model::M1)?;
    let exact: std::result::Result<ExactHover, String> = hover(&m2, n).map_err(|e| match e {
        // The exact hover search starts from the averaged trim: without one, say so.
        crate::Error::TrimNotConverged { .. } => format!("the averaged model has no hover trim either ({e})"),
        e => e.to_string(),
    });
    // A search stopped by cancellation is not "no orbit": the point stops here, before the trims.
    crate::cancel::check()?;
    let exact1 = hover(&m1, n).ok();
    crate::cancel::check()?;
    let alpha = |avg: &Averaged| trim(avg, 0.0).ok().map(|t| deg(&t.controls));
    let first = Averaged::first(m2.clone());
    let first_trim = trim(&first, 0.0).ok();
    let second = |p: &Plant| Averaged::with_default_nodes(p.clone(), Order::Second).with_gauge(Gauge::Mean);
    let first_alpha = first_trim.map(|t| deg(&t.controls));
    let second_alpha = alpha(&second(&m2));
    crate::cancel::check()?;
    let exact_alpha = exact.as_ref().ok().map(|h| deg(&h.controls));
    let m1_exact = exact1.as_ref().map(|h| deg(&h.controls));
    let diff = |a: Option<f64>, b: Option<f64>| a.zip(b).map(|(a, b)| a - b);
    let floquet_max_real = exact
        .as_ref()
        .ok()
        .and_then(|h| h.map.exponents().ok())
        .map(|e| e.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max));
    let averaged_poles = first_trim.and_then(|t| linearize(&first, &t).poles().ok());
    let averaged_max_real = averaged_poles.as_ref().map(|p| p.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max));
    let omega = params.stroke.omega();
    let omega_over_wn =
        averaged_poles.as_ref().map(|p| omega / p.iter().map(|p| p.wn).fold(f64::MIN_POSITIVE, f64::max));
    let mut max_stable_crossover = [None; 3];
    if exact.is_ok() {
        let scale = frequency_hz / 30.0;
        let crossovers: Vec<f64> = grid.crossovers_at_30_hz.iter().map(|w| w * scale).collect();
        if let Ok(b) = floquet_bandwidth(params, Model::M2, &crossovers, n, Coordinates::Velocity, &mut |_| {}) {
            max_stable_crossover = b.max_stable_crossover;
        }
    }
    let momentum = Averaged::first(m2.clone()).with_coordinates(Coordinates::Momentum)?;
    let momentum_trim = trim(&momentum, 0.0).ok();
    let momentum_alpha = momentum_trim.map(|t| deg(&t.controls));
    let momentum_max_real = momentum_trim
        .and_then(|t| linearize(&momentum, &t).poles().ok())
        .map(|p| p.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max));
    let m1_first = alpha(&Averaged::first(m1.clone()));
    let m1_second = alpha(&second(&m1));
    crate::cancel::check()?;
    Ok(MapPoint {
        wing_mass,
        wing_mass_percent: 100.0 * wing_mass / params.vehicle.body_mass,
        frequency_hz,
        no_orbit: exact.as_ref().err().cloned(),
        exact_alpha_m_deg: exact_alpha,
        m1_exact_alpha_m_deg: m1_exact,
        m1_m2_gap_deg: diff(exact_alpha, m1_exact),
        first_order_alpha_m_deg: first_alpha,
        second_order_alpha_m_deg: second_alpha,
        first_order_error_deg: diff(first_alpha, exact_alpha),
        second_order_error_deg: diff(second_alpha, exact_alpha),
        m1_first_order_error_deg: diff(m1_first, m1_exact),
        m1_second_order_error_deg: diff(m1_second, m1_exact),
        momentum_alpha_m_deg: momentum_alpha,
        momentum_error_deg: diff(momentum_alpha, exact_alpha),
        momentum_growth_rate_error: diff(momentum_max_real, floquet_max_real),
        floquet_max_real,
        averaged_max_real,
        growth_rate_error: diff(averaged_max_real, floquet_max_real),
        omega_over_wn,
        max_stable_crossover,
        continuous_crossover_over_omega: max_stable_crossover[0].map(|w| w / omega),
        seconds: start.elapsed().as_secs_f64(),
    })
}

/// The whole map on `threads` threads (points are independent; the result does not depend on the count).
/// `progress` is told each finished point.
pub fn validity_map(
    base: Params,
    grid: &MapGrid,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ValidityMap> {
    base.validate()?;
    crate::model::limits::check_steps_per_beat(grid.steps_per_beat)?;
    let cells: Vec<(f64, f64)> =
        grid.wing_masses.iter().flat_map(|&m| grid.frequencies_hz.iter().map(move |&f| (m, f))).collect();
    for &(m, f) in &cells {
        point_params(base, m, f).validate()?;
    }
    let points = crate::parallel::map(&cells, threads, |&(m, f)| map_point(base, m, f, grid), progress)
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
    Ok(ValidityMap { grid: grid.clone(), body_mass: base.vehicle.body_mass, points })
}
