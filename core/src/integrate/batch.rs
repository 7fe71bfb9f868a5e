//! Many vehicles flown open loop on one phase-locked grid: the parameter points of a sweep or a Monte Carlo
//! study, each from its own start with its own held stroke controls, sampled at the same instants.
//!
//! Every vehicle of a batch flaps at the same frequency, so they share the grid and their samples line up:
//! sample `k` of every vehicle is the same time. Each vehicle runs on its own phase cache
//! ([`crate::model::phase`]; Model 2's cached terms depend on the vehicle's wings, so vehicles share none), the
//! vehicles are spread over threads ([`crate::parallel`]), and a vehicle that leaves the model's domain
//! stops there with its divergence while the others fly on. A vehicle's samples are those of
//! [`crate::integrate::sampled::integrate`] flying it alone, to the bit, whatever the thread count.

use crate::error::{Error, Result};
use crate::integrate::sampled::{integrate, SimSettings, Trajectory};
use crate::model::dynamics::{validate_state, Plant, State};
use crate::model::params::Controls;

/// One vehicle of a batch.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Its plant (parameters and model).
    pub plant: Plant,
    /// The stroke controls it holds.
    pub controls: Controls,
    /// Its state at `t = 0`.
    pub start: State,
}

/// Flies every vehicle for `s.duration` on `threads` threads; one trajectory per vehicle, in order. Refuses a
/// batch whose vehicles do not share the first one's wing-beat frequency (their grids would not line up),
/// and bad controls or starts, naming the vehicle.
pub fn fly(vehicles: &[Vehicle], s: &SimSettings, threads: usize) -> Result<Vec<Trajectory>> {
    let first = vehicles.first().ok_or(Error::BadSetting {
        name: "vehicles",
        value: 0.0,
        expected: "a batch needs at least one vehicle",
    })?;
    let period = first.plant.period();
    s.validate(period)?;
    for v in vehicles {
        if v.plant.period() != period {
            return Err(Error::BadSetting {
                name: "frequency_hz",
                value: v.plant.params().stroke.frequency_hz,
                expected: "every vehicle of a batch flaps at the first one's frequency",
            });
        }
        crate::model::params::validate_controls(&v.controls)?;
        validate_state(&v.start)?;
    }
    // The whole batch's samples are budgeted before any vehicle flies: room for all of them at once, or
    // an error now rather than after the first vehicles have run.
    let per_vehicle = s.validate(period)? / s.decimate + 2;
    drop(crate::integrate::sampled::reserve::<crate::integrate::sampled::Sample>(per_vehicle * vehicles.len())?);
    let h = period / s.steps_per_beat as f64;
    let fly_one = |v: &Vehicle| integrate(v.plant.held(&v.controls, h), &v.start, period, s);
    crate::parallel::map(vehicles, threads, fly_one, &|_, _| {}).into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::Model;
    use crate::model::params::Params;

    fn vehicles() -> Vec<Vehicle> {
        (0..6)
            .map(|i| {
                let mut p = Params::default();
                p.vehicle.wing_mass *= 0.5 + 0.2 * i as f64;
                p.vehicle.body_mass *= 1.0 + 0.01 * i as f64;
                let model = if i % 2 == 0 { Model::M2 } else { Model::M1 };
                let plant = Plant::new(p, model).unwrap();
                Vehicle { plant, controls: [0.0, 0.46 + 0.01 * i as f64, 0.0], start: [0.0, 0.0, 1.55, 0.0] }
            })
            .collect()
    }

    #[test]
    fn each_vehicle_flies_as_alone_whatever_the_thread_count() {
        let s = SimSettings { duration: 0.2, steps_per_beat: 100, decimate: 10 };
        let vs = vehicles();
        let serial = fly(&vs, &s, 1).unwrap();
        let parallel = fly(&vs, &s, 3).unwrap();
        assert_eq!(serial, parallel);
        for (v, run) in vs.iter().zip(&serial) {
            let h = v.plant.period() / 100.0;
            let alone = integrate(v.plant.held(&v.controls, h), &v.start, v.plant.period(), &s).unwrap();
            assert_eq!(run, &alone);
            // The samples line up across the batch.
            assert_eq!(
                run.samples.iter().map(|x| x.t).collect::<Vec<_>>(),
                serial[0].samples.iter().map(|x| x.t).collect::<Vec<_>>()
            );
        }
    }

    #[test]
    fn a_batch_of_different_frequencies_or_none_is_refused() {
        let s = SimSettings { duration: 0.1, steps_per_beat: 100, decimate: 1 };
        assert!(matches!(fly(&[], &s, 1), Err(Error::BadSetting { name: "vehicles", .. })));
        let mut vs = vehicles();
        let mut p = *vs[1].plant.params();
        p.stroke.frequency_hz = 31.0;
        vs[1].plant = Plant::new(p, Model::M1).unwrap();
        assert!(matches!(fly(&vs, &s, 2), Err(Error::BadSetting { name: "frequency_hz", .. })));
    }
}
