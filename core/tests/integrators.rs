//! RK4 against adaptive Dormand–Prince on 1 s of periodic flight, and RK4's order.

mod common;
use common::*;
use hawkmoth::model::dynamics::Model;
use hawkmoth::{
    integrate::rk4::{dopri5, Tolerance},
    integrate::sampled::{integrate, SimSettings},
};

fn rk4_final(model: Model, steps_per_beat: usize) -> [f64; 4] {
    let (avg, t, _) = hover(model);
    let plant = avg.plant();
    let s = SimSettings { duration: 1.0, steps_per_beat, decimate: 1_000_000 };
    let tr = integrate(|tt: f64, x: &[f64; 4]| plant.rhs(tt, x, &t.controls), &t.state, plant.period(), &s).unwrap();
    assert!(tr.diverged.is_none());
    let last = tr.samples.last().unwrap();
    assert!((last.t - 1.0).abs() < 1e-12);
    last.x
}

fn reference(model: Model) -> [f64; 4] {
    let (avg, t, _) = hover(model);
    let plant = avg.plant();
    let tol = Tolerance { rtol: 1e-13, atol: 1e-13, max_step: plant.period() / 50.0, max_steps: 10_000_000 };
    dopri5(&|tt, x| plant.rhs(tt, x, &t.controls), 0.0, &t.state, 1.0, tol).unwrap().0
}

fn rel_err(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let d: Vec<f64> = (0..4).map(|i| a[i] - b[i]).collect();
    norm(&d) / norm(b)
}

#[test]
fn rk4_agrees_with_dormand_prince_on_one_second() {
    for model in [Model::M1, Model::M2] {
        let r = reference(model);
        let e = rel_err(&rk4_final(model, 200), &r);
        eprintln!("{model:?}: RK4 (200 steps/beat) vs DP5 after 1 s: {e:e}");
        assert!(e < 1e-6, "{model:?}: {e:e}");
    }
}

#[test]
fn halving_the_rk4_step_shrinks_the_error_16_fold() {
    let r = reference(Model::M1);
    for (n1, n2) in [(100, 200), (200, 400)] {
        let e1 = rel_err(&rk4_final(Model::M1, n1), &r);
        let e2 = rel_err(&rk4_final(Model::M1, n2), &r);
        let ratio = e1 / e2;
        eprintln!("RK4 error {n1} → {n2} steps/beat: {e1:e} → {e2:e}, ratio {ratio:.1}");
        assert!((13.0..20.0).contains(&ratio), "ratio {ratio}");
    }
}

#[test]
fn dormand_prince_is_fifth_order_on_an_exact_solution() {
    // ẋ = −x + sin t has x = (sin t − cos t)/2 + C e^{−t}; an outside check of the tableau.
    let f = |t: f64, x: &[f64; 1]| [-x[0] + t.sin()];
    let exact = |t: f64| 0.5 * (t.sin() - t.cos()) + 1.5 * (-t).exp();
    let tol = Tolerance { rtol: 1e-11, atol: 1e-12, max_step: 0.5, max_steps: 100_000 };
    let (x, _) = dopri5(&f, 0.0, &[1.0], 10.0, tol).unwrap();
    assert!((x[0] - exact(10.0)).abs() < 1e-9);
}
