//! Flying the real vehicle: Model 2 with its 47 mg wings on its time-periodic model, about the exact
//! hover, with feedback that keeps the wing-beat ripple out of the loop; the discrete Riccati solver;
//! closed-loop Floquet multipliers against time-domain runs.

mod common;
use common::*;
use hawkmoth::control::design::match_crossover;
use hawkmoth::control::{solve_dare, Weights};
use hawkmoth::flight::hover::{closed_loop_floquet, design_hover, fly, Feedback, HoverController};
use hawkmoth::flight::scenario::ClosedLoopRun;
use hawkmoth::flight::scenario::Scenario;
use hawkmoth::model::dynamics::Model;
use hawkmoth::vehicle::spec::flown;
use nalgebra::DMatrix;

fn controller(model: Model, fb: Feedback) -> HoverController {
    design_hover(&plant(model), &Weights::default(), fb, 100).unwrap()
}

fn run(flown_model: Model, c: &HoverController, refs: [f64; 3], seconds: f64) -> ClosedLoopRun {
    let p = plant(flown_model);
    fly(&p, c, &Scenario::step(refs, seconds)).unwrap()
}

/// Beat mean of `[u, w, θ]` deviations over the last 10 beats.
fn tail(r: &ClosedLoopRun) -> [f64; 4] {
    r.final_beat_mean(plant(Model::M2).period(), 10).unwrap()
}

#[test]
fn dare_matches_the_scalar_closed_form_and_stabilises_random_systems() {
    // x = a²x − a²b²x²/(r + b²x) + q  ⇔  b²x² + (r − a²r − qb²)x − qr = 0.
    let (a, b, q, r) = (1.3, 0.7, 2.0, 0.5);
    let s = solve_dare(
        &DMatrix::from_element(1, 1, a),
        &DMatrix::from_element(1, 1, b),
        &DMatrix::from_element(1, 1, q),
        &DMatrix::from_element(1, 1, r),
    )
    .unwrap();
    let (qa, qb, qc) = (b * b, r - a * a * r - q * b * b, -q * r);
    let exact = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
    assert!(rel(s.x[(0, 0)], exact) < 1e-12, "{} vs {exact}", s.x[(0, 0)]);
    // Random unstable 5-state, 2-input systems: the residual is small and A − BK is Schur.
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for _ in 0..20 {
        let a = DMatrix::from_fn(5, 5, |_, _| 1.2 * rnd());
        let b = DMatrix::from_fn(5, 2, |_, _| rnd());
        let s = solve_dare(&a, &b, &DMatrix::identity(5, 5), &DMatrix::identity(2, 2)).unwrap();
        assert!(s.residual < 1e-10, "{}", s.residual);
        assert!(s.closed_loop.iter().all(|&(re, im)| re.hypot(im) < 1.0));
    }
    // An uncontrollable unstable mode is refused with a typed error, not a wrong answer.
    let a = DMatrix::from_row_slice(2, 2, &[1.5, 0.0, 0.0, 0.5]);
    let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
    assert!(solve_dare(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(1, 1)).is_err());
}

#[test]
fn model_2_hovers_and_follows_steps_with_both_beat_synchronous_feedbacks() {
    for fb in [Feedback::BeatMap, Feedback::BeatMean] {
        let c = controller(Model::M2, fb);
        let still = tail(&run(Model::M2, &c, [0.0; 3], 5.0));
        eprintln!("{} hover: beat-mean {still:?}", fb.name());
        assert!(still[0].abs() < 1e-3 && still[1].abs() < 1e-3, "{} {still:?}", fb.name());
        // Horizontal ±0.3 m/s, descent 0.3 m/s, and a climb of 0.05 m/s inside the three-control envelope.
        for refs in [[0.0, 0.3, 0.0], [0.0, -0.3, 0.0], [-0.3, 0.0, 0.0], [0.05, 0.0, 0.0]] {
            let r = run(Model::M2, &c, refs, 5.0);
            let m = tail(&r);
            eprintln!("{} {refs:?}: beat-mean {m:?}", fb.name());
            assert!(r.diverged.is_none());
            assert!(r.saturation.iter().all(|s| s.first.is_none()), "{} {refs:?} {:?}", fb.name(), r.saturation);
            for i in 0..2 {
                let tol = if refs[i] != 0.0 { 0.1 * refs[i].abs() } else { 0.01 };
                assert!((m[i] - refs[i]).abs() <= tol, "{} {refs:?}: {m:?}", fb.name());
            }
        }
    }
}

#[test]
fn a_climb_beyond_the_envelope_saturates_at_the_lift_peak_instead_of_tumbling() {
    let c = controller(Model::M2, Feedback::BeatMap);
    let r = run(Model::M2, &c, [0.3, 0.0, 0.0], 5.0);
    let m = tail(&r);
    eprintln!("climb 0.3 m/s: beat-mean {m:?}, lift peak {:?}", c.lift_peak);
    assert!(r.diverged.is_none());
    assert!(r.saturation[1].first.is_some(), "alpha_m should sit on its lift-peak limit");
    assert!((c.limits.upper[1] - c.lift_peak.alpha_m).abs() < 1e-12);
    // It climbs at the fastest steady climb, upright.
    assert!(rel(m[0], c.lift_peak.climb_speed) < 0.1, "{} vs {}", m[0], c.lift_peak.climb_speed);
    assert!(m[2].abs() < 0.02 && m[1].abs() < 0.02, "{m:?}");
}

#[test]
fn the_thesis_continuous_servo_cannot_hold_model_2_because_the_ripple_saturates_alpha_m() {
    let c = controller(Model::M2, Feedback::Continuous);
    let r = run(Model::M2, &c, [0.0; 3], 5.0);
    let m = tail(&r);
    eprintln!("continuous on M2: beat-mean {m:?}, saturation {:?}", r.saturation);
    assert!(r.saturation[1].first.is_some());
    assert!(m[0] < -0.05, "{m:?}");
}

#[test]
fn the_model_1_beat_map_controller_holds_model_2() {
    for fb in [Feedback::BeatMap, Feedback::BeatMean] {
        let c = controller(Model::M1, fb);
        let r = run(Model::M2, &c, [0.0, 0.1, 0.0], 10.0);
        let m = tail(&r);
        eprintln!("M1 {} on M2, w 0.1: {m:?}", fb.name());
        assert!(r.diverged.is_none() && r.saturation.iter().all(|s| s.first.is_none()));
        assert!((m[1] - 0.1).abs() < 0.01 && m[0].abs() < 2e-3, "{m:?}");
    }
}

#[test]
fn beat_map_closed_loop_multipliers_equal_the_discrete_design_and_time_domain_runs_agree() {
    let p = plant(Model::M2);
    let c = controller(Model::M2, Feedback::BeatMap);
    let f = closed_loop_floquet(&p, &c).unwrap();
    // Differences of the simulated closed loop against the eigenvalues of the DARE's A − BK.
    assert!((f.spectral_radius - c.beat.multipliers[0].0.hypot(c.beat.multipliers[0].1)).abs() < 1e-6);
    assert!(f.spectral_radius < 1.0);
    // The beat-mean loop: stable below its Floquet limit, lost past it.
    let averaged = flown(*p.params(), Model::M2).unwrap();
    let mut seen = [false; 2];
    for wc in [126.0, 250.0] {
        let d = match_crossover(&averaged.linear, &Weights::default(), wc).unwrap();
        let cb = c.redesign(&d.weights, Feedback::BeatMean).unwrap();
        let rho = closed_loop_floquet(&p, &cb).unwrap().spectral_radius;
        let mut start = c.hover.map.start;
        start[1] += 0.01;
        let r = fly(&p, &cb, &Scenario { start: Some(start), ..Scenario::step([0.0; 3], 10.0) }).unwrap();
        let m = r.final_beat_mean(p.period(), 10).unwrap();
        let held = r.diverged.is_none() && m[0].abs() < 1e-3 && m[1].abs() < 1e-3;
        eprintln!("beat-mean at {wc} rad/s: rho {rho:.4}, held {held}, {m:?}");
        assert_eq!(held, rho < 1.0, "wc {wc}: rho {rho}, run {m:?}");
        seen[usize::from(rho < 1.0)] = true;
    }
    assert!(seen[0] && seen[1], "one design on each side of the Floquet limit");
}

#[test]
fn with_the_flap_amplitude_as_a_fourth_control_model_2_climbs_at_0_3_m_s() {
    let p = plant(Model::M2);
    let c = controller(Model::M2, Feedback::BeatMapAmplitude);
    let r = run(Model::M2, &c, [0.3, 0.0, 0.0], 5.0);
    let m = tail(&r);
    let last = r.samples.last().unwrap().d_phi_m.unwrap();
    eprintln!("amplitude servo, climb 0.3: {m:?}, d_phi_m {:.2} deg", last.to_degrees());
    assert!(r.diverged.is_none() && r.saturation.iter().all(|s| s.first.is_none()));
    assert!(r.amplitude_saturation.unwrap().first.is_none());
    assert!((m[0] - 0.3).abs() < 0.03 && m[1].abs() < 0.01, "{m:?}");
    // Three controls cannot: the climb edge of the envelope is about 0.1 m/s.
    assert!(c.lift_peak.climb_speed < 0.15);
    // The closed loop's Floquet multipliers are the design's (four inputs).
    let f = closed_loop_floquet(&p, &c).unwrap();
    let designed = c.beat_amplitude.multipliers[0].0.hypot(c.beat_amplitude.multipliers[0].1);
    assert!((f.spectral_radius - designed).abs() < 1e-6, "{} vs {designed}", f.spectral_radius);
}

#[test]
fn model_1_stays_in_hover_too() {
    for fb in [Feedback::BeatMap, Feedback::BeatMean, Feedback::Continuous] {
        let c = controller(Model::M1, fb);
        let m = tail(&run(Model::M1, &c, [0.0; 3], 5.0));
        eprintln!("M1 {} hover: {m:?}", fb.name());
        assert!(m[0].abs() < 1e-3 && m[1].abs() < 1e-3, "{} {m:?}", fb.name());
    }
}

/// Between updates, `held_at` is what observing would return, without observing (the FMU reads its command
/// outputs this way instead of observing a copy); at an update instant only observing can tell.
#[test]
fn held_at_is_the_observed_command_between_updates() {
    use hawkmoth::flight::hover::Autopilot;
    use hawkmoth::flight::scenario::ControlLimits;
    let p = hawkmoth::model::dynamics::Plant::new(hawkmoth::model::params::Params::default(), Model::M1).unwrap();
    for fb in [Feedback::BeatMap, Feedback::BeatMean] {
        let c = design_hover(&p, &Weights::default(), fb, 40).unwrap();
        let mut ap = Autopilot::new(&c, &ControlLimits::default(), [0.1, 0.0, 0.0]).unwrap();
        let x = [0.02, -0.01, c.hover.map.start[2], 0.3];
        assert_eq!(ap.held_at(0), None, "the first point is an update");
        ap.observe(0, &x);
        let mut updates = 0;
        for k in 1..=2 * ap.every() {
            let peek = ap.held_at(k);
            let observed = ap.clone().observe(k, &x);
            match peek {
                Some(held) => assert_eq!(held, observed, "{fb:?} at {k}"),
                None => updates += 1,
            }
            ap.observe(k, &x);
        }
        assert_eq!(updates, 2, "{fb:?}: one update per interval of {} steps", ap.every());
    }
}

/// A sampled controller's saved memory restores what it saved, and a memory that could not have been
/// saved (a counter of 1e300 that would stop the updates, a NaN integrator, a held command beyond the
/// limits, a flag of 7, another length) is refused with the controller unchanged.
#[test]
fn autopilot_memory_restores_exactly_and_refuses_what_no_run_could_save() {
    use hawkmoth::flight::hover::Autopilot;
    use hawkmoth::flight::scenario::ControlLimits;
    let p = hawkmoth::model::dynamics::Plant::new(hawkmoth::model::params::Params::default(), Model::M1).unwrap();
    for fb in [Feedback::BeatMap, Feedback::BeatMean] {
        let c = design_hover(&p, &Weights::default(), fb, 40).unwrap();
        let mut ap = Autopilot::new(&c, &ControlLimits::default(), [0.1, 0.0, 0.0]).unwrap();
        let x = [0.02, -0.01, c.hover.map.start[2], 0.3];
        for k in 0..=ap.every() + 3 {
            ap.observe(k, &x);
        }
        let saved = ap.state();
        let mut other = Autopilot::new(&c, &ControlLimits::default(), [0.1, 0.0, 0.0]).unwrap();
        other.set_state(&saved).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&other.state()), bits(&saved), "{fb:?}");
        let n = saved.len();
        let fresh = Autopilot::new(&c, &ControlLimits::default(), [0.1, 0.0, 0.0]).unwrap().state();
        for (what, at, v) in [
            ("integrator NaN", 0, f64::NAN),
            ("held command 1 rad beyond", n - 16 + 4 + 1, 3.0),
            ("clamped flag 7", n - 16 + 7, 7.0),
            ("interval length 1e300", n - 16 + 8, 1e300),
            ("next update 1e300", n - 16 + 9, 1e300),
            ("next update off the schedule", n - 16 + 9, saved[n - 16 + 9] + 1.0),
            ("last observation 0.5", n - 16 + 11, 0.5),
        ] {
            let mut bad = saved.clone();
            bad[at] = v;
            let mut probe = Autopilot::new(&c, &ControlLimits::default(), [0.1, 0.0, 0.0]).unwrap();
            assert!(probe.set_state(&bad).is_err(), "{fb:?}: {what} accepted");
            assert_eq!(bits(&probe.state()), bits(&fresh), "{fb:?}: {what}");
        }
        assert!(other.set_state(&saved[..n - 1]).is_err());
    }
}
