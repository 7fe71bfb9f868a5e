//! LQ servo and closed-loop scenarios.

use hawkmoth::control::care::solve_care;
use hawkmoth::control::design::{best_for_crossover, design_for_crossover, envelope_settling_time};
use hawkmoth::control::loops::{input_crossover, settling_time};
use hawkmoth::control::{design_servo, Weights};
use hawkmoth::flight::fidelity::Fidelity;
use hawkmoth::flight::run::run_closed_loop;
use hawkmoth::flight::scenario::{ControlLimits, Scenario};
use hawkmoth::model::dynamics::Model;
use hawkmoth::model::params::Params;
use hawkmoth::Error;
use hawkmoth::{flight::summary::survived, vehicle::spec::flown};
use nalgebra::DMatrix;
use proptest::prelude::*;

#[test]
fn vehicle_riccati_is_solved_to_round_off_and_stabilises() {
    for model in [Model::M1, Model::M2] {
        let f = flown(Params::default(), model).unwrap();
        let d = design_servo(&f.linear, &Weights::default()).unwrap();
        assert!(d.riccati_residual < 1e-12, "{model:?}: {}", d.riccati_residual);
        assert!(d.closed_loop_poles.iter().all(|p| p.re < 0.0));
        assert!(settling_time(&d).is_some());
    }
}

#[test]
fn bad_weights_are_typed_errors() {
    let f = flown(Params::default(), Model::M1).unwrap();
    let mut w = Weights::default();
    w.q[3] = -1.0;
    assert!(matches!(design_servo(&f.linear, &w), Err(Error::BadWeight { name: "Q", index: 3, .. })));
    let mut w = Weights::default();
    w.r[1] = 0.0;
    assert!(matches!(design_servo(&f.linear, &w), Err(Error::BadWeight { name: "R", index: 1, .. })));
    let mut w = Weights::default();
    w.q[0] = f64::NAN;
    assert!(design_servo(&f.linear, &w).is_err());
    assert!(Weights::from_slices(&[1.0; 6], &[1.0; 3]).is_err());
    assert!(Weights::from_slices(&[1.0; 7], &[1.0; 4]).is_err());
}

/// The design-family search is well-posed: the same vehicle to sixteen digits gives the same design to the
/// digits the report prints. Model 2 at 33.152 rad/s (Table 5.1), where a local search on the step
/// response's settling time returned min ζ 0.609 or 0.630 with the body mass one unit in the last place
/// apart; the body mass, the hinge offset and the pitch inertia each ±1 ulp and ±1e-9 relative.
#[test]
fn a_design_family_member_is_a_function_of_the_model_to_its_printed_digits() {
    let base = Params::default();
    let mut vehicles = vec![base];
    let ulp = |v: f64, up: bool| f64::from_bits(if up { v.to_bits() + 1 } else { v.to_bits() - 1 });
    for up in [false, true] {
        let mut p = base;
        p.vehicle.body_mass = ulp(base.vehicle.body_mass, up);
        vehicles.push(p);
        let mut p = base;
        p.vehicle.hinge_offset = ulp(base.vehicle.hinge_offset, up);
        vehicles.push(p);
        let mut p = base;
        p.vehicle.body_inertia_y = ulp(base.vehicle.body_inertia_y, up);
        vehicles.push(p);
    }
    for rel in [1e-9, -1e-9] {
        let mut p = base;
        p.vehicle.body_mass *= 1.0 + rel;
        vehicles.push(p);
        let mut p = base;
        p.vehicle.hinge_offset *= 1.0 + rel;
        vehicles.push(p);
        let mut p = base;
        p.vehicle.body_inertia_y *= 1.0 + rel;
        vehicles.push(p);
    }
    let printed: Vec<(String, String)> = vehicles
        .iter()
        .map(|p| {
            let f = flown(*p, Model::M2).unwrap();
            let d = best_for_crossover(&f.linear, &Weights::default(), 33.152).unwrap();
            (format!("{:.3}", d.min_damping()), format!("{:.3}", envelope_settling_time(&d)))
        })
        .collect();
    assert!(printed.iter().all(|x| *x == printed[0]), "{printed:?}");
    // The global optimum an independent global search found there (min ζ 0.647), not a local one.
    assert_eq!(printed[0].0, "0.647");
}

#[test]
fn design_families_meet_their_crossover_or_refuse() {
    let f = flown(Params::default(), Model::M1).unwrap();
    let d = design_for_crossover(&f.linear, &Weights::default(), 42.0, 0.5).unwrap();
    let wc = input_crossover(&d).unwrap();
    assert!((wc / 42.0 - 1.0).abs() < 0.01, "{wc}");
    assert!(d.min_damping() >= 0.5);
    // Table 5.1: better damping at higher crossover.
    let d2 = design_for_crossover(&f.linear, &Weights::default(), 32.0, 0.5).unwrap();
    assert!(d.min_damping() > d2.min_damping());
    for bad in [0.0, -5.0, f64::NAN, 1e9] {
        assert!(
            matches!(design_for_crossover(&f.linear, &Weights::default(), bad, 0.5), Err(Error::Unreachable(_))),
            "{bad}"
        );
    }
    // Below ~30 rad/s the thesis finds no well-damped design either.
    assert!(matches!(design_for_crossover(&f.linear, &Weights::default(), 20.0, 0.5), Err(Error::Unreachable(_))));
}

fn hover_run(fid: Fidelity, refs: [f64; 3]) -> hawkmoth::flight::scenario::ClosedLoopRun {
    let f = flown(Params::default(), Model::M1).unwrap();
    let d = design_servo(&f.linear, &Weights::default()).unwrap();
    run_closed_loop(fid, &f.avg, &f.linear, &d, &Scenario::step(refs, 5.0)).unwrap()
}

#[test]
fn periodic_model_1_follows_half_a_metre_per_second_in_u_and_w() {
    for refs in [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0]] {
        let run = hover_run(Fidelity::Periodic, refs);
        assert!(run.diverged.is_none());
        assert!(survived(&run, &refs), "{refs:?}: final mean {:?}", run.final_mean);
        // No wing-beat-scale instability: the ripple of q in the last beat is no larger than early on.
        let per_beat = 10; // 100 steps per beat, every 10th kept
        let ripple = |beat: usize| {
            let s = &run.samples[beat * per_beat..(beat + 1) * per_beat];
            s.iter().map(|x| x.x[3]).fold(f64::MIN, f64::max) - s.iter().map(|x| x.x[3]).fold(f64::MAX, f64::min)
        };
        let n = run.samples.len() / per_beat;
        assert!(ripple(n - 1) < 1.5 * ripple(30), "ripple {} vs {}", ripple(n - 1), ripple(30));
        assert!(run.samples.iter().all(|s| s.x.iter().chain(s.u.iter()).all(|v| v.is_finite())));
    }
}

#[test]
fn linear_averaged_and_periodic_responses_overlay() {
    let refs = [0.5, 0.0, 0.0];
    let (l, a, p) =
        (hover_run(Fidelity::Linear, refs), hover_run(Fidelity::Averaged, refs), hover_run(Fidelity::Periodic, refs));
    // All three sample the same instants.
    assert_eq!(l.samples.len(), p.samples.len());
    assert_eq!(a.samples.len(), p.samples.len());
    for t in [0.5, 1.0, 2.0, 4.0] {
        let at = |r: &hawkmoth::flight::scenario::ClosedLoopRun| {
            let k = r.samples.iter().position(|s| s.t >= t - 1e-9).unwrap();
            // beat mean around t for the periodic one (10 samples per beat)
            let w = &r.samples[k - 5..k + 5];
            w.iter().map(|s| s.x[0]).sum::<f64>() / 10.0
        };
        let (ul, ua, up) = (at(&l), at(&a), at(&p));
        assert!((ul - ua).abs() < 0.01, "t={t}: linear {ul} averaged {ua}");
        assert!((ua - up).abs() < 0.06, "t={t}: averaged {ua} periodic {up}");
    }
}

#[test]
fn a_hopeless_command_is_reported_not_written_as_nan() {
    let f = flown(Params::default(), Model::M1).unwrap();
    let d = design_servo(&f.linear, &Weights::default()).unwrap();
    let refs = [0.0, 3.0, 0.0];
    let run = run_closed_loop(Fidelity::Periodic, &f.avg, &f.linear, &d, &Scenario::step(refs, 5.0)).unwrap();
    assert!(!survived(&run, &refs));
    assert!(run.samples.iter().all(|s| s.x.iter().chain(s.u.iter()).all(|v| v.is_finite())));
    if let Some(Error::Diverged { time, state }) = &run.diverged {
        assert!(*time < 5.0 && state.len() == 4);
    }
    // The commands hit their limits on the way, and the run says so.
    assert!(run.saturation.iter().any(|s| s.first.is_some()), "{:?}", run.saturation);
}

#[test]
fn commands_stay_inside_their_limits() {
    let f = flown(Params::default(), Model::M1).unwrap();
    let d = design_servo(&f.linear, &Weights::default()).unwrap();
    let lim = ControlLimits::default();
    let s = Scenario { limits: lim, ..Scenario::step([1.5, 0.0, 0.0], 3.0) };
    let run = run_closed_loop(Fidelity::Averaged, &f.avg, &f.linear, &d, &s).unwrap();
    let op = d.plant.operating_point.controls;
    for smp in &run.samples {
        for i in 0..3 {
            let v = op[i] + smp.u[i];
            assert!(v >= lim.lower[i] - 1e-12 && v <= lim.upper[i] + 1e-12);
        }
    }
    assert!(run.saturation[1].first.is_some(), "alpha_m must saturate for a 1.5 m/s climb");
}

#[test]
fn bad_scenarios_are_refused() {
    let f = flown(Params::default(), Model::M1).unwrap();
    let d = design_servo(&f.linear, &Weights::default()).unwrap();
    for s in [
        Scenario::step([f64::NAN, 0.0, 0.0], 1.0),
        Scenario::step([0.0, 0.0, 0.0], 0.0),
        Scenario::step([0.0, 0.0, 0.0], 1e9),
        Scenario { steps_per_beat: 2, ..Scenario::step([0.1, 0.0, 0.0], 1.0) },
    ] {
        assert!(matches!(
            run_closed_loop(Fidelity::Periodic, &f.avg, &f.linear, &d, &s),
            Err(Error::BadSetting { .. })
        ));
    }
}

fn random_system(n: usize, m: usize, seed: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_fn(n, n, |i, j| seed[(i * n + j) % seed.len()] * if i == j { 1.0 } else { 0.7 });
    let b = DMatrix::from_fn(n, m, |i, j| seed[(3 * i + 5 * j + 1) % seed.len()] + if i == j { 1.0 } else { 0.0 });
    (a, b)
}

/// `σ_min / σ_max` of the controllability matrix `[B, AB, …, Aⁿ⁻¹B]`.
fn controllability_ratio(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let (n, m) = b.shape();
    let mut ctrb = DMatrix::zeros(n, n * m);
    let mut ak = DMatrix::identity(n, n);
    for k in 0..n {
        ctrb.view_mut((0, k * m), (n, m)).copy_from(&(&ak * b));
        ak = a * ak;
    }
    let sv = ctrb.svd(false, false).singular_values;
    sv.min() / sv.max()
}

/// A draw the property test once found (controllability ratio 8.9e-6): scipy's `solve_continuous_are` leaves a
/// relative residual of 2e-7 on it and Newton defect correction does not improve that. Our solver must say so
/// with a typed error rather than return an inaccurate gain.
#[test]
fn nearly_uncontrollable_systems_are_refused() {
    let mut seed = vec![
        -0.8038159613467258,
        -1.2368314163342087,
        0.0,
        -1.2197152655032728,
        -1.5675806581562648,
        -1.16260267613775,
        2.6156923888381978,
        -2.775358400142201,
        -2.1341532621040558,
        -2.3888460794624713,
        -2.5132676966669045,
        1.547066924710739,
        -2.7906268667367904,
        -2.5881330800563656,
        0.4830912226725062,
        -2.1860911857508545,
        -2.034891456868978,
        -2.1746417501954274,
        2.780186259843756,
        -2.739594398577602,
        1.0887146306923954,
        -2.0773819324993417,
        1.513702771550315,
        -0.7237008798677345,
        2.2179780784545455,
    ];
    seed.resize(40, 0.0);
    let (a, b) = random_system(5, 1, &seed);
    assert!(controllability_ratio(&a, &b) < 1e-5);
    let eye = DMatrix::identity(5, 5) * 0.01;
    match solve_care(&a, &b, &eye, &(DMatrix::identity(1, 1) * 0.01)) {
        Err(Error::NoStabilizingSolution { reason }) => assert!(reason.contains("residual"), "{reason}"),
        other => panic!("expected a refusal, got {other:?}"),
    }
}

proptest! {
    // A quarter of the draws are rejected as ill-conditioned; allow that many rejects for long runs.
    #![proptest_config(ProptestConfig { max_global_rejects: 1 << 16, ..ProptestConfig::with_cases(64) })]
    /// Random controllable systems (controllability ratio above 1e-2): solved, stabilising and symmetric, to the
    /// solver's accepted residual of 1e-8. The residual's floor grows with ‖X‖: on the worst draw found
    /// (‖X‖ = 8.7e5, Q/R = 8.6e3) ours is 3.1e-9 and scipy's `solve_continuous_are` 3.3e-9.
    #[test]
    fn random_stabilisable_systems(n in 1usize..6, m in 1usize..3, seed in proptest::collection::vec(-3.0f64..3.0, 40), q in 0.01f64..100.0, r in 0.01f64..100.0) {
        let (a, b) = random_system(n, m, &seed);
        prop_assume!(controllability_ratio(&a, &b) > 1e-2);
        let s = solve_care(&a, &b, &(DMatrix::identity(n, n) * q), &(DMatrix::identity(m, m) * r)).unwrap();
        prop_assert!(s.residual < 1e-8, "residual {}", s.residual);
        prop_assert!(s.closed_loop.iter().all(|(re, _)| *re < 0.0));
        prop_assert!((&s.x - s.x.transpose()).norm() < 1e-9 * s.x.norm().max(1.0));
    }

    /// Any draw, however badly conditioned: either a checked solution (residual below the solver's 1e-8,
    /// stabilising) or a typed refusal, never an unchecked gain.
    #[test]
    fn any_system_is_solved_or_refused(n in 1usize..6, m in 1usize..3, seed in proptest::collection::vec(-3.0f64..3.0, 40), q in 0.01f64..100.0, r in 0.01f64..100.0) {
        let (a, b) = random_system(n, m, &seed);
        match solve_care(&a, &b, &(DMatrix::identity(n, n) * q), &(DMatrix::identity(m, m) * r)) {
            Ok(s) => {
                prop_assert!(s.residual < 1e-8, "residual {}", s.residual);
                prop_assert!(s.closed_loop.iter().all(|(re, _)| *re < 0.0));
            }
            Err(e) => prop_assert!(matches!(e, Error::NoStabilizingSolution { .. }), "{e:?}"),
        }
    }
}
