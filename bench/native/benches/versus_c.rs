//! One simulated second of periodic Model 1 (100 RK4 steps per beat, from the averaged hover trim):
//! hawkmoth's production open-loop path beside the two C implementations of `src/model1.c` (the field as
//! written from the equations, and reduced per phase as hawkmoth reduces it), in one run, so that the
//! figures to quote are the ratios.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use hawkmoth::analysis::averaging::Averaged;
use hawkmoth::analysis::trim::trim;
use hawkmoth::integrate::sampled::{integrate, SimSettings};
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth_native_bench::{run, Field};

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
}

criterion_group! {
    name = versus_c;
    config = Criterion::default().sample_size(40);
    targets = benches
}
criterion_main!(versus_c);
