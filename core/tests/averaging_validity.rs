//! The periodic model started at the averaged trim follows the averaged model, with an error of order
//! 1/ω; second-order averaging is one order more accurate than first order.

mod common;
use common::*;
use hawkmoth::analysis::averaging::{Averaged, Order, SecondOrderQuadrature};
use hawkmoth::analysis::trim::trim;
use hawkmoth::integrate::sampled::{integrate, SimSettings};
use hawkmoth::model::dynamics::Model;

/// Over the first 0.2 s: the largest deviation of each state's wing-beat means of the periodic
/// trajectory from the averaged trajectory at the beat midpoints, and each state's ripple (peak-to-peak
/// within the first beat), which is the O(1/ω) scale of the periodic solution about its mean.
fn tracking(model: Model) -> ([f64; 4], [f64; 4]) {
    let avg = Averaged::first(plant(model));
    let t = trim(&avg, 0.0).unwrap();
    let period = avg.plant().period();
    let spb = 200;
    let beats = (0.2 / period).round() as usize;
    let s = SimSettings { duration: beats as f64 * period, steps_per_beat: spb, decimate: 1 };
    let x0 = avg.periodic_start(&t.state, &t.controls).unwrap();
    let per = integrate(|tt: f64, x: &[f64; 4]| avg.plant().rhs(tt, x, &t.controls), &x0, period, &s).unwrap();
    let av = integrate(
        |_: f64, x: &[f64; 4]| avg.rhs(x, &t.controls),
        &t.state,
        period,
        &SimSettings { decimate: spb / 2, ..s },
    )
    .unwrap();
    assert!(per.diverged.is_none() && av.diverged.is_none());
    let mut err = [0.0f64; 4];
    for b in 0..beats {
        let chunk = &per.samples[b * spb..b * spb + spb];
        for i in 0..4 {
            let mean = chunk.iter().map(|s| s.x[i]).sum::<f64>() / spb as f64;
            err[i] = err[i].max((mean - av.samples[2 * b + 1].x[i]).abs());
        }
    }
    let first = &per.samples[..spb];
    let ripple = std::array::from_fn(|i| {
        let (lo, hi) = first.iter().fold((f64::MAX, f64::MIN), |(l, h), s| (l.min(s.x[i]), h.max(s.x[i])));
        hi - lo
    });
    (err, ripple)
}

#[test]
fn periodic_beat_means_follow_the_averaged_model_within_the_wing_beat_ripple() {
    // Model 1 only: Model 2's first-order averaged trim does not hold the periodic Model 2 aloft (its
    // beat-mean u sinks at ~1.5 m/s², see docs/model.md, "Where first-order averaging fails").
    for model in [Model::M1] {
        let (err, ripple) = tracking(model);
        eprintln!("{model:?}: beat-mean error over 0.2 s {err:?}, ripple {ripple:?}");
        for i in 0..4 {
            assert!(
                err[i] < ripple[i],
                "{model:?}: state {i}: error {} exceeds the O(1/ω) ripple {}",
                err[i],
                ripple[i]
            );
        }
    }
}

/// ẋ = A(t) x with A = A0 + A1 cos ωt + A2 sin ωt at frequency `omega`: its period, the monodromy matrix by
/// fine RK4 (accurate far beyond the averaging errors), and the generators of order one and two from `terms`
/// (`g₁`, `g₂` of the field and its Jacobian `A(t)` at each unit vector).
fn linear_periodic_system(
    omega: f64,
    terms: impl Fn(
        &SecondOrderQuadrature,
        &dyn Fn(f64, &[f64; 4]) -> [f64; 4],
        &dyn Fn(f64) -> [[f64; 4]; 4],
        &[f64; 4],
    ) -> ([f64; 4], [f64; 4]),
) -> (f64, nalgebra::Matrix4<f64>, nalgebra::Matrix4<f64>, nalgebra::Matrix4<f64>) {
    let a0 = [[-0.5, 1.0, 0.0, 0.2], [0.3, -1.0, 0.5, 0.0], [0.0, 0.2, -0.3, 1.0], [0.1, 0.0, -0.4, -0.2]];
    let a1 = [[0.0, 2.0, 0.0, 1.0], [-1.0, 0.5, 0.0, 0.0], [0.5, 0.0, 1.0, -1.0], [0.0, 1.5, 0.0, 0.3]];
    let a2 = [[1.0, 0.0, -1.0, 0.0], [0.0, 0.0, 2.0, 0.5], [0.0, -1.5, 0.0, 0.0], [1.0, 0.0, 0.5, -1.0]];
    let period = std::f64::consts::TAU / omega;
    let a = |t: f64| -> [[f64; 4]; 4] {
        let (s, c) = (omega * t).sin_cos();
        std::array::from_fn(|i| std::array::from_fn(|j| a0[i][j] + a1[i][j] * c + a2[i][j] * s))
    };
    let field = |t: f64, x: &[f64; 4]| -> [f64; 4] {
        let m = a(t);
        std::array::from_fn(|i| (0..4).map(|j| m[i][j] * x[j]).sum())
    };
    let q = SecondOrderQuadrature::new(period, 64).unwrap();
    let (mut mono, mut gen1, mut gen2) =
        (nalgebra::Matrix4::zeros(), nalgebra::Matrix4::zeros(), nalgebra::Matrix4::zeros());
    for j in 0..4 {
        let mut e = [0.0; 4];
        e[j] = 1.0;
        let n = 4000;
        let h = period / n as f64;
        let mut x = e;
        for k in 0..n {
            x = hawkmoth::integrate::rk4::rk4_step(&field, k as f64 * h, &x, h);
        }
        let (g1, g2) = terms(&q, &field, &a, &e);
        for i in 0..4 {
            mono[(i, j)] = x[i];
            gen1[(i, j)] = g1[i];
            gen2[(i, j)] = g1[i] + g2[i];
        }
    }
    (period, mono, gen1, gen2)
}

/// Stroboscopic averaging of order k matches the monodromy matrix with error O(T^{k+1}).
#[test]
fn second_order_averaging_is_an_order_more_accurate_on_a_linear_periodic_system() {
    let errors = |omega: f64| -> (f64, f64) {
        let (period, mono, gen1, gen2) = linear_periodic_system(omega, |q, f, _, e| q.terms(f, e));
        ((mono - (gen1 * period).exp()).norm(), (mono - (gen2 * period).exp()).norm())
    };
    let (f1, s1) = errors(20.0);
    let (f2, s2) = errors(40.0);
    eprintln!("first order: {f1:e} → {f2:e} ({:.1}×); second order: {s1:e} → {s2:e} ({:.1}×)", f1 / f2, s1 / s2);
    assert!((3.0..5.0).contains(&(f1 / f2)), "first-order error must fall like T²");
    assert!(s1 / s2 > 6.5, "second-order error must fall like T³");
    assert!(s1 < f1 / 5.0);
}

/// The same system in the zero-mean gauge: there the averaged state is the beat mean, so the monodromy
/// matrix is the averaged flow only up to a change of coordinates; its similarity invariants (the traces of
/// its powers, i.e. the Floquet multipliers) must still match to one order more than first order.
#[test]
fn second_order_averaging_in_the_mean_gauge_is_an_order_more_accurate_on_a_linear_periodic_system() {
    let invariants = |m: nalgebra::Matrix4<f64>| -> [f64; 4] {
        let mut p = m;
        std::array::from_fn(|k| {
            if k > 0 {
                p *= m;
            }
            p.trace()
        })
    };
    let errors = |omega: f64| -> (f64, f64) {
        let (period, mono, gen1, gen2) =
            linear_periodic_system(omega, |q, f, a, e| q.terms_mean_gauge(f, |t, _| a(t), e));
        let diff = |g: nalgebra::Matrix4<f64>| {
            let (x, y) = (invariants(mono), invariants((g * period).exp()));
            (0..4).map(|k| (x[k] - y[k]).abs()).fold(0.0, f64::max)
        };
        (diff(gen1), diff(gen2))
    };
    // At ω = 20–80 the invariants' errors still cross zero; from 160 rad/s on they are asymptotic.
    let (f1, s1) = errors(160.0);
    let (f2, s2) = errors(320.0);
    eprintln!("mean gauge, multiplier invariants: first order {f1:e} → {f2:e} ({:.1}×); second order {s1:e} → {s2:e} ({:.1}×)", f1 / f2, s1 / s2);
    assert!(f1 / f2 > 3.0, "first-order error must fall at least like T²");
    assert!(s1 / s2 > 10.0, "second-order error must fall faster, like T⁴ here");
    assert!(s2 < f2 / 5.0);
}

#[test]
fn second_order_hover_trim_and_poles_stay_close_to_first_order() {
    let p = plant(Model::M1);
    let a1 = Averaged::first(p.clone());
    let a2 = Averaged::with_default_nodes(p, Order::Second);
    let (t1, t2) = (trim(&a1, 0.0).unwrap(), trim(&a2, 0.0).unwrap());
    let (p1, p2) = (
        hawkmoth::analysis::linearize::linearize(&a1, &t1).poles().unwrap(),
        hawkmoth::analysis::linearize::linearize(&a2, &t2).poles().unwrap(),
    );
    for (x, y) in p1.iter().zip(p2.iter()) {
        assert!(rel(y.wn, x.wn) < 0.2, "{p1:?} vs {p2:?}");
    }
    assert!(rel(t2.controls[1], t1.controls[1]) < 0.1);
}

/// Second order in the stroboscopic gauge trims to an equilibrium: its averaged state (the state at
/// mid-downstroke) is free, all four rows of the averaged field vanish (with the state held at hover, as
/// the trim was posed before, the pitch row does not), and the beat mean of the orbit it stands for is
/// the hover. Model 1's controls agree with an independent implementation's (0.058°, 27.309°, −0.0005°).
#[test]
fn the_stroboscopic_second_order_trim_is_an_equilibrium_whose_beat_mean_is_hover() {
    let a2 = Averaged::with_default_nodes(plant(Model::M1), Order::Second);
    let t = trim(&a2, 0.0).unwrap();
    let g = a2.rhs(&t.state, &t.controls);
    assert!(g.iter().all(|v| v.abs() < 1e-7), "{g:?}");
    let held = [0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];
    assert!(a2.rhs(&held, &t.controls)[2].abs() > 1.0, "at the hover state itself the pitch row does not vanish");
    let m = a2.beat_mean(&t.state, &t.controls);
    for i in 0..3 {
        assert!((m[i] - held[i]).abs() < 1e-9, "{m:?}");
    }
    let deg = t.controls.map(f64::to_degrees);
    for (ours, theirs) in deg.iter().zip([0.058, 27.309, -0.0005]) {
        assert!((ours - theirs).abs() < 1e-3, "{deg:?}");
    }
}
