//! The validity maps: their limits behave physically, and a point without a hover orbit is marked, not an
//! error. (That the map equals the single-point commands at the hawkmoth's point is a CLI test,
//! `tests/python/test_validity_map.py`.)

use hawkmoth::analysis::averaging::{Averaged, Gauge, Order};
use hawkmoth::analysis::beatmap::hover;
use hawkmoth::analysis::trim::trim;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth::studies::validity::{map_point, mg_to_kg, validity_map, MapGrid};

fn grid(masses_mg: &[f64], freqs: &[f64]) -> MapGrid {
    MapGrid {
        wing_masses: masses_mg.iter().map(|&m| mg_to_kg(m)).collect(),
        frequencies_hz: freqs.to_vec(),
        // No closed-loop search here: it is what makes a point cost a second.
        crossovers_at_30_hz: vec![],
        ..MapGrid::default_grid()
    }
}

#[test]
fn as_wing_mass_vanishes_model_2_becomes_model_1() {
    let g = grid(&[0.0, 0.5, 2.0], &[30.0]);
    let map = validity_map(Params::default(), &g, 2, &|_, _| {}).unwrap();
    let [zero, half, two] = [&map.points[0], &map.points[1], &map.points[2]];
    // At zero mass the two models are one: no gap, and Model 2's averaging error is Model 1's.
    assert!(zero.m1_m2_gap_deg.unwrap().abs() < 1e-9, "{:?}", zero.m1_m2_gap_deg);
    assert!((zero.first_order_error_deg.unwrap() - zero.m1_first_order_error_deg.unwrap()).abs() < 1e-9);
    // And the gap grows from zero in proportion to the mass.
    let (g_half, g_two) = (half.m1_m2_gap_deg.unwrap(), two.m1_m2_gap_deg.unwrap());
    println!("Model 2 - Model 1 exact hover alpha_m at 30 Hz: 0.5 mg {g_half:.4} deg, 2 mg {g_two:.4} deg");
    assert!(g_half > 0.0 && (g_two / g_half - 4.0).abs() < 0.2, "{g_half} {g_two}");
    let e = |p: &hawkmoth::studies::validity::MapPoint| p.first_order_error_deg.unwrap();
    assert!((e(half) - e(zero)).abs() < (e(two) - e(zero)).abs());
}

#[test]
fn points_without_a_hover_orbit_are_marked_and_the_map_goes_on() {
    let g = grid(&[47.0], &[20.0, 30.0]);
    let map = validity_map(Params::default(), &g, 1, &|_, _| {}).unwrap();
    let (low, nominal) = (&map.points[0], &map.points[1]);
    println!("47 mg at 20 Hz: {:?}", low.no_orbit);
    assert!(low.no_orbit.is_some());
    assert!(low.exact_alpha_m_deg.is_none() && low.first_order_error_deg.is_none());
    assert!(nominal.no_orbit.is_none() && nominal.exact_alpha_m_deg.is_some());
}

/// Near the heaviest wings that hover at 30 Hz (between 52 and 54 mg) the exact `α_m` climbs towards the
/// angle where more pitch no longer buys more lift (about 46°), the edge of the controls' useful range.
#[test]
fn near_the_existence_limit_alpha_m_approaches_the_lift_authority_peak() {
    let g = grid(&[30.0, 47.0, 52.0, 54.0], &[30.0]);
    let p: Vec<_> = g.wing_masses.iter().map(|&m| map_point(Params::default(), m, 30.0, &g).unwrap()).collect();
    let a: Vec<f64> = p[..3].iter().map(|p| p.exact_alpha_m_deg.unwrap()).collect();
    println!("exact alpha_m at 30, 47, 52 mg: {a:?}; 54 mg: {:?}", p[3].no_orbit);
    assert!(a[0] < a[1] && a[1] < a[2] && a[2] > 43.0);
    let why = p[3].no_orbit.as_deref().expect("no orbit at 54 mg");
    assert!(why.contains("authority peaks"), "{why}");
    let peak: f64 = why.split("`alpha_m` at ").nth(1).and_then(|s| s.split(' ').next()).unwrap().parse().unwrap();
    assert!((peak - a[2]).abs() < 4.0 && peak > a[2], "{peak} vs {}", a[2]);
}

/// The clean limit of averaging: raise the frequency with the body's mass and inertia growing as `ω²`, so
/// the averaged trim stays put while the in-beat oscillation shrinks as `1/ω`. Massless wings: the errors of
/// first- and second-order averaging in the hover `α_m` both fall as `1/ω²` (the `O(1/ω)` term vanishes at
/// hover by the half-stroke symmetry, so second order changes only the constant). Wings of 1 % of the body's
/// mass: the first-order error tends to a finite limit, the wing-inertia rectification that no order of
/// averaging in `1/ω` removes.
#[test]
fn along_the_clean_limit_averaging_errors_fall_as_one_over_omega_squared_but_not_the_wing_inertia_error() {
    let errors = |ratio: f64, f: f64| -> (f64, Option<f64>) {
        let mut p = Params::default();
        let s = (f / 30.0f64).powi(2);
        p.vehicle.body_mass *= s;
        p.vehicle.body_inertia_y *= s;
        p.vehicle.wing_mass = ratio * p.vehicle.body_mass;
        p.stroke.frequency_hz = f;
        let m = Plant::new(p, Model::M2).unwrap();
        let deg = |c: [f64; 3]| c[1].to_degrees();
        let exact = deg(hover(&m, 100).unwrap().controls);
        let first = deg(trim(&Averaged::first(m.clone()), 0.0).unwrap().controls);
        let second = Averaged::with_default_nodes(m, Order::Second).with_gauge(Gauge::Mean);
        (first - exact, trim(&second, 0.0).ok().map(|t| deg(t.controls) - exact))
    };
    let (f1, s1) = errors(0.0, 120.0);
    let (f2, s2) = errors(0.0, 240.0);
    let (s1, s2) = (s1.unwrap(), s2.unwrap());
    println!(
        "massless wings, 120 -> 240 Hz: first order {f1:.3e} -> {f2:.3e} (slope {:.2}), second order {s1:.3e} -> {s2:.3e} (slope {:.2})",
        (f2 / f1).abs().log2(),
        (s2 / s1).abs().log2()
    );
    assert!(((f2 / f1).abs().log2() + 2.0).abs() < 0.15, "first order must fall as 1/omega^2");
    assert!(((s2 / s1).abs().log2() + 2.0).abs() < 0.25, "second order falls as 1/omega^2 too");
    assert!(s2.abs() < f2.abs() && s2 * f2 < 0.0, "second order overcorrects, by less");
    let (w1, _) = errors(0.01, 120.0);
    let (w2, _) = errors(0.01, 240.0);
    println!("wings of 1 % of the body, 120 -> 240 Hz: first-order error {w1:.3} -> {w2:.3} deg");
    assert!(w2 < -2.0 && (w2 - w1).abs() < 0.05 * w1.abs(), "a finite limit");
}

/// At the hawkmoth's hover, second-order averaging's correction to the beat-mean climb acceleration is half
/// the weight for Model 2 and a few per cent of it for Model 1: the expansion in `1/ω` is not small for
/// wing inertia.
#[test]
fn model_2s_second_order_correction_is_half_the_weight() {
    let x = [0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    let g = Params::default().vehicle.gravity;
    let mut share = [0.0; 2];
    for (k, model) in [Model::M1, Model::M2].into_iter().enumerate() {
        let plant = Plant::new(Params::default(), model).unwrap();
        // At the first-order trim of the same (plain-mean) field the second-order term stands alone.
        let first = Averaged::first(plant.clone()).with_plain_mean();
        let c = trim(&first, 0.0).unwrap().controls;
        let (g1, g2) =
            Averaged::with_default_nodes(plant, Order::Second).with_gauge(Gauge::Mean).second_order_terms(&x, &c);
        share[k] = g2[0] / g;
        println!(
            "{}: at the plain-mean first-order trim (alpha_m {:.2} deg) g1_u {:.1e} m/s2, second-order g2_u {:.3} m/s2 = {:.3} g",
            model.name(),
            c[1].to_degrees(),
            g1[0],
            g2[0],
            g2[0] / g
        );
    }
    assert!(share[0].abs() < 0.06 && share[1] < -0.4, "{share:?}");
}

/// Which terms carry the rectification: `g₂_u = Σ_m mean(∂f_u/∂x_m · ũ₁_m)`, split by the state whose in-beat
/// oscillation `ũ₁_m` correlates with the climb acceleration's sensitivity to it. Computed here independently
/// of the library's spectral quadrature (cumulative trapezoid on 4096 nodes), so the sum also checks
/// `Averaged::second_order_terms`.
#[test]
fn the_rectification_of_model_2_comes_through_the_pitch_rocking() {
    let x = [0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    let mut parts = Vec::new();
    for model in [Model::M1, Model::M2] {
        let plant = Plant::new(Params::default(), model).unwrap();
        let c = trim(&Averaged::first(plant.clone()).with_plain_mean(), 0.0).unwrap().controls;
        let n = 4096;
        let period = plant.period();
        let t: Vec<f64> = (0..n).map(|k| period * k as f64 / n as f64).collect();
        let f: Vec<[f64; 4]> = t.iter().map(|&t| plant.rhs(t, &x, &c)).collect();
        let g1: [f64; 4] = std::array::from_fn(|i| f.iter().map(|v| v[i]).sum::<f64>() / n as f64);
        // u1 = ∫ (f − g1), by the trapezoid rule, then made zero-mean.
        let h = period / n as f64;
        let mut u1 = vec![[0.0; 4]; n];
        for k in 1..n {
            for i in 0..4 {
                u1[k][i] = u1[k - 1][i] + 0.5 * h * (f[k - 1][i] + f[k][i] - 2.0 * g1[i]);
            }
        }
        let mean: [f64; 4] = std::array::from_fn(|i| u1.iter().map(|v| v[i]).sum::<f64>() / n as f64);
        let mut part = [0.0; 4];
        for k in 0..n {
            let j = plant.jacobian(t[k], &x, &c);
            for m in 0..4 {
                part[m] += j[0][m] * (u1[k][m] - mean[m]) / n as f64;
            }
        }
        let (_, g2) =
            Averaged::with_default_nodes(plant, Order::Second).with_gauge(Gauge::Mean).second_order_terms(&x, &c);
        let sum: f64 = part.iter().sum();
        println!(
            "{}: g2_u {:.4} m/s2 (library {:.4}) = through u {:.4} + w {:.4} + theta {:.4} + q {:.4}",
            model.name(),
            sum,
            g2[0],
            part[0],
            part[1],
            part[2],
            part[3]
        );
        assert!((sum - g2[0]).abs() < 1e-3 * g2[0].abs().max(0.1), "{sum} vs {}", g2[0]);
        parts.push(part);
    }
    let m2 = parts[1];
    let total: f64 = m2.iter().sum();
    let (k, big) = m2.iter().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs())).unwrap();
    println!("Model 2: the largest share is state {k}, {:.0} % of g2_u", 100.0 * big / total);
    assert!(k == 3 && big / total > 0.7, "the pitch rate carries it: {m2:?}");
}

/// Every quantity the tables and plots pick by name is a field of the point's JSON, with the same value.
#[test]
fn quantities_by_name_are_the_json_fields() {
    let g = grid(&[47.0], &[30.0]);
    let p = map_point(Params::default(), mg_to_kg(47.0), 30.0, &g).unwrap();
    let json = serde_json::to_value(&p).unwrap();
    let names = json.as_object().unwrap().iter().filter(|(_, v)| v.is_f64() || v.is_null()).map(|(k, _)| k.clone());
    let mut n = 0;
    for name in names.filter(|k| k.ends_with("_deg") || k.contains("real") || k.contains("over") || k.contains("error"))
    {
        assert_eq!(p.quantity(&name), json[&name].as_f64(), "{name}");
        n += 1;
    }
    assert!(n >= 14, "{n}");
}
