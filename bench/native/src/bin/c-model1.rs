//! The whole-process side of `bench/native.sh`: trims Model 1 on hawkmoth's averaged model (as
//! `hawkmoth simulate` starts), then flies `--duration` seconds (default 200) of the periodic model in C
//! (`--field plain|reduced`, default reduced), 100 RK4 steps per beat, and prints the end state as JSON.

use hawkmoth::analysis::averaging::Averaged;
use hawkmoth::analysis::trim::trim;
use hawkmoth::integrate::sampled::SimSettings;
use hawkmoth::model::dynamics::{Model, Plant};
use hawkmoth::model::params::Params;
use hawkmoth_native_bench::{run, Field};

fn main() {
    let mut args = std::env::args().skip(1);
    let (mut duration, mut field) = (200.0, Field::Reduced);
    while let Some(a) = args.next() {
        match (a.as_str(), args.next()) {
            ("--duration", Some(v)) => duration = v.parse().expect("--duration takes seconds"),
            ("--field", Some(v)) if v == "plain" => field = Field::Plain,
            ("--field", Some(v)) if v == "reduced" => field = Field::Reduced,
            _ => {
                eprintln!("usage: c-model1 [--duration S] [--field plain|reduced]");
                std::process::exit(2);
            }
        }
    }
    let params = Params::default();
    let plant = Plant::new(params, Model::M1).expect("default parameters");
    let t = trim(&Averaged::first(plant.clone()), 0.0).expect("hover trim");
    let s = SimSettings { duration, steps_per_beat: 100, decimate: 1 };
    let steps = s.validate(plant.period()).expect("duration") as u64;
    match run(field, &params, &t.controls, 100, steps, &t.state) {
        Ok(x) => println!("{{\"t\": {duration}, \"x\": [{}, {}, {}, {}]}}", x[0], x[1], x[2], x[3]),
        Err(e) => {
            eprintln!("the C run stopped: {e:?}");
            std::process::exit(3);
        }
    }
}
