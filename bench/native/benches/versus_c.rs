//! One simulated second of periodic Model 1 (100 RK4 steps per beat, from the averaged hover trim):
//! hawkmoth's production open-loop path beside the two C implementations of `src/model1.c` (the field as
//! written from the equations, and reduced per phase as hawkmoth reduces it), in one run, so that the
//! figures to quote are the ratios.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hawkmoth::analysis::averaging::Averaged;
use hawkmoth::analysis::trim::trim;
use hawkmoth::integrate::batch::{fly, Vehicle};
use hawkmoth::integrate::sampled::{integrate, SimSettings};
use hawkmoth::model::dynamics::State;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth_native_bench::{run, run_batch, Field, BATCH};

fn benches(c: &mut Criterion) {
    let params = Params::default();
    let plant = Plant::new(params, Model::M1).unwrap();
    let t = trim(&Averaged::first(plant.clone()), 0.0).unwrap();
    let period = plant.period();
    let s = SimSettings { duration: 1.0, steps_per_beat: 100, decimate: usize::MAX };
    let steps = s.validate(period).unwrap() as u64;
    let h = period / 100.0;
    for (name, field) in [("c_plain", Field::Plain), ("c_reduced", Field::Reduced)] {
        c.bench_function(&format!("versus_c/m1_periodic_1s/{name}"), |b| {
            b.iter(|| run(field, &params, &t.controls, 100, steps, black_box(&t.state)).unwrap())
        });
    }
    c.bench_function("versus_c/m1_periodic_1s/hawkmoth", |b| {
        b.iter(|| integrate(plant.held(&t.controls, h), black_box(&t.state), period, &s).unwrap())
    });
    // Batches, the same controls from different starts: 8 vehicles side by side in C, 16 in hawkmoth's
    // lanes on one thread (time per vehicle-second: divide by 8 and by 16).
    let starts: Vec<State> = (0..16)
        .map(|l| [t.state[0] + 0.01 * l as f64, t.state[1], t.state[2] - 0.002 * l as f64, t.state[3]])
        .collect();
    let eight: [State; BATCH] = std::array::from_fn(|l| starts[l]);
    c.bench_function("versus_c/m1_periodic_1s/c_batch_of_8", |b| {
        b.iter(|| run_batch(&params, &t.controls, 100, steps, black_box(&eight)).unwrap())
    });
    let vehicles: Vec<Vehicle> =
        starts.iter().map(|x| Vehicle { plant: plant.clone(), controls: t.controls, start: *x }).collect();
    c.bench_function("versus_c/m1_periodic_1s/hawkmoth_batch_of_16", |b| {
        b.iter(|| fly(black_box(&vehicles), &s, 1).unwrap())
    });
}

criterion_group! {
    name = versus_c;
    config = Criterion::default().sample_size(40);
    targets = benches
}
criterion_main!(versus_c);
