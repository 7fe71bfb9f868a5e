//! Steady wind: the aerodynamics see the air-relative velocity, the inertial dynamics the ground velocity.
//! Galilean invariance is the check: hover in a steady horizontal wind of −V is forward flight at V in
//! still air, and a run in wind is the still-air run seen from the moving air.

mod common;
use common::*;
use hawkmoth::analysis::averaging::{Averaged, Coordinates};
use hawkmoth::analysis::beatmap::{exact_level_flight, exact_trim, hover};
use hawkmoth::analysis::trim::trim;
use hawkmoth::integrate::sampled::{integrate, SimSettings};
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;

fn windy(model: Model, horizontal: f64, vertical: f64) -> Plant {
    let mut p = Params::default();
    p.vehicle.wind_horizontal = horizontal;
    p.vehicle.wind_vertical = vertical;
    Plant::new(p, model).unwrap()
}

/// The averaged model in the thesis's coordinates freezes the state over the beat, so its hover in a
/// headwind of `V` is its forward-flight trim at `V` to Newton's tolerance.
#[test]
fn hover_in_a_headwind_is_forward_flight_in_still_air() {
    let v = 0.3;
    for model in [Model::M1, Model::M2] {
        let still = trim(&Averaged::first(plant(model)), v).unwrap().controls;
        let wind = trim(&Averaged::first(windy(model, -v, 0.0)), 0.0).unwrap().controls;
        for i in 0..3 {
            assert!((still[i] - wind[i]).abs() < 1e-9, "{model:?}: {still:?} vs {wind:?}");
        }
    }
}

/// On the exact periodic orbit (and in momentum-averaged coordinates, whose state is a beat mean too) the
/// body pitches within the beat, so the wind rotated into body axes is not constant: hover in a headwind
/// (beat-mean ground velocity zero in body axes) is the still-air orbit whose beat-mean *air-relative*
/// velocity is the rotated wind's beat mean, not exactly `w = V`. Posed that way the two trims agree to the
/// shooting's tolerance.
#[test]
fn the_exact_hover_in_a_headwind_is_the_still_air_orbit_of_its_air_relative_mean() {
    let v = 0.3;
    let (still, wind) = (plant(Model::M2), windy(Model::M2, -v, 0.0));
    let h = hover(&wind, 100).unwrap();
    let mut mean = [0.0; 3];
    let relative = |x: &[f64; 4]| {
        let (s, c) = x[2].sin_cos();
        [x[0] - c * -v, x[1] - s * -v, x[2]]
    };
    hawkmoth::analysis::beatmap::beat_with(&wind, &h.controls, &h.map.start, 100, |x| {
        let r = relative(x);
        (0..3).for_each(|i| mean[i] += r[i] / 100.0);
    })
    .unwrap();
    let level = exact_level_flight(&still, v, 100).unwrap();
    let matched = exact_trim(&still, &level.controls, &level.map.start, mean, 100).unwrap();
    println!(
        "hover in a {v} m/s headwind: alpha_m {:.6} deg, air-relative beat mean w {:.6} m/s; still air, that mean: {:.6} deg; level flight at w = {v}: {:.6} deg",
        h.controls[1].to_degrees(),
        mean[1],
        matched.controls[1].to_degrees(),
        level.controls[1].to_degrees()
    );
    for i in 0..3 {
        assert!((h.controls[i] - matched.controls[i]).abs() < 1e-8, "{:?} vs {:?}", h.controls, matched.controls);
    }
    // The momentum-averaged trim in the wind sits beside both (its beat mean is the frozen motion's).
    let m = trim(&Averaged::first(wind.clone()).with_coordinates(Coordinates::Momentum).unwrap(), 0.0).unwrap();
    println!("momentum-averaged hover in the headwind: alpha_m {:.4} deg", m.controls[1].to_degrees());
}

/// A periodic run in a steady wind `W`, seen from the air (`x − R(θ) W`), is the still-air run started from
/// the air-relative state: the wind enters nowhere but the aerodynamics, and a uniformly moving frame changes
/// nothing else. RK4 is not equivariant under the `θ`-dependent change of variables, so the two grids agree
/// to the method's `O(h⁴)`: the difference falls 16-fold when the step halves, and is below 1e-7 at the
/// project's 100 steps per beat.
#[test]
fn a_run_in_wind_is_the_still_air_run_seen_from_the_air() {
    let (wh, wv) = (0.2, -0.1);
    for model in [Model::M1, Model::M2] {
        let (still, wind) = (plant(model), windy(model, wh, wv));
        let c = still.params().stroke.controls();
        let x0 = [0.05, -0.02, 1.5, 0.3];
        let relative = |x: &[f64; 4]| {
            let (s, co) = x[2].sin_cos();
            // The wind in earth axes (x_e, z_e down) rotated into body axes.
            let (ex, ez) = (wh, -wv);
            [x[0] - (co * ex - s * ez), x[1] - (s * ex + co * ez), x[2], x[3]]
        };
        let worst = |steps_per_beat: usize| {
            let s = SimSettings { duration: 0.2, steps_per_beat, decimate: steps_per_beat / 50 };
            let a = integrate(|t: f64, x: &[f64; 4]| wind.rhs(t, x, &c), &x0, wind.period(), &s).unwrap();
            let b = integrate(|t: f64, x: &[f64; 4]| still.rhs(t, x, &c), &relative(&x0), still.period(), &s).unwrap();
            let mut worst: f64 = 0.0;
            for (p, q) in a.samples.iter().zip(&b.samples) {
                let r = relative(&p.x);
                for i in 0..4 {
                    worst = worst.max((r[i] - q.x[i]).abs() / (1.0 + q.x[i].abs()));
                }
            }
            worst
        };
        let (e100, e200) = (worst(100), worst(200));
        println!("{model:?}: largest difference over 0.2 s {e100:.2e} at 100 steps per beat, {e200:.2e} at 200");
        assert!(e100 < 1e-7 && e100 / e200 > 12.0, "{model:?}: {e100} {e200}");
    }
}

/// Still air is the same field to the bit whether or not the wind parameters were set to zero.
#[test]
fn still_air_is_unchanged() {
    let (a, b) = (plant(Model::M2), windy(Model::M2, 0.0, 0.0));
    let c = a.params().stroke.controls();
    let x = [0.1, -0.2, 1.4, 0.5];
    assert_eq!(a.rhs(0.013, &x, &c), b.rhs(0.013, &x, &c));
}

/// A gust reaches the flown vehicle and nothing else: the closed-loop run (beat-map servo on the periodic
/// Model 2, designed in still air) is the still-air run to the bit until the gust starts, departs from it
/// while it blows, and the servo brings the vehicle back to hover after it.
#[test]
fn a_gust_moves_the_vehicle_while_it_blows_and_the_servo_recovers() {
    use hawkmoth::flight::fidelity::Fidelity;
    use hawkmoth::flight::hover::Feedback;
    use hawkmoth::flight::scenario::Scenario;
    use hawkmoth::model::wind::{Axis, Gust, WindSpec};
    use hawkmoth::vehicle::spec::{run_spec, ClosedLoopSpec};
    let gust = Gust { axis: Axis::Horizontal, amplitude: 0.2, start: 1.0, duration: 0.5 };
    let spec = |wind| ClosedLoopSpec {
        model: Model::M2,
        params: Params::default(),
        controller_model: Model::M2,
        weights: Default::default(),
        fidelity: Fidelity::Periodic,
        scenario: Scenario::step([0.0; 3], 4.0),
        exact: Some(Feedback::BeatMap),
        model3: None,
        design_params: None,
        averaging: Coordinates::Velocity,
        wind,
    };
    let w = WindSpec { gusts: vec![gust], ..WindSpec::still() }.build(5.0).unwrap();
    let (calm, _) = run_spec(&spec(None)).unwrap();
    let (gusty, _) = run_spec(&spec(Some(std::sync::Arc::new(w)))).unwrap();
    let mut largest: f64 = 0.0;
    for (a, b) in calm.samples.iter().zip(&gusty.samples) {
        if a.t <= gust.start {
            assert_eq!(a.x, b.x, "at {}", a.t);
        } else {
            largest = largest.max((a.x[1] - b.x[1]).abs());
        }
    }
    let summary = hawkmoth::flight::summary::RunSummary::of(&gusty, &[0.0; 3]);
    println!("largest horizontal departure {largest:.3} m/s; followed afterwards: {:?}", summary.followed);
    assert!(largest > 0.02 && summary.followed);
}

/// The gust study: the sampled servos hold the study's 0.2 m/s gusts and recover within the run; the
/// largest gust without a control on a limit is no larger than the largest held; the thesis's continuous
/// servo with the default weights (input crossover above the 31.7 rad/s its closed-loop orbit allows) holds
/// none, gust or steady wind.
#[test]
fn the_gust_study_ranks_the_servos() {
    use hawkmoth::flight::hover::Feedback;
    let r = hawkmoth::studies::gust::gust_study(Params::default(), 0.2, &mut |_| {}).unwrap();
    assert_eq!(r.responses.len(), 6);
    for q in &r.responses {
        let sampled = q.feedback != Feedback::Continuous;
        println!(
            "{:?} {:?}: peak {:?}, recovery {:?}, held {}",
            q.feedback, q.axis, q.peak_deviation, q.recovery_time, q.held
        );
        assert_eq!(q.held, sampled, "{:?}", q.feedback);
        if sampled {
            assert!(q.recovery_time.is_some_and(|t| t < 3.0) && q.peak_deviation.iter().any(|d| *d > 0.05));
        }
    }
    for l in &r.largest {
        println!("{:?} {:?}: held {:?}, unsaturated {:?}", l.feedback, l.axis, l.held, l.unsaturated);
        if l.feedback == Feedback::Continuous {
            assert!(l.held.is_none());
        } else {
            let (h, u) = (l.held.unwrap(), l.unsaturated.unwrap());
            assert!(u >= 0.2 && u <= h, "{l:?}");
        }
    }
    // The steady wind held meets the envelope (`hawkmoth study envelope`: Model 2 flies level to 0.477 m/s
    // and climbs at most 0.103 m/s on exact orbits; a downdraft is a climb through still air).
    use hawkmoth::model::wind::Axis;
    for l in &r.steady {
        println!("{:?} {:?} {:+}: steady wind held {:?}", l.feedback, l.axis, l.sign, l.held);
        match (l.feedback, l.axis, l.sign < 0.0) {
            (Feedback::Continuous, _, _) => assert!(l.held.is_none()),
            (_, Axis::Horizontal, _) => assert!(l.held.is_some_and(|v| (0.3..0.49).contains(&v)), "{l:?}"),
            (_, Axis::Vertical, true) => assert!(l.held.is_some_and(|v| (0.05..0.11).contains(&v)), "{l:?}"),
            (_, Axis::Vertical, false) => assert!(l.held.is_some_and(|v| v > 0.5), "{l:?}"),
        }
    }
}

/// The wind's disturbance columns of the linearisation: at hover (body vertical, `q = 0`) a horizontal wind
/// is a body velocity `w` the other way and a vertical wind a `u` the other way, so `B_d = −[A_w, A_u]`
/// (central differences both, to 1e-6 of the column), for Models 1 and 2.
#[test]
fn the_wind_columns_are_the_velocity_columns_reversed_at_hover() {
    use hawkmoth::analysis::linearize::linearize;
    for model in [Model::M1, Model::M2] {
        let avg = Averaged::first(plant(model));
        let ss = linearize(&avg, &trim(&avg, 0.0).unwrap());
        for (wind, state) in [(0, 1), (1, 0)] {
            let scale = (0..4).map(|i| ss.a[(i, state)].abs()).fold(0.0, f64::max);
            for i in 0..4 {
                let (bd, a) = (ss.b_wind[(i, wind)], ss.a[(i, state)]);
                assert!((bd + a).abs() < 1e-6 * scale, "{model:?} row {i}: B_d {bd} vs -A {}", -a);
            }
        }
        println!("{model:?}: B_d = {:?}", ss.b_wind);
    }
}

/// In a steady 0.3 m/s horizontal wind that its design (in still air) does not know, the beat-map servo on
/// the periodic Model 2 holds the ground speed at zero: its last-second mean within 0.02 m/s (it is within
/// 1e-3). It holds the pitch at its reference too (the servo tracks `θ`), so the wind is taken out by the
/// stroke, not by tilting the body: the pitch offset `α₀` moves by degrees.
#[test]
fn the_beat_map_servo_holds_hover_in_a_steady_wind_it_was_not_designed_for() {
    use hawkmoth::flight::fidelity::Fidelity;
    use hawkmoth::flight::hover::Feedback;
    use hawkmoth::flight::scenario::Scenario;
    use hawkmoth::vehicle::spec::{run_spec, ClosedLoopSpec};
    let mut windy = Params::default();
    windy.set("wind_horizontal", 0.3).unwrap();
    let spec = ClosedLoopSpec {
        model: Model::M2,
        params: windy,
        controller_model: Model::M2,
        weights: Default::default(),
        fidelity: Fidelity::Periodic,
        scenario: Scenario::step([0.0; 3], 5.0),
        exact: Some(Feedback::BeatMap),
        model3: None,
        design_params: None,
        averaging: Coordinates::Velocity,
        wind: None,
    };
    let (run, op) = run_spec(&spec).unwrap();
    // Designed in still air: the operating point is the still-air hover's.
    let still = run_spec(&ClosedLoopSpec { params: Params::default(), ..spec.clone() }).unwrap().1;
    assert_eq!(op.controls, still.controls);
    let mean = run.final_mean.expect("a whole run");
    let last = run.samples.last().unwrap();
    println!(
        "in a 0.3 m/s wind: last-second mean deviation u {:+.5} m/s, w {:+.5} m/s, theta {:+.4} deg; d_alpha_0 {:.2} deg",
        mean[0],
        mean[1],
        mean[2].to_degrees(),
        last.u[2].to_degrees()
    );
    assert!(mean[0].abs() < 0.02 && mean[1].abs() < 0.02, "{mean:?}");
    assert!(mean[2].to_degrees().abs() < 0.1 && last.u[2].to_degrees() > 1.0);
    assert!(run.diverged.is_none());
}
