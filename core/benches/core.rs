//! Hot paths of the core: right-hand side, cycle average, trim + linearisation, one simulated second.
//! `baseline/sin_cos` is in every run so figures can be quoted as ratios on the same machine.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hawkmoth::analysis::averaging::{Averaged, Coordinates, Order};
use hawkmoth::analysis::linearize::linearize;
use hawkmoth::analysis::trim::trim;
use hawkmoth::integrate::sampled::{integrate, SimSettings};
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;

fn benches(c: &mut Criterion) {
    let m1 = Plant::new(Params::default(), Model::M1).unwrap();
    let m2 = Plant::new(Params::default(), Model::M2).unwrap();
    let x = [0.01, -0.02, 1.56, 0.3];
    let u = [0.0, 0.457, 0.0];
    c.bench_function("baseline/sin_cos", |b| b.iter(|| black_box(black_box(0.37f64).sin_cos())));
    c.bench_function("rhs/m1", |b| b.iter(|| m1.rhs(black_box(0.0123), black_box(&x), black_box(&u))));
    c.bench_function("rhs/m2", |b| b.iter(|| m2.rhs(black_box(0.0123), black_box(&x), black_box(&u))));
    // What a stage costs on the grid once the phase's kinematics are cached.
    let (s1, s2) = (m1.slot_at(0.0123, &u), m2.slot_at(0.0123, &u));
    c.bench_function("rhs/m1_slot", |b| b.iter(|| m1.rates(black_box(&s1), black_box(&x), None)));
    c.bench_function("rhs/m2_slot", |b| b.iter(|| m2.rates(black_box(&s2), black_box(&x), None)));
    c.bench_function("rhs/m2_compile_slot", |b| b.iter(|| m2.slot_at(black_box(0.0123), black_box(&u))));
    c.bench_function("rhs/kinematics", |b| b.iter(|| m1.kinematics(black_box(0.0123), black_box(&u))));
    let a1 = Averaged::first(m1.clone());
    let a2 = Averaged::first(m2.clone());
    c.bench_function("average/m1_256_nodes", |b| b.iter(|| a1.rhs(black_box(&x), black_box(&u))));
    c.bench_function("average/m2_256_nodes", |b| b.iter(|| a2.rhs(black_box(&x), black_box(&u))));
    let am = Averaged::first(m2.clone()).with_coordinates(Coordinates::Momentum).unwrap();
    c.bench_function("average/m2_momentum_256_nodes", |b| b.iter(|| am.rhs(black_box(&x), black_box(&u))));
    // The same means with the wing's phase (sin, cos, tanh of the time) computed afresh at every node, as
    // before the averaged field kept its nodes' phases.
    let nodes: Vec<f64> = (0..256).map(|k| m1.period() * k as f64 / 256.0).collect();
    c.bench_function("average/m1_256_nodes_phases_afresh", |b| {
        b.iter(|| {
            let mut acc = [0.0; 4];
            for &t in &nodes {
                let f = m1.rhs(t, black_box(&x), black_box(&u));
                (0..4).for_each(|i| acc[i] += f[i] / 256.0);
            }
            acc
        })
    });
    c.bench_function("average/m2_256_nodes_phases_afresh", |b| {
        b.iter(|| {
            let (mut m, mut g) = ([0.0; 3], [0.0; 3]);
            for &t in &nodes {
                let (mk, gk) = m2.model2_system(t, black_box(&x), black_box(&u));
                (0..3).for_each(|i| (m[i], g[i]) = (m[i] + mk[i] / 256.0, g[i] + gk[i] / 256.0));
            }
            hawkmoth::model::dynamics::solve_model2(m2.total_mass(), &m, &g, x[3])
        })
    });
    c.bench_function("average/periodic_start_m1_256_nodes", |b| {
        b.iter(|| a1.periodic_start(black_box(&x), black_box(&u)).unwrap())
    });
    let s2 = Averaged::with_default_nodes(m1.clone(), Order::Second);
    c.bench_function("average/m1_second_order_128_nodes", |b| b.iter(|| s2.rhs(black_box(&x), black_box(&u))));
    c.bench_function("trim_and_linearize/m1", |b| {
        b.iter(|| {
            let t = trim(&a1, 0.0).unwrap();
            linearize(&a1, &t)
        })
    });
    c.bench_function("trim_and_linearize/m2", |b| {
        b.iter(|| {
            let t = trim(&a2, 0.0).unwrap();
            linearize(&a2, &t)
        })
    });
    let t = trim(&a1, 0.0).unwrap();
    let s = SimSettings { duration: 1.0, steps_per_beat: 100, decimate: 100 };
    let period = m1.period();
    // The production path (the wing's kinematics per phase from a `PhaseCache`), and the field evaluated
    // afresh at every stage beside it.
    let h = period / 100.0;
    c.bench_function("simulate/m1_periodic_1s_100_steps_per_beat", |b| {
        b.iter(|| integrate(m1.held(&t.controls, h), &t.state, period, &s).unwrap())
    });
    c.bench_function("simulate/m1_periodic_1s_100_steps_per_beat_uncached", |b| {
        b.iter(|| integrate(|tt: f64, xx: &[f64; 4]| m1.rhs(tt, xx, &t.controls), &t.state, period, &s).unwrap())
    });
    let ss1 = linearize(&a1, &t);
    let w = hawkmoth::control::Weights::default();
    c.bench_function("control/lq_design_m1", |b| {
        b.iter(|| hawkmoth::control::design_servo(black_box(&ss1), black_box(&w)).unwrap())
    });
    let servo = hawkmoth::control::design_servo(&ss1, &w).unwrap();
    // The frequency-response searches of a design summary: input and output crossovers, both bandwidths.
    c.bench_function("control/loop_summary_m1", |b| {
        use hawkmoth::control::loops::*;
        b.iter(|| {
            let d = black_box(&servo);
            (input_crossover(d), output_crossover(d), output_bandwidth(d), closed_loop_bandwidth(d))
        })
    });
    let scen = hawkmoth::flight::scenario::Scenario::step([0.5, 0.0, 0.0], 5.0);
    c.bench_function("control/scenario_m1_periodic_5s_100_steps_per_beat", |b| {
        b.iter(|| {
            hawkmoth::flight::run::run_closed_loop(
                hawkmoth::flight::fidelity::Fidelity::Periodic,
                &a1,
                &ss1,
                &servo,
                black_box(&scen),
            )
            .unwrap()
        })
    });
    let t2 = trim(&a2, 0.0).unwrap();
    c.bench_function("simulate/m2_periodic_1s_100_steps_per_beat", |b| {
        b.iter(|| integrate(m2.held(&t2.controls, h), &t2.state, period, &s).unwrap())
    });
    // The cost of wind on one simulated second: a steady wind (a rotation into body axes per stage) and
    // gusts with Dryden turbulence (an interpolated record lookup per stage as well), beside still air above.
    let mut pw = Params::default();
    pw.vehicle.wind_horizontal = 0.3;
    let m2_steady = Plant::new(pw, Model::M2).unwrap();
    c.bench_function("simulate/m2_periodic_1s_steady_wind", |b| {
        b.iter(|| integrate(m2_steady.held(&t2.controls, h), &t2.state, period, &s).unwrap())
    });
    let turbulent = {
        use hawkmoth::model::wind::{Axis, Dryden, Gust, WindSpec};
        let spec = WindSpec {
            gusts: vec![Gust { axis: Axis::Horizontal, amplitude: 0.2, start: 0.3, duration: 0.4 }],
            turbulence: Some(Dryden { intensity: 0.1, scale: 1.0, speed: 1.0, seed: 1 }),
            ..WindSpec::steady(0.3, 0.0)
        };
        m2_steady.clone().with_wind(std::sync::Arc::new(spec.build(2.0).unwrap()))
    };
    // Gusts and turbulence are sampled at each grid point and held over the step (what the runs do).
    c.bench_function("simulate/m2_periodic_1s_gust_and_dryden", |b| {
        b.iter(|| {
            let field = turbulent.held(&t2.controls, h);
            let mut samples = Vec::new();
            hawkmoth::integrate::sampled::integrate_sampled_stepwise(
                |t0| field.in_air(turbulent.wind_held_at(t0)),
                &t2.state,
                period,
                &s,
                |t, x| samples.push((t, *x)),
            )
            .unwrap();
            samples
        })
    });
    c.bench_function("simulate/m2_periodic_1s_100_steps_per_beat_uncached", |b| {
        b.iter(|| integrate(|tt: f64, xx: &[f64; 4]| m2.rhs(tt, xx, &t2.controls), &t2.state, period, &s).unwrap())
    });
    // A batch of 16 Model 2 vehicles (a spread of wing masses), 1 s each, on one and on two threads:
    // vehicle-seconds per second per core against `simulate/m2_periodic_1s_100_steps_per_beat`.
    let batch: Vec<hawkmoth::integrate::batch::Vehicle> = (0..16)
        .map(|i| {
            let mut p = Params::default();
            p.vehicle.wing_mass *= 0.6 + 0.05 * i as f64;
            hawkmoth::integrate::batch::Vehicle {
                plant: Plant::new(p, Model::M2).unwrap(),
                controls: t2.controls,
                start: t2.state,
            }
        })
        .collect();
    // 16 Model 1 vehicles holding the same controls from 16 starts (the lanes share their slots), one
    // thread: against `simulate/m1_periodic_1s_100_steps_per_beat`.
    let m1_batch: Vec<hawkmoth::integrate::batch::Vehicle> = (0..16)
        .map(|i| hawkmoth::integrate::batch::Vehicle {
            plant: m1.clone(),
            controls: t.controls,
            start: [t.state[0] + 0.01 * i as f64, t.state[1], t.state[2] - 0.002 * i as f64, t.state[3]],
        })
        .collect();
    c.bench_function("batch/m1_16_vehicles_1s_shared_1_thread", |b| {
        b.iter(|| hawkmoth::integrate::batch::fly(black_box(&m1_batch), &s, 1).unwrap())
    });
    for threads in [1, 2] {
        c.bench_function(&format!("batch/m2_16_vehicles_1s_{threads}_threads"), |b| {
            b.iter(|| hawkmoth::integrate::batch::fly(black_box(&batch), &s, threads).unwrap())
        });
    }
    // The exact hover of the real vehicle and its beat-synchronous control.
    c.bench_function("hover/exact_trim_m2_100_steps_per_beat", |b| {
        b.iter(|| hawkmoth::analysis::beatmap::hover(black_box(&m2), 100).unwrap())
    });
    let h2 = hawkmoth::analysis::beatmap::hover(&m2, 100).unwrap();
    c.bench_function("hover/beat_map_m2", |b| {
        b.iter(|| {
            hawkmoth::analysis::beatmap::BeatMap::about(&m2, black_box(&h2.map.start), &h2.controls, 100).unwrap()
        })
    });
    c.bench_function("hover/beat_map_servo_design_m2", |b| {
        b.iter(|| hawkmoth::control::design_beat_servo(black_box(&h2.map), &w).unwrap())
    });
    c.bench_function("hover/beat_map_and_design_m2", |b| {
        b.iter(|| {
            let m =
                hawkmoth::analysis::beatmap::BeatMap::about(&m2, black_box(&h2.map.start), &h2.controls, 100).unwrap();
            hawkmoth::control::design_beat_servo(&m, &w).unwrap()
        })
    });
    let hc = hawkmoth::flight::hover::design_hover(&m2, &w, hawkmoth::flight::hover::Feedback::BeatMap, 100).unwrap();
    let flight = hawkmoth::flight::scenario::Scenario {
        start: Some(h2.map.start),
        ..hawkmoth::flight::scenario::Scenario::step([0.0, 0.3, 0.0], 5.0)
    };
    // The design step a closed-loop run pays first: the exact hover, the lift peak (a search over
    // periodic orbits), the three servos.
    c.bench_function("hover/lift_peak_m2", |b| {
        b.iter(|| hawkmoth::analysis::envelope::lift_peak(&m2, black_box(&h2)).unwrap())
    });
    c.bench_function("hover/design_hover_m2", |b| {
        b.iter(|| {
            hawkmoth::flight::hover::design_hover(&m2, &w, hawkmoth::flight::hover::Feedback::BeatMap, 100).unwrap()
        })
    });
    c.bench_function("hover/fly_m2_beat_map_5s", |b| {
        b.iter(|| hawkmoth::flight::hover::fly(&m2, &hc, black_box(&flight)).unwrap())
    });
    c.bench_function("hover/closed_loop_floquet_m2_beat_map", |b| {
        b.iter(|| hawkmoth::flight::hover::closed_loop_floquet(&m2, black_box(&hc)).unwrap())
    });
    // Model 3: the flap driven through a resonant actuator, its inner loop, the outer beat-map servo.
    let p = hawkmoth::model::params::Params::default();
    let act = hawkmoth::model::model3::Actuator::resonant(&p, 1.0, 5.0).unwrap();
    let m3 = hawkmoth::model::model3::Plant3::new(p, act).unwrap();
    let lp = hawkmoth::control::flap_loop::FlapLoop::design(&m3, 2.0 * p.stroke.omega()).unwrap();
    let x6 = [0.0, 0.0, 1.5, 0.0, 0.1, -100.0];
    c.bench_function("rhs/m3", |b| {
        b.iter(|| m3.rhs(black_box(0.0123), black_box(&x6), black_box(1e-4), black_box(&u)))
    });
    let h3 = hawkmoth::flight::model3::hover3(&m3, &lp, 100).unwrap();
    let one_second = hawkmoth::flight::scenario::Scenario::step([0.0, 0.3, 0.0], 1.0);
    c.bench_function("model3/fly_hierarchical_1s_100_steps_per_beat", |b| {
        b.iter(|| hawkmoth::flight::model3::fly3(&m3, &lp, &hc, &h3.start, black_box(&one_second)).unwrap())
    });
    c.bench_function("model3/hover_orbit", |b| {
        b.iter(|| hawkmoth::flight::model3::hover3(black_box(&m3), &lp, 100).unwrap())
    });
    // The model-agnostic path (sessions, FMUs) against the typed one above (simulate/m2_...): 3000 grid steps.
    let steps = |plant: &dyn hawkmoth::model::periodic::Periodic, x0: &[f64], u: &[f64]| {
        let mut st = hawkmoth::integrate::stepper::AnyStepper::at(
            hawkmoth::integrate::stepper::Grid::new(plant.period(), 100),
            0,
            x0.to_vec(),
        )
        .unwrap();
        for _ in 0..3000 {
            st.step(plant, u, hawkmoth::model::wind::Air::STILL).unwrap();
        }
        st.state()[0]
    };
    // A service session's default (Model 1): what one second of a `Simulate` stream costs before encoding.
    c.bench_function("periodic/m1_any_stepper_1s_100_steps_per_beat", |b| {
        b.iter(|| steps(&m1, black_box(&t.state), &t.controls))
    });
    c.bench_function("periodic/m2_any_stepper_1s_100_steps_per_beat", |b| {
        b.iter(|| steps(&m2, black_box(&t2.state), &t2.controls))
    });
    let dp = hawkmoth::analysis::driven::DrivenPlant::new(&p, &act, &h2).unwrap();
    let du = dp.hover_input();
    c.bench_function("periodic/m3_torque_driven_any_stepper_1s_100_steps_per_beat", |b| {
        b.iter(|| steps(&dp, black_box(dp.start()), &[0.0, du.alpha_m, du.alpha_0]))
    });
    // The exact directional derivative (dual numbers) beside the plain field: one Jacobian-vector product.
    let xd: Vec<hawkmoth::model::dual::Dual> = x
        .iter()
        .enumerate()
        .map(|(i, &v)| hawkmoth::model::dual::Dual::new(v, if i == 1 { 1.0 } else { 0.0 }))
        .collect();
    let ud: Vec<hawkmoth::model::dual::Dual> = u.iter().map(|&v| hawkmoth::model::dual::Dual::new(v, 0.0)).collect();
    c.bench_function("tangent/m2_one_direction", |b| {
        let mut out = [hawkmoth::model::dual::Dual::default(); 4];
        b.iter(|| {
            hawkmoth::model::periodic::Periodic::tangent(
                &m2,
                black_box(0.0123),
                black_box(&xd),
                black_box(&ud),
                hawkmoth::model::wind::Air { horizontal: Default::default(), vertical: Default::default() },
                &mut out,
            );
            out[0]
        })
    });
    // One point of the validity map at the hawkmoth (exact hovers, trims, the closed-loop Floquet search).
    let grid = hawkmoth::studies::validity::MapGrid::default_grid();
    let mut slow = c.benchmark_group("validity");
    slow.sample_size(10).measurement_time(std::time::Duration::from_secs(8));
    slow.bench_function("map_point_hawkmoth", |b| {
        b.iter(|| hawkmoth::studies::validity::map_point(p, black_box(47e-6), 30.0, &grid).unwrap())
    });
    slow.finish();
}

criterion_group! {
    name = core;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = benches
}
criterion_main!(core);
