//! Shared helpers for the integration tests.
#![allow(dead_code)]

use hawkmoth::averaging::Averaged;
use hawkmoth::dynamics::{Model, Plant};
use hawkmoth::linearize::{linearize, StateSpace};
use hawkmoth::params::Params;
use hawkmoth::trim::{trim, Trim};

pub fn plant(model: Model) -> Plant {
    Plant::new(Params::default(), model).unwrap()
}

pub fn hover(model: Model) -> (Averaged, Trim, StateSpace) {
    let avg = Averaged::first(plant(model));
    let t = trim(&avg, 0.0).unwrap();
    let ss = linearize(&avg, &t);
    (avg, t, ss)
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}
