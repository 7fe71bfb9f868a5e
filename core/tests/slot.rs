//! The compiled field of one wing phase (`hawkmoth::model::slot`) against the field as derived.

use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth::model::wind::Air;

/// Equal to rounding in still air and in a wind, with the body's loads on and off, both models, across the
/// beat and the state space.
#[test]
fn a_slot_equals_the_derived_field() {
    for body in [false, true] {
        for model in [Model::M1, Model::M2] {
            let mut p = Params::default();
            p.vehicle.body_forces = body;
            p.vehicle.wind_horizontal = if body { 0.3 } else { 0.0 };
            let plant = Plant::new(p, model).unwrap();
            let c = [0.05, 0.9, -0.02];
            for k in 0..37 {
                let t = k as f64 * plant.period() / 37.0;
                for x in [[0.1, -0.2, 1.5, 0.3], [-2.0, 1.0, 0.2, -5.0], [0.0; 4]] {
                    for extra in [Air::STILL, Air::new(0.4, -0.2)] {
                        let derived = plant.rhs_in(t, &x, &c, extra);
                        let fast = plant.rates(&plant.slot_at(t, &c), &x, plant.air_with(extra));
                        let scale = derived.iter().map(|v| v.abs()).fold(1.0, f64::max);
                        for i in 0..4 {
                            assert!(
                                (fast[i] - derived[i]).abs() <= 1e-13 * scale,
                                "{model:?} body {body} t {t} x {x:?} {i}: {} vs {}",
                                fast[i],
                                derived[i]
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn without_aerodynamics_gravity_and_inertia_remain() {
    let plant = Plant::new(Params::default(), Model::M2).unwrap().without_aero();
    let (c, x, t) = ([0.0, 0.9, 0.0], [0.3, 0.1, 1.2, 0.7], 0.013);
    let derived = plant.rhs_in(t, &x, &c, Air::STILL);
    let fast = plant.rates(&plant.slot_at(t, &c), &x, None);
    for i in 0..4 {
        assert!((fast[i] - derived[i]).abs() <= 1e-13 * (1.0 + derived[i].abs()), "{i}");
    }
}
