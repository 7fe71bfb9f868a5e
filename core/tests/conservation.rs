//! Model 2's inertial coupling conserves momentum: aerodynamics and gravity off, the wings flap, and the
//! linear momentum of body plus wings and the angular momentum about the system's centre of mass stay
//! constant to integrator accuracy over 100 wing beats.

mod common;
use hawkmoth::integrate::rk4::rk4_step;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;

fn drift(steps_per_beat: usize, beats: usize) -> (f64, f64, f64, f64) {
    let mut p = Params::default();
    p.set("gravity", 0.0).unwrap();
    // Offsets make the stroke asymmetric, so nothing cancels by symmetry.
    p.stroke.flap_offset = 0.2;
    p.stroke.pitch_offset = -0.1;
    let plant = Plant::new(p, Model::M2).unwrap().without_aero();
    let c = p.stroke.controls();
    let mut x = [0.3, -0.2, 1.4, 3.0];
    let h = plant.period() / steps_per_beat as f64;
    let (p0, h0) = plant.momentum(0.0, &x, &c);
    let (mut dp, mut dh) = (0.0f64, 0.0f64);
    for k in 0..steps_per_beat * beats {
        let t = k as f64 * h;
        x = rk4_step(&|t, x| plant.rhs(t, x, &c), t, &x, h);
        let (pk, hk) = plant.momentum(t + h, &x, &c);
        dp = dp.max(((pk[0] - p0[0]).powi(2) + (pk[1] - p0[1]).powi(2)).sqrt());
        dh = dh.max((hk - h0).abs());
    }
    (dp, (p0[0].powi(2) + p0[1].powi(2)).sqrt(), dh, h0.abs())
}

#[test]
fn linear_and_angular_momentum_are_conserved_over_100_beats() {
    let (dp, p0, dh, h0) = drift(400, 100);
    eprintln!("100 beats, 400 steps/beat: |dP|/|P| = {:e}, |dH|/|H| = {:e}", dp / p0, dh / h0);
    // RK4 at 400 steps per beat is accurate to ~1e-7 here; the next test shows the drift is its error.
    assert!(dp / p0 < 1e-6, "linear momentum drift {:e}", dp / p0);
    assert!(dh / h0 < 1e-6, "angular momentum drift {:e}", dh / h0);
}

#[test]
fn momentum_drift_is_integrator_error() {
    // The drift shrinks like h⁴ when the step halves: it is RK4's truncation error, not a modelling one.
    let (dp1, _, dh1, _) = drift(100, 10);
    let (dp2, _, dh2, _) = drift(200, 10);
    eprintln!("halving the step: P drift ratio {:.1}, H drift ratio {:.1}", dp1 / dp2, dh1 / dh2);
    assert!(dp1 / dp2 > 10.0 && dh1 / dh2 > 10.0, "ratios {} {}", dp1 / dp2, dh1 / dh2);
}

#[test]
fn a_wrong_coupling_would_be_caught() {
    // Model 1 ignores the wing inertia: measured with the Model 2 momentum (wings with mass), the same
    // flapping would not conserve it. Here Model 2's momentum is measured along a Model 1 trajectory.
    let mut p = Params::default();
    p.set("gravity", 0.0).unwrap();
    let m1 = Plant::new(p, Model::M1).unwrap().without_aero();
    let m2 = Plant::new(p, Model::M2).unwrap().without_aero();
    let c = p.stroke.controls();
    let mut x = [0.3, -0.2, 1.4, 3.0];
    let h = m1.period() / 200.0;
    let (p0, _) = m2.momentum(0.0, &x, &c);
    let mut worst = 0.0f64;
    for k in 0..200 {
        x = rk4_step(&|t, x| m1.rhs(t, x, &c), k as f64 * h, &x, h);
        let (pk, _) = m2.momentum((k + 1) as f64 * h, &x, &c);
        worst = worst.max((pk[0] - p0[0]).abs() + (pk[1] - p0[1]).abs());
    }
    assert!(worst / (p0[0].abs() + p0[1].abs()) > 1e-3);
}
