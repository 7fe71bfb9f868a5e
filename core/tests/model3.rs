//! Model 3: the flap angle as a torque-driven state (thesis section 2.2.4), its drive and inner loop.

use hawkmoth::control::flap_loop::{FlapLoop, State8};
use hawkmoth::flight::model3::{beat8, hover3, hover_drive, tracking_error};
use hawkmoth::integrate::rk4::rk4_step;
use hawkmoth::integrate::stepper::Stepper;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::kinematics::wing_angles;
use hawkmoth::model::model3::{Actuator, Plant3, State3};
use hawkmoth::model::params::Params;

fn offset_params() -> Params {
    let mut p = Params::default();
    // Offsets make the stroke asymmetric, so nothing cancels by symmetry.
    p.stroke.flap_offset = 0.2;
    p.stroke.pitch_offset = -0.1;
    p
}

fn resonant(p: &Params) -> Actuator {
    Actuator::resonant(p, 1.0, 5.0).unwrap()
}

#[test]
fn the_mass_matrix_is_symmetric_and_positive_definite() {
    let p = offset_params();
    let m3 = Plant3::new(p, resonant(&p)).unwrap();
    let c = p.stroke.controls();
    for i in 0..40 {
        let t = i as f64 * m3.period() / 40.0;
        let x: State3 = [0.3, -0.2, 1.4, 3.0, 0.8 * (i as f64).sin(), 200.0 * (i as f64).cos()];
        let s = m3.system(t, &x, 1e-4, &c);
        let scale = s.mass.iter().flatten().map(|v| v.abs()).fold(0.0, f64::max);
        for a in 0..4 {
            for b in 0..4 {
                // Row 4 (the flap balance) against column 4 (the body rows' φ̈ terms): two derivations.
                assert!((s.mass[a][b] - s.mass[b][a]).abs() < 1e-15 * scale, "M[{a}][{b}] at t = {t}");
            }
        }
        let m = nalgebra::Matrix4::from_fn(|a, b| s.mass[a][b]);
        assert!(m.cholesky().is_some());
    }
}

#[test]
fn with_the_flap_on_its_stroke_model_3_is_model_2() {
    // In a state where φ, φ̇ are eq. 2.24's, the torque that gives eq. 2.24's φ̈ leaves the body with
    // exactly Model 2's accelerations, and feeding that torque back gives that φ̈.
    let p = offset_params();
    let m2 = Plant::new(p, Model::M2).unwrap();
    let m3 = Plant3::new(p, resonant(&p)).unwrap();
    let c = p.stroke.controls();
    for i in 0..25 {
        let t = i as f64 * m3.period() / 25.0;
        let a = wing_angles(&m2.stroke(&c), t);
        let x4 = [0.3 * (i as f64).cos(), -0.2, 1.4, 3.0 * (i as f64).sin()];
        let x6: State3 = [x4[0], x4[1], x4[2], x4[3], a.phi, a.phi_dot];
        let (tau, acc) = m3.torque_for(t, &x6, a.phi_ddot, &c).unwrap();
        let d2 = m2.rhs(t, &x4, &c);
        let d3 = m3.rhs(t, &x6, tau, &c);
        for (k, (ours, theirs)) in
            [(acc[0], d2[0]), (acc[1], d2[1]), (acc[2], d2[3]), (d3[0], d2[0]), (d3[3], d2[3])].into_iter().enumerate()
        {
            assert!((ours - theirs).abs() < 1e-9 * (1.0 + theirs.abs()), "t {t}: #{k} {ours} vs Model 2 {theirs}");
        }
        assert!((d3[5] - a.phi_ddot).abs() < 1e-9 * a.phi_ddot.abs().max(1.0), "{} vs {}", d3[5], a.phi_ddot);
    }
}

/// Momentum drift over `beats` with aerodynamics and gravity off, a spring-loaded drive and an arbitrary
/// motor torque: the drive is internal, so body plus wings keep their momentum.
fn drift(steps_per_beat: usize, beats: usize) -> (f64, f64) {
    let mut p = offset_params();
    p.set("gravity", 0.0).unwrap();
    let m3 = Plant3::new(p, resonant(&p)).unwrap().without_aero();
    let c = p.stroke.controls();
    let w = p.stroke.omega();
    let torque = |t: f64| 2e-5 * (w * t).sin() + 5e-6 * (3.0 * w * t).cos();
    let mut x: State3 = [0.3, -0.2, 1.4, 3.0, 0.2, -100.0];
    let h = m3.period() / steps_per_beat as f64;
    let (p0, h0) = m3.momentum(0.0, &x, &c);
    let (mut dp, mut dh) = (0.0f64, 0.0f64);
    for k in 0..steps_per_beat * beats {
        let t = k as f64 * h;
        x = rk4_step(&|t, x| m3.rhs(t, x, torque(t), &c), t, &x, h);
        let (pk, hk) = m3.momentum(t + h, &x, &c);
        dp = dp.max((pk[0] - p0[0]).hypot(pk[1] - p0[1]) / p0[0].hypot(p0[1]));
        dh = dh.max((hk - h0).abs() / h0.abs());
    }
    (dp, dh)
}

#[test]
fn momentum_is_conserved_with_a_driven_flap_over_100_beats() {
    let (dp, dh) = drift(400, 100);
    eprintln!("100 beats, 400 steps/beat: |dP|/|P| = {dp:e}, |dH|/|H| = {dh:e}");
    assert!(dp < 1e-6 && dh < 1e-6, "drift {dp:e} {dh:e}");
    // And the drift is RK4's: it shrinks like h⁴.
    let (dp1, dh1) = drift(100, 10);
    let (dp2, dh2) = drift(200, 10);
    eprintln!("halving the step: P drift ratio {:.1}, H drift ratio {:.1}", dp1 / dp2, dh1 / dh2);
    assert!(dp1 / dp2 > 10.0 && dh1 / dh2 > 10.0, "ratios {} {}", dp1 / dp2, dh1 / dh2);
}

#[test]
fn the_resonant_drive_needs_less_power_than_a_bare_motor() {
    let p = Params::default();
    let act = resonant(&p);
    let r = hover_drive(&p, &act, 200).unwrap();
    eprintln!("{r:#?}");
    // The spring cancels the inertial torque at resonance: less peak torque, less positive power, and the
    // same net power (the spring stores and returns energy; the air and B take the same work).
    assert!(r.with_spring.peak_torque < r.without_spring.peak_torque);
    assert!(r.spring_saves > 0.0);
    assert!((r.with_spring.mean_power - r.without_spring.mean_power).abs() < 1e-9 * r.with_spring.mean_power.abs());
    assert!(r.with_spring.mean_power > 0.0);
}

#[test]
fn model_3_hovers_with_its_inner_loop_tracking_the_stroke() {
    let p = Params::default();
    let m3 = Plant3::new(p, resonant(&p)).unwrap();
    let lp = FlapLoop::design(&m3, 2.0 * p.stroke.omega()).unwrap();
    let h = hover3(&m3, &lp, 100).unwrap();
    eprintln!("{h:#?}");
    let (amp, phase) = tracking_error(&m3, &lp, &h.controls, &h.start, 100).unwrap();
    eprintln!("first-harmonic tracking error: amplitude {:.3} %, phase {phase:.3} deg", 100.0 * amp);
    assert!(amp.abs() < 0.02 && phase.abs() < 5.0);
    let (end, mean) = beat8(&m3, &lp, &h.controls, &h.start, 100).unwrap();
    assert!(mean[0].abs() < 1e-9 && mean[1].abs() < 1e-9);
    assert!(end.iter().zip(h.start.iter()).all(|(a, b)| (a - b).abs() < 1e-8));
}

#[test]
fn a_stiffer_inner_loop_converges_to_model_2() {
    // From the same body state on Model 2's hover orbit, two beats at Model 2's hover controls: the body
    // states of Model 3 approach Model 2's as the inner loop's bandwidth grows.
    let p = Params::default();
    let m2 = Plant::new(p, Model::M2).unwrap();
    let m3 = Plant3::new(p, resonant(&p)).unwrap();
    let h2 = hawkmoth::analysis::beatmap::hover(&m2, 200).unwrap();
    let c = h2.controls;
    let n = 400;
    let h = m3.period() / 200.0;
    let mut x2 = h2.map.start;
    for k in 0..n {
        x2 = rk4_step(&|t, x| m2.rhs(t, x, &c), k as f64 * h, &x2, h);
    }
    let a0 = wing_angles(&m2.stroke(&c), 0.0);
    let mut errs = vec![];
    for mult in [2.0, 4.0, 8.0, 16.0] {
        let lp = FlapLoop::design(&m3, mult * p.stroke.omega()).unwrap();
        let s = h2.map.start;
        let mut x: State8 = [s[0], s[1], s[2], s[3], a0.phi, a0.phi_dot, 0.0, 0.0];
        for k in 0..n {
            x = rk4_step(&|t, y| lp.rhs(&m3, t, y, &c, hawkmoth::model::wind::Air::STILL), k as f64 * h, &x, h);
        }
        let e = (0..4).map(|i| (x[i] - x2[i]).powi(2)).sum::<f64>().sqrt();
        errs.push(e);
    }
    eprintln!("body-state difference after 2 beats for bandwidth 2, 4, 8, 16 ω: {errs:?}");
    for w in errs.windows(2) {
        assert!(w[1] < 0.5 * w[0], "{errs:?}");
    }
}

#[test]
fn the_hierarchical_controller_holds_hover_and_follows_steps() {
    use hawkmoth::control::Weights;
    use hawkmoth::flight::hover::{design_hover, Feedback};
    use hawkmoth::flight::model3::fly3;
    use hawkmoth::flight::scenario::Scenario;
    let p = Params::default();
    let m2 = Plant::new(p, Model::M2).unwrap();
    // The outer loop is designed on Model 2: Model 3 with a perfect inner loop.
    let outer = design_hover(&m2, &Weights::default(), Feedback::BeatMap, 100).unwrap();
    let m3 = Plant3::new(p, resonant(&p)).unwrap();
    let lp = FlapLoop::design(&m3, 2.0 * p.stroke.omega()).unwrap();
    let h = hover3(&m3, &lp, 100).unwrap();
    let period = m3.period();
    for r in [[0.0, 0.0, 0.0], [0.0, 0.3, 0.0], [0.0, -0.3, 0.0], [-0.3, 0.0, 0.0], [0.05, 0.0, 0.0]] {
        let (run, torque) = fly3(&m3, &lp, &outer, &h.start, &Scenario::step(r, 5.0)).unwrap();
        assert!(run.diverged.is_none(), "{r:?}: {:?}", run.diverged);
        let m = run.final_beat_mean(period, 3).unwrap();
        let peak = torque.iter().map(|t| t.abs()).fold(0.0, f64::max);
        eprintln!("command {r:?}: beat mean after 5 s [u, w, θ, q] = {m:.4?}, peak torque {peak:.2e} N m");
        for i in 0..2 {
            let tol = if r[i] != 0.0 { 0.1 * r[i].abs() } else { 0.003 };
            assert!((m[i] - r[i]).abs() <= tol, "{r:?}: {m:?}");
        }
    }
}

#[test]
fn the_hierarchical_loop_is_floquet_stable_and_model_3_tends_to_model_2_as_the_loop_stiffens() {
    use hawkmoth::control::Weights;
    use hawkmoth::flight::hover::{closed_loop_floquet, design_hover, Feedback};
    use hawkmoth::flight::model3::closed_loop_floquet3;
    let p = Params::default();
    let m2 = Plant::new(p, Model::M2).unwrap();
    let outer = design_hover(&m2, &Weights::default(), Feedback::BeatMap, 100).unwrap();
    let m2_open = outer.hover.map.multipliers().unwrap()[0];
    let m2_closed = closed_loop_floquet(&m2, &outer).unwrap().spectral_radius;
    let m3 = Plant3::new(p, resonant(&p)).unwrap();
    let mut gaps = vec![];
    // At 100 steps per beat RK4 holds the inner loop up to 8 ω (λh = 0.5); 16 ω needs a finer grid.
    for mult in [2.0, 4.0, 8.0] {
        let lp = FlapLoop::design(&m3, mult * p.stroke.omega()).unwrap();
        let h = hover3(&m3, &lp, 100).unwrap();
        let open = h.multipliers[0];
        let closed = closed_loop_floquet3(&m3, &lp, &outer, &h).unwrap();
        eprintln!(
            "inner loop {mult} ω: open-loop dominant multiplier {:.5}{:+.5}j (Model 2 {:.5}{:+.5}j), closed-loop spectral radius {:.5} (Model 2 {m2_closed:.5}), α_m {:.3}°",
            open.0, open.1, m2_open.0, m2_open.1, closed.spectral_radius, h.controls[1].to_degrees()
        );
        assert!(open.0.hypot(open.1) > 1.0, "the body is open-loop unstable");
        assert!(closed.spectral_radius < 1.0, "the hierarchical loop is stable");
        gaps.push((open.0 - m2_open.0).hypot(open.1 - m2_open.1.abs()));
    }
    eprintln!("distance of the dominant multiplier from Model 2's: {gaps:?}");
    assert!(gaps.windows(2).all(|w| w[1] < w[0]), "{gaps:?}");
}

#[test]
fn with_the_flap_amplitude_as_a_fourth_outer_control_model_3_climbs_at_0_3_m_s() {
    use hawkmoth::control::Weights;
    use hawkmoth::flight::hover::{design_hover, Feedback};
    use hawkmoth::flight::model3::fly3;
    use hawkmoth::flight::scenario::Scenario;
    let p = Params::default();
    let m2 = Plant::new(p, Model::M2).unwrap();
    let outer = design_hover(&m2, &Weights::default(), Feedback::BeatMapAmplitude, 100).unwrap();
    let m3 = Plant3::new(p, resonant(&p)).unwrap();
    let lp = FlapLoop::design(&m3, 2.0 * p.stroke.omega()).unwrap();
    let h = hover3(&m3, &lp, 100).unwrap();
    let (run, _) = fly3(&m3, &lp, &outer, &h.start, &Scenario::step([0.3, 0.0, 0.0], 5.0)).unwrap();
    assert!(run.diverged.is_none(), "{:?}", run.diverged);
    let m = run.final_beat_mean(m3.period(), 3).unwrap();
    let d = run.samples.last().unwrap().d_phi_m.unwrap();
    eprintln!("Model 3, amplitude servo, climb 0.3 m/s: beat mean {m:.4?}, flap amplitude {:+.2} deg", d.to_degrees());
    assert!((m[0] - 0.3).abs() < 0.03 && m[1].abs() < 0.01, "{m:?}");
    assert!(run.amplitude_saturation.unwrap().first.is_none());
}

/// One beat of the feedforward-driven plant from its hover start at zero input: how far the end state is
/// from the start (the orbit is Model 2's, so only RK4's own error on Model 3 remains).
fn driven_closure(steps_per_beat: usize) -> f64 {
    use hawkmoth::analysis::driven::DrivenPlant;
    let p = Params::default();
    let h = hawkmoth::analysis::beatmap::hover(&Plant::new(p, Model::M2).unwrap(), steps_per_beat).unwrap();
    let d = DrivenPlant::new(&p, &resonant(&p), &h).unwrap();
    let u = d.hover_input();
    let mut s = Stepper::new(d.plant().period(), steps_per_beat, *d.start());
    for _ in 0..steps_per_beat {
        s.step(&|t, x| d.rhs(t, x, &u)).unwrap();
    }
    let scale = [1.0, 1.0, 1.0, 10.0, 1.0, 100.0];
    (0..6).map(|i| ((s.state()[i] - d.start()[i]) / scale[i]).abs()).fold(0.0, f64::max)
}

#[test]
fn the_torque_driven_plant_hovers_at_zero_input_on_model_2s_orbit() {
    // Driven by the hover feedforward, Model 3 started on Model 2's exact hover closes its beat to RK4's
    // accuracy: the closure error falls with the fourth power of the step.
    let e: Vec<f64> = [50, 100, 200].iter().map(|&n| driven_closure(n)).collect();
    println!("one-beat closure at 50/100/200 steps per beat: {e:?}, ratios {:.1} {:.1}", e[0] / e[1], e[1] / e[2]);
    assert!(e[1] < 1e-5, "{e:?}");
    assert!(e[0] / e[1] > 10.0 && e[1] / e[2] > 10.0, "not fourth order: {e:?}");
}

#[test]
fn the_hover_feedforward_interpolates_the_inverse_dynamics_between_grid_points() {
    use hawkmoth::analysis::driven::DrivenPlant;
    let p = Params::default();
    let n = 100;
    let m2 = Plant::new(p, Model::M2).unwrap();
    let h = hawkmoth::analysis::beatmap::hover(&m2, n).unwrap();
    let d = DrivenPlant::new(&p, &resonant(&p), &h).unwrap();
    let c = h.controls;
    let f = |t: f64, y: &[f64; 4]| m2.rhs(t, y, &c);
    let (mut worst, mut peak) = (0.0f64, 0.0f64);
    let mut s = Stepper::new(m2.period(), n, h.map.start);
    for _ in 0..n {
        for frac in [0.0, 0.25, 0.5, 0.8] {
            let t = s.time() + frac * s.h();
            let x = s.state_at(t, &f).unwrap();
            let a = wing_angles(&m2.stroke(&c), t);
            let direct =
                d.plant().torque_for(t, &[x[0], x[1], x[2], x[3], a.phi, a.phi_dot], a.phi_ddot, &c).unwrap().0;
            worst = worst.max((d.feedforward().at(t) - direct).abs());
            peak = peak.max(direct.abs());
            if frac == 0.0 || frac == 0.5 {
                assert_eq!(d.feedforward().at(t), direct, "a tabulated phase reads the table exactly");
            }
        }
        s.step(&f).unwrap();
    }
    println!("feedforward interpolation error {worst:.3e} N m against a peak of {peak:.3e} N m");
    assert!(worst < 1e-5 * peak, "{worst} vs {peak}");
}
