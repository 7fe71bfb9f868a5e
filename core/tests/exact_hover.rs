//! The exact hover on the periodic orbit, the beat-to-beat map about it, and the flight envelope.

mod common;
use common::independent::{periodic_orbit, periodic_trim};
use common::*;
use hawkmoth::analysis::beatmap::{beat, hover};
use hawkmoth::analysis::envelope::{edge, lift_peak, RESOLUTION};
use hawkmoth::model::dynamics::Model;
use hawkmoth::model::params::Params;
use hawkmoth::Error;

#[test]
fn exact_hover_agrees_with_the_independent_nested_periodic_trim() {
    for model in [Model::M1, Model::M2] {
        let p = plant(model);
        let h = hover(&p, 100).unwrap();
        assert!(h.residual < 1e-10, "{}", h.residual);
        assert!(h.map.mean[0].abs() < 1e-10 && h.map.mean[1].abs() < 1e-10);
        assert!((h.map.mean[2] - std::f64::consts::FRAC_PI_2).abs() < 1e-10);
        // The tests' independent periodic_trim solves the same problem another way (shooting inside Newton on the
        // controls, its Jacobian by differences of whole orbits).
        let (avg, t, _) = common::hover(model);
        let guess = avg.periodic_start(&t.state, &t.controls).unwrap();
        let (c, _) = periodic_trim(avg.plant(), &t.controls, &guess, t.state[2], 100).unwrap();
        for i in 0..3 {
            assert!((c[i] - h.controls[i]).abs() < 1e-7, "{model:?} {c:?} vs {:?}", h.controls);
        }
        eprintln!(
            "{model:?}: exact hover alpha_m {:.3} deg, averaged {:.3} deg",
            h.controls[1].to_degrees(),
            t.controls[1].to_degrees()
        );
    }
    // Model 2 needs far more alpha_m than its first-order averaged trim; Model 1 about 1 degree.
    let h2 = hover(&plant(Model::M2), 100).unwrap();
    assert!((h2.controls[1].to_degrees() - 39.70).abs() < 0.01, "{}", h2.controls[1].to_degrees());
}

#[test]
fn the_beat_map_predicts_one_beat_of_the_flow_to_second_order() {
    let p = plant(Model::M2);
    let h = hover(&p, 100).unwrap();
    let m = &h.map;
    let dir_x = [0.3, -0.5, 0.2, 0.8];
    let dir_u = [0.4, 0.7, -0.3];
    let error = |eps: f64| {
        let x0: [f64; 4] = std::array::from_fn(|i| m.start[i] + eps * dir_x[i]);
        let c: [f64; 3] = std::array::from_fn(|i| m.controls[i] + eps * dir_u[i]);
        let (end, mean) = beat(&p, &c, &x0, 100).unwrap();
        let dx = nalgebra::Vector4::from_column_slice(&dir_x) * eps;
        let du = nalgebra::Vector3::from_column_slice(&dir_u) * eps;
        let pe = m.phi * dx + m.gamma * du;
        let pm = m.c_mean * dx + m.d_mean * du;
        let e1 = (0..4).map(|i| (end[i] - m.start[i] - pe[i]).powi(2)).sum::<f64>().sqrt();
        let e2 = (0..4).map(|i| (mean[i] - m.mean[i] - pm[i]).powi(2)).sum::<f64>().sqrt();
        (e1, e2)
    };
    let (a1, a2) = error(1e-3);
    let (b1, b2) = error(5e-4);
    eprintln!("linearisation error {a1:e} -> {b1:e}, mean {a2:e} -> {b2:e}");
    // Halving the perturbation quarters the error: the Jacobians are right to first order.
    assert!((3.5..4.5).contains(&(a1 / b1)), "{}", a1 / b1);
    assert!((3.5..4.5).contains(&(a2 / b2)), "{}", a2 / b2);
}

/// The beat map's Jacobians come from the variational equation stepped with the state (exact derivatives
/// of the computed beat); Richardson-extrapolated central differences of the beat itself, an independent
/// route with truncation error O(h⁴), agree with every column to 1e-7 of its scale.
#[test]
fn the_beat_map_jacobians_are_the_derivatives_of_the_computed_beat() {
    for model in [Model::M1, Model::M2] {
        let p = plant(model);
        let m = hover(&p, 100).unwrap().map;
        let at: Vec<f64> = m.start.iter().chain(m.controls.iter()).copied().collect();
        let flow = |v: &[f64]| {
            let (x, c): ([f64; 4], [f64; 3]) = (std::array::from_fn(|i| v[i]), std::array::from_fn(|i| v[4 + i]));
            let (end, mean) = beat(&p, &c, &x, 100).unwrap();
            [end, mean].concat()
        };
        let central = |k: usize, h: f64| -> Vec<f64> {
            let (mut up, mut down) = (at.clone(), at.clone());
            up[k] += h;
            down[k] -= h;
            flow(&up).iter().zip(flow(&down)).map(|(a, b)| (a - b) / (2.0 * h)).collect()
        };
        for k in 0..7 {
            let h = 1e-4 * if k < 4 { 1.0 + at[k].abs() } else { 1.0 };
            let (fine, coarse) = (central(k, h), central(k, 2.0 * h));
            let richardson: Vec<f64> = fine.iter().zip(&coarse).map(|(f, c)| (4.0 * f - c) / 3.0).collect();
            let ours: Vec<f64> = (0..8)
                .map(|r| match (r < 4, k < 4) {
                    (true, true) => m.phi[(r, k)],
                    (true, false) => m.gamma[(r, k - 4)],
                    (false, true) => m.c_mean[(r - 4, k)],
                    (false, false) => m.d_mean[(r - 4, k - 4)],
                })
                .collect();
            let scale = richardson.iter().fold(1e-3f64, |a, v| a.max(v.abs()));
            let worst = ours.iter().zip(&richardson).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
            assert!(worst < 1e-7, "{model:?} column {k}: {worst:e} of {scale:e}\n{ours:?}\n{richardson:?}");
        }
    }
}

#[test]
fn the_monodromy_eigenvalues_are_the_floquet_multipliers_of_the_independent_orbit() {
    let p = plant(Model::M2);
    let h = hover(&p, 100).unwrap();
    // The tests' independent periodic_orbit has its own shooting and its own monodromy (forward steps per column).
    let o = periodic_orbit(&p, &h.controls, &h.map.start, 100).unwrap();
    let ours = h.map.exponents().unwrap();
    for (a, b) in ours.iter().zip(o.exponents.iter()) {
        assert!((a.re - b.re).abs() < 1e-5 && (a.im - b.im).abs() < 1e-5, "{a:?} vs {b:?}");
    }
    // exp(λT) of the exponents is the multiplier.
    for (re, im) in h.map.multipliers().unwrap() {
        let z = nalgebra::Complex::new(re, im);
        let lam = z.ln() / h.map.period;
        assert!(ours.iter().any(|p| (p.re - lam.re).abs() < 1e-9 && (p.im.abs() - lam.im.abs()).abs() < 1e-9));
    }
    // Unstable through an oscillatory pair, like the averaged model.
    assert!(ours.iter().any(|p| p.re > 0.0 && p.im.abs() > 1.0));
}

#[test]
fn heavy_wings_have_no_hover_orbit_and_the_error_names_alpha_m() {
    let mut params = Params::default();
    params.vehicle.wing_mass = 7e-5;
    let p = hawkmoth::model::dynamics::Plant::new(params, Model::M2).unwrap();
    let e = hover(&p, 100).unwrap_err();
    let msg = e.to_string();
    eprintln!("{msg}");
    assert!(matches!(e, Error::NoHoverOrbit { control: "alpha_m", .. }), "{e:?}");
    assert!(!msg.contains("NaN") && msg.contains("`alpha_m`") && msg.contains("0.00007 kg"), "{msg}");
}

#[test]
fn the_climb_edge_of_the_envelope_is_the_lift_peak() {
    let p = plant(Model::M2);
    let h = hover(&p, 100).unwrap();
    let peak = lift_peak(&p, &h).unwrap();
    let climb = edge(&p, &h, 0, 1.0).unwrap();
    eprintln!(
        "lift peak {:.3} deg, {:.4} m/s; climb edge {:.4} m/s at {:?}",
        peak.alpha_m.to_degrees(),
        peak.climb_speed,
        climb.speed,
        climb.controls_deg
    );
    // Two different searches (continuation in the climb speed with all three controls free, and a
    // maximisation over alpha_m at symmetric strokes) find the same edge.
    assert!((peak.climb_speed - climb.speed).abs() < 2.0 * RESOLUTION);
    assert!((peak.alpha_m.to_degrees() - climb.controls_deg[1]).abs() < 1.0);
    // The vehicle can barely climb on its three stroke controls (an independent check: about 0.1 m/s).
    assert!((0.09..0.115).contains(&peak.climb_speed), "{}", peak.climb_speed);
    let horizontal = edge(&p, &h, 1, 1.0).unwrap();
    assert!((0.45..0.50).contains(&horizontal.speed), "{}", horizontal.speed);
    assert!(horizontal.limit.contains("alpha_m"), "{}", horizontal.limit);
}
