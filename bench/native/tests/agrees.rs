//! The C implementation of Model 1 and hawkmoth's, written apart from the same equations, fly the same
//! run on the same phase-locked RK4 grid.

use hawkmoth::analysis::averaging::Averaged;
use hawkmoth::analysis::trim::trim;
use hawkmoth::integrate::batch::{fly, Vehicle};
use hawkmoth::integrate::sampled::{integrate, SimSettings};
use hawkmoth::model::dynamics::{Model, Plant, State};
use hawkmoth::model::params::{Controls, Params};
use hawkmoth_native_bench::{run, run_batch, Field, BATCH};

fn check(params: Params, c: &Controls, x0: &State, steps_per_beat: usize, duration: f64) {
    let plant = Plant::new(params, Model::M1).unwrap();
    let s = SimSettings { duration, steps_per_beat, decimate: usize::MAX };
    let steps = s.validate(plant.period()).unwrap();
    let ours = integrate(plant.held(c, plant.period() / steps_per_beat as f64), x0, plant.period(), &s).unwrap();
    assert!(ours.diverged.is_none());
    let ours = ours.samples.last().unwrap().x;
    for field in [Field::Plain, Field::Reduced] {
        let theirs = run(field, &params, c, steps_per_beat, steps as u64, x0).unwrap();
        for i in 0..4 {
            let scale = 1.0 + ours[i].abs();
            let n = steps_per_beat;
            assert!(
                (ours[i] - theirs[i]).abs() <= 1e-13 * scale,
                "{field:?}, {n} steps/beat, {i}: {ours:?} vs {theirs:?}"
            );
        }
    }
}

#[test]
fn model_1_agrees_with_the_c_implementation() {
    // One second from the averaged hover trim, on two grids.
    let params = Params::default();
    let t = trim(&Averaged::first(Plant::new(params, Model::M1).unwrap()), 0.0).unwrap();
    for n in [100, 37] {
        check(params, &t.controls, &t.state, n, 1.0);
        check_batch(params, &t.controls, &t.state, n, 1.0);
    }
    // A tilted stroke plane, another frequency and pitch sharpness, off hover.
    let mut other = params;
    (other.stroke.stroke_plane, other.stroke.frequency_hz, other.stroke.pitch_sharpness) = (0.15, 26.0, 2.0);
    check(other, &[0.05, 0.8, -0.03], &[0.2, -0.1, 1.4, 0.5], 60, 0.3);
}

/// The C batch of 8 vehicles and hawkmoth's batch from 8 starts around `x0`.
fn check_batch(params: Params, c: &Controls, x0: &State, steps_per_beat: usize, duration: f64) {
    let plant = Plant::new(params, Model::M1).unwrap();
    let s = SimSettings { duration, steps_per_beat, decimate: usize::MAX };
    let steps = s.validate(plant.period()).unwrap();
    let starts: [State; BATCH] =
        std::array::from_fn(|l| [x0[0] + 0.02 * l as f64, x0[1], x0[2] - 0.003 * l as f64, x0[3]]);
    let vehicles: Vec<Vehicle> =
        starts.iter().map(|x| Vehicle { plant: plant.clone(), controls: *c, start: *x }).collect();
    let ours = fly(&vehicles, &s, 1).unwrap();
    let theirs = run_batch(&params, c, steps_per_beat, steps as u64, &starts).unwrap();
    for (l, run) in ours.iter().enumerate() {
        let x = run.samples.last().unwrap().x;
        for i in 0..4 {
            assert!(
                (x[i] - theirs[l][i]).abs() <= 1e-13 * (1.0 + x[i].abs()),
                "lane {l}, {i}: {x:?} vs {:?}",
                theirs[l]
            );
        }
    }
}
