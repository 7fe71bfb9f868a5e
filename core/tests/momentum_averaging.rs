//! First-order averaging in momentum coordinates (`Coordinates::Momentum`): its Model 1 limit is today's
//! Model 1 averaged model, and for Model 2 its hover and poles lie close to the exact periodic orbit's.

mod common;
use common::*;
use hawkmoth::analysis::averaging::{Averaged, Coordinates, Order};
use hawkmoth::analysis::beatmap::hover;
use hawkmoth::analysis::linearize::linearize;
use hawkmoth::analysis::trim::trim;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;

fn momentum(p: Plant) -> Averaged {
    Averaged::first(p).with_coordinates(Coordinates::Momentum).unwrap()
}

/// With massless wings the momentum equations are eq. 2.6 written for `(M_b R(θ)ᵀ[u, w], θ, I_y q)`: the
/// averaged field is today's Model 1 field, for Model 1 and for Model 2 with zero wing mass.
#[test]
fn massless_wings_give_model_1s_averaged_model() {
    let mut p0 = Params::default();
    p0.vehicle.wing_mass = 0.0;
    let m1 = Averaged::first(plant(Model::M1));
    let c = m1.plant().params().stroke.controls();
    for (m, name) in [
        (momentum(plant(Model::M1)), "Model 1"),
        (momentum(Plant::new(p0, Model::M2).unwrap()), "Model 2, no wing mass"),
    ] {
        for x in [[0.0, 0.0, 1.56, 0.0], [0.2, -0.3, 1.2, 0.8], [-0.1, 0.4, 2.0, -1.5]] {
            let (a, b) = (m.rhs(&x, &c), m1.rhs(&x, &c));
            for i in 0..4 {
                assert!((a[i] - b[i]).abs() < 1e-12 * (1.0 + b[i].abs()), "{name} at {x:?}: {a:?} vs {b:?}");
            }
        }
    }
    // The trim to the last digits.
    let (t, t1) = (trim(&momentum(plant(Model::M1)), 0.0).unwrap(), trim(&m1, 0.0).unwrap());
    for i in 0..3 {
        assert!((t.controls[i] - t1.controls[i]).abs() < 1e-12, "{:?} vs {:?}", t.controls, t1.controls);
    }
}

/// Momentum averaging is first order.
#[test]
fn momentum_averaging_refuses_second_order() {
    let a = Averaged::with_default_nodes(plant(Model::M2), Order::Second).with_coordinates(Coordinates::Momentum);
    assert!(a.is_err());
}

/// Model 2's momentum-averaged hover and poles beside the exact periodic orbit's: `α_m` 40.18° (exact
/// 39.70°), poles −23.5, −4.03, 3.97 ± 13.65j (Floquet exponents −22.79, −4.43, 3.94 ± 13.32j), as an
/// independent implementation found them.
#[test]
fn model_2s_momentum_averaged_hover_is_close_to_the_exact_orbit() {
    let avg = momentum(plant(Model::M2));
    let t = trim(&avg, 0.0).unwrap();
    let alpha = t.controls[1].to_degrees();
    let exact = hover(avg.plant(), 100).unwrap().controls[1].to_degrees();
    let poles = linearize(&avg, &t).poles().unwrap();
    println!(
        "momentum-averaged hover: controls {:?} deg, exact alpha_m {exact:.3}, poles {poles:?}",
        t.controls.map(f64::to_degrees)
    );
    assert!((alpha - 40.18).abs() < 0.05, "{alpha}");
    let mut re: Vec<f64> = poles.iter().map(|p| p.re).collect();
    re.sort_by(f64::total_cmp);
    let expected = [-23.5, -4.03, 3.97, 3.97];
    for (r, e) in re.iter().zip(expected) {
        assert!(rel(*r, e) < 0.02, "{re:?}");
    }
    let im = poles.iter().map(|p| p.im.abs()).fold(0.0, f64::max);
    assert!(rel(im, 13.65) < 0.02, "{im}");
}

/// Along the clean limit (the body's mass and inertia growing as `ω²`) with wings of 1 % of the body's
/// mass, the momentum-averaged hover's error in `α_m` falls as `1/ω²`, where the thesis's coordinates
/// tend to a finite error (`tests/validity.rs`): −0.82° at 30 Hz, −0.043° at 120 Hz, −0.011° at 240 Hz.
#[test]
fn along_the_clean_limit_the_momentum_averaged_error_falls_as_one_over_omega_squared() {
    let error = |f: f64| {
        let mut p = Params::default();
        let s = (f / 30.0f64).powi(2);
        p.vehicle.body_mass *= s;
        p.vehicle.body_inertia_y *= s;
        p.vehicle.wing_mass = 0.01 * p.vehicle.body_mass;
        p.stroke.frequency_hz = f;
        let m = Plant::new(p, Model::M2).unwrap();
        let exact = hover(&m, 100).unwrap().controls[1];
        (trim(&momentum(m), 0.0).unwrap().controls[1] - exact).to_degrees()
    };
    let (e30, e120, e240) = (error(30.0), error(120.0), error(240.0));
    let slope = (e240 / e120).abs().log2();
    println!("1 % wings: momentum-averaged alpha_m error {e30:.3} deg at 30 Hz, {e120:.4} at 120 Hz, {e240:.4} at 240 Hz (slope {slope:.2})");
    assert!((slope + 2.0).abs() < 0.1, "{slope}");
    assert!((e30 + 0.82).abs() < 0.02 && (e120 + 0.043).abs() < 0.002 && (e240 + 0.011).abs() < 0.001);
}
