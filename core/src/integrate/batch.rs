//! Many vehicles flown open loop on one phase-locked grid: the parameter points of a sweep or a Monte Carlo
//! study, each from its own start with its own held stroke controls, sampled at the same instants.
//!
//! Every vehicle of a batch flaps at the same frequency, so they share the grid and their samples line up:
//! sample `k` of every vehicle is the same time. Vehicles whose compiled field ([`crate::model::slot`]) is
//! their whole field (still air, no parasitic body loads: the defaults) fly [`LANES`] at a time side by
//! side, each component of their states in consecutive lanes, so that one pass of the field's arithmetic
//! advances all of them in the machine's vector registers; lanes whose vehicles hold the same parameters and
//! controls share one table of slots, the others each have their own. The other vehicles fly alone on their
//! own phase caches. Work items spread over threads ([`crate::parallel`]), and a vehicle that leaves the
//! model's domain stops there with its divergence while the others fly on.
//!
//! A vehicle's samples are those of [`crate::integrate::sampled::integrate`] flying it alone, to rounding:
//! a lane computes what the single vehicle's stepper computes (the same slots, the same RK4 sums, its
//! first evaluation the field as derived as [`crate::model::phase`] makes it), but with the field's
//! multiplies and adds fused (`rates_lanes`), one instruction each where the lanes run, and a fused
//! operation rounds once where the two it stands for round twice (measured: the runs differ by 3e-15 of
//! the state after 0.2 s). Whatever the batch around it and the thread count, a vehicle's samples are the
//! same to the bit, and on every CPU: a fused operation is correctly rounded everywhere (computed in
//! software where the CPU lacks it).

use crate::error::{Error, Result};
use crate::integrate::rk4::rk4_step_on;
use crate::integrate::sampled::{integrate, reserve, Sample, SimSettings, Trajectory};
use crate::integrate::stepper::{in_domain, Grid};
use crate::model::dynamics::{validate_state, Plant, State};
use crate::model::grid_field::GridField;
use crate::model::limits::LIMITS;
use crate::model::params::Controls;
use crate::model::phase::slot_time;
use crate::model::slot::{rates_lanes, Coefficients, LaneSlots, Slot};

/// Vehicles flown side by side: two 256-bit vector registers of doubles.
pub const LANES: usize = 8;

/// The state of [`LANES`] vehicles: component `i` of lane `l` at `i · LANES + l`.
const WIDTH: usize = 4 * LANES;

/// The most steps per beat flown in lanes: beyond it a table of slots per lane would not stay in cache
/// (2 · 2048 phases of 8 lanes' coefficients are 9 MiB), and the vehicles fly alone, to the same bits.
const MOST_STEPS_IN_LANES: usize = 2048;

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

impl Vehicle {
    /// Whether `other` has the same field (parameters, model, aerodynamics on or off, and controls): lanes
    /// of such vehicles share their slots.
    fn same_field(&self, other: &Vehicle) -> bool {
        self.plant.params() == other.plant.params()
            && self.plant.model() == other.plant.model()
            && self.plant.aero_on() == other.plant.aero_on()
            && self.controls == other.controls
    }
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
    drop(reserve::<Sample>(per_vehicle * vehicles.len())?);

    // Work items (indices into `vehicles`): runs of up to LANES vehicles flown in lanes, and the others alone.
    let lanes_fit = s.steps_per_beat <= MOST_STEPS_IN_LANES;
    let in_lanes = |v: &Vehicle| lanes_fit && v.plant.slot_is_whole_field();
    let (mut items, mut open): (Vec<Vec<usize>>, Vec<usize>) = (Vec::new(), Vec::new());
    for (i, v) in vehicles.iter().enumerate() {
        if !in_lanes(v) {
            items.push(vec![i]);
            continue;
        }
        open.push(i);
        if open.len() == LANES {
            items.push(std::mem::take(&mut open));
        }
    }
    if !open.is_empty() {
        items.push(open);
    }
    let h = period / s.steps_per_beat as f64;
    let fly_item = |item: &Vec<usize>| match item.as_slice() {
        &[i] if !in_lanes(&vehicles[i]) => {
            let v = &vehicles[i];
            integrate(v.plant.held(&v.controls, h), &v.start, period, s).map(|run| vec![run])
        }
        lanes => fly_lanes(&lanes.iter().map(|&i| &vehicles[i]).collect::<Vec<_>>(), period, s),
    };
    let runs = crate::parallel::map(&items, threads, fly_item, &|_, _| {});
    let mut out: Vec<Option<Trajectory>> = vec![None; vehicles.len()];
    for (item, run) in items.iter().zip(runs) {
        for (&i, trajectory) in item.iter().zip(run?) {
            out[i] = Some(trajectory);
        }
    }
    Ok(out.into_iter().flatten().collect())
}

/// Up to [`LANES`] vehicles side by side (the module docs); the spare lanes fly copies of the last vehicle.
fn fly_lanes(vehicles: &[&Vehicle], period: f64, s: &SimSettings) -> Result<Vec<Trajectory>> {
    let (grid, steps) = (Grid::new(period, s.steps_per_beat), s.validate(period)? as u64);
    let lane: [&Vehicle; LANES] = std::array::from_fn(|l| vehicles[l.min(vehicles.len() - 1)]);
    let slots = |v: &Vehicle| -> Vec<Slot> {
        (0..2 * s.steps_per_beat).map(|i| v.plant.slot_at(slot_time(i, grid.h()), &v.controls)).collect()
    };
    if lane.iter().all(|v| v.same_field(lane[0])) {
        let table = slots(lane[0]);
        return pulp::Arch::new().dispatch(Lanes {
            table: &table,
            lane: &lane,
            real: vehicles.len(),
            grid: &grid,
            steps,
            s,
        });
    }
    // One table per field; lane `l` reads table `which[l]`.
    let (mut tables, mut which) = (Vec::<Vec<Slot>>::new(), [0; LANES]);
    for l in 0..LANES {
        which[l] = match (0..l).find(|&j| lane[j].same_field(lane[l])) {
            Some(j) => which[j],
            None => {
                tables.push(slots(lane[l]));
                tables.len() - 1
            }
        };
    }
    let table: Vec<LaneSlots<LANES>> =
        (0..2 * s.steps_per_beat).map(|i| LaneSlots::new(std::array::from_fn(|l| &tables[which[l]][i]))).collect();
    pulp::Arch::new().dispatch(Lanes { table: &table, lane: &lane, real: vehicles.len(), grid: &grid, steps, s })
}

/// [`fly_on`]'s arguments, as [`pulp::Arch::dispatch`] takes them: it compiles [`fly_on`], inlined whole,
/// for the widest vector instructions the CPU has (the same arithmetic on each: the fused multiply-adds are
/// correctly rounded wherever they are computed, so every CPU gives the same bits).
struct Lanes<'a, C> {
    table: &'a [C],
    lane: &'a [&'a Vehicle; LANES],
    real: usize,
    grid: &'a Grid,
    steps: u64,
    s: &'a SimSettings,
}

impl<C: Coefficients> pulp::WithSimd for Lanes<'_, C> {
    type Output = Result<Vec<Trajectory>>;

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _: S) -> Self::Output {
        fly_on(self.table, self.lane, self.real, self.grid, self.steps, self.s)
    }
}

/// The lanes' `n` RK4 steps on the slots `table` (one per half-step phase), `real` of them vehicles of the
/// batch: each checked against the model's domain and sampled as [`crate::integrate::sampled::integrate`]
/// does for a vehicle alone.
#[inline(always)]
fn fly_on<C: Coefficients>(
    table: &[C],
    lane: &[&Vehicle; LANES],
    real: usize,
    grid: &Grid,
    n: u64,
    s: &SimSettings,
) -> Result<Vec<Trajectory>> {
    let mut x = [0.0; WIDTH];
    for (l, v) in lane.iter().enumerate() {
        for i in 0..4 {
            x[i * LANES + l] = v.start[i];
        }
    }
    let mut runs = (0..real)
        .map(|l| {
            let mut samples = reserve(n as usize / s.decimate + 2)?;
            samples.push(Sample { t: 0.0, x: lane[l].start });
            Ok(Trajectory { samples, diverged: None })
        })
        .collect::<Result<Vec<_>>>()?;
    let mut live = [false; LANES];
    live[..real].fill(true);
    let field = LaneField { table, lane, fresh: std::cell::Cell::new(true) };
    // The step within the beat and the steps since the last sample, counted rather than divided out of
    // `k` at every step (two integer divisions were a tenth of a step).
    let (mut in_beat, mut since) = (0, 0);
    for k in 0..n {
        if k % crate::cancel::POLL_EVERY == 0 {
            if let Err(e) = crate::cancel::check() {
                for (run, _) in runs.iter_mut().zip(live).filter(|(_, on)| *on) {
                    run.diverged = Some(e.clone());
                }
                break;
            }
        }
        let mut next = rk4_step_on(&field, grid.time(k), &x, grid.h(), Some(grid.halves_in_beat(in_beat)));
        in_beat = if in_beat + 1 == s.steps_per_beat { 0 } else { in_beat + 1 };
        // Every lane inside the limits is one comparison a number, side by side (a NaN or an infinity fails
        // it too); lane by lane only when one is not.
        let inside = (0..WIDTH).fold(true, |all, j| all & (next[j].abs() <= LIMITS[j / LANES]));
        if !inside {
            for l in 0..LANES {
                let state = lane_state(&next, l);
                if !in_domain(&state) {
                    if live[l] {
                        runs[l].diverged = Some(Error::Diverged { time: grid.time(k + 1), state: state.to_vec() });
                        live[l] = false;
                    }
                    // The lane stops; it keeps a state the field means something at while the others fly on.
                    for i in 0..4 {
                        next[i * LANES + l] = x[i * LANES + l];
                    }
                }
            }
        }
        x = next;
        since += 1;
        if since == s.decimate || k + 1 == n {
            since = 0;
            for (l, run) in runs.iter_mut().enumerate().filter(|(l, _)| live[*l]) {
                run.samples.push(Sample { t: grid.time(k + 1), x: lane_state(&x, l) });
            }
        }
        if !live.contains(&true) {
            break;
        }
    }
    Ok(runs)
}

/// Lane `l`'s state.
#[inline(always)]
fn lane_state(x: &[f64; WIDTH], l: usize) -> State {
    [x[l], x[LANES + l], x[2 * LANES + l], x[3 * LANES + l]]
}

/// The field of [`LANES`] vehicles on their slots; the first evaluation is each vehicle's field as
/// derived, as it is for a vehicle alone ([`crate::model::phase`]).
struct LaneField<'a, C> {
    table: &'a [C],
    lane: &'a [&'a Vehicle; LANES],
    fresh: std::cell::Cell<bool>,
}

impl<C: Coefficients> GridField<WIDTH> for LaneField<'_, C> {
    #[inline(always)]
    fn at(&self, t: f64, half: Option<usize>, x: &[f64; WIDTH]) -> [f64; WIDTH] {
        let fresh = self.fresh.replace(false);
        let slots = half.and_then(|i| self.table.get(i)).filter(|_| !fresh);
        let mut out = [0.0; WIDTH];
        match slots {
            // The flat state is the rows of lanes, viewed as such (no copy).
            Some(k) => *bytemuck::cast_mut::<_, [[f64; LANES]; 4]>(&mut out) = rates_lanes(k, bytemuck::cast_ref(x)),
            None => {
                for (l, v) in self.lane.iter().enumerate() {
                    let d = v.plant.rhs(t, &lane_state(x, l), &v.controls);
                    for i in 0..4 {
                        out[i * LANES + l] = d[i];
                    }
                }
            }
        }
        out
    }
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

    /// The largest difference between two runs' states, relative to `1 + |x|` of each component, after
    /// checking that they have the same times and the same ending.
    fn apart(a: &Trajectory, b: &Trajectory) -> f64 {
        assert_eq!(
            a.samples.iter().map(|x| x.t).collect::<Vec<_>>(),
            b.samples.iter().map(|x| x.t).collect::<Vec<_>>()
        );
        assert_eq!(a.diverged.is_some(), b.diverged.is_some());
        let pairs = a.samples.iter().zip(&b.samples).flat_map(|(p, q)| p.x.iter().zip(q.x));
        pairs.map(|(p, q)| (p - q).abs() / (1.0 + p.abs())).fold(0.0, f64::max)
    }

    /// A lane differs from its vehicle flown alone by the rounding of the fused sine and cosine, grown
    /// along an open-loop unstable run: measured up to 3e-15 here, bounded at 1e-12 (a fault in the
    /// lanes' field is of the order of the field itself).
    const LANE_ROUNDING: f64 = 1e-12;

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
            let d = apart(run, &alone);
            eprintln!("lane against alone: {d:e}");
            assert!(d < LANE_ROUNDING, "{d:e}");
            // In a batch of its own it is the same numbers to the bit: a lane does not see its neighbours.
            assert_eq!(run, &fly(std::slice::from_ref(v), &s, 1).unwrap()[0]);
            // The samples line up across the batch.
            assert_eq!(
                run.samples.iter().map(|x| x.t).collect::<Vec<_>>(),
                serial[0].samples.iter().map(|x| x.t).collect::<Vec<_>>()
            );
        }
    }

    #[test]
    fn lanes_shared_or_not_fly_each_vehicle_as_alone_and_a_divergence_stops_only_its_own() {
        // 9 vehicles of one field from spread starts (a full run of lanes sharing slots, then one more),
        // one with body loads (flown alone), Model 2 vehicles of their own wing masses, and one that
        // leaves the domain at once, among lanes of other vehicles.
        let m1 = Plant::new(Params::default(), Model::M1).unwrap();
        let c = [0.0, 0.46, 0.0];
        let mut vs: Vec<Vehicle> = (0..9)
            .map(|i| Vehicle { plant: m1.clone(), controls: c, start: [0.01 * i as f64, -0.02, 1.55, 0.1] })
            .collect();
        let mut p = Params::default();
        p.vehicle.body_forces = true;
        vs.push(Vehicle { plant: Plant::new(p, Model::M1).unwrap(), controls: c, start: [0.3, 0.0, 1.5, 0.0] });
        vs.extend(vehicles());
        vs.insert(12, Vehicle { plant: m1.clone(), controls: c, start: [49.0, 49.0, 1.55, 9000.0] });
        let s = SimSettings { duration: 0.3, steps_per_beat: 60, decimate: 7 };
        let runs = fly(&vs, &s, 1).unwrap();
        assert_eq!(runs, fly(&vs, &s, 2).unwrap());
        for (i, (v, run)) in vs.iter().zip(&runs).enumerate() {
            let alone = integrate(v.plant.held(&v.controls, v.plant.period() / 60.0), &v.start, v.plant.period(), &s);
            let alone = alone.unwrap();
            if v.plant.slot_is_whole_field() {
                let d = apart(run, &alone);
                assert!(d < LANE_ROUNDING, "{i}: {d:e}");
                assert_eq!(run, &fly(std::slice::from_ref(v), &s, 1).unwrap()[0], "{i}");
            } else {
                assert_eq!(run, &alone, "{i}: flown alone"); // the body loads'
            }
        }
        assert!(matches!(runs[12].diverged, Some(Error::Diverged { .. })), "{:?}", runs[12].diverged);
        assert!(runs.iter().enumerate().all(|(i, r)| i == 12 || r.diverged.is_none()));
        // The lanes' field itself, lane by lane, against the single vehicle's for every phase, with a
        // lane whose θ is beyond the inline sin and cos.
        let h = m1.period() / 60.0;
        let slots: Vec<Slot> = (0..8).map(|i| m1.slot_at(slot_time(i, h), &c)).collect();
        let m2 = &vs[10].plant;
        let lanes = LaneSlots::<LANES>::new(std::array::from_fn(|l| if l % 2 == 0 { &slots[l] } else { &slots[0] }));
        let x: [[f64; LANES]; 4] = std::array::from_fn(|i| {
            std::array::from_fn(|l| {
                [0.1 * l as f64, -0.3, 1.5 + 0.2 * l as f64, 0.7][i] * if l == 5 { 1e6 } else { 1.0 }
            })
        });
        // To rounding: a few units in the last place of the largest term, since the products and sums are
        // fused in the lanes and not alone.
        let close = |one: State, lanes: [f64; 4], l: usize| {
            let scale = one.iter().fold(1.0f64, |a, v| a.max(v.abs()));
            for i in 0..4 {
                assert!((one[i] - lanes[i]).abs() <= 1e-14 * scale, "lane {l}, {i}: {one:?} vs {lanes:?}");
            }
        };
        let d = rates_lanes(&lanes, &x);
        for l in 0..LANES {
            let one = (if l % 2 == 0 { &slots[l] } else { &slots[0] }).rates(&lane_state_of(&x, l), None, None);
            close(one, [d[0][l], d[1][l], d[2][l], d[3][l]], l);
        }
        let s2 = m2.slot_at(0.3 * h, &c);
        let d2 = rates_lanes(&s2, &x);
        for l in 0..LANES {
            close(s2.rates(&lane_state_of(&x, l), None, None), [d2[0][l], d2[1][l], d2[2][l], d2[3][l]], l);
        }
    }

    /// A vehicle without aerodynamic loads beside the same vehicle with them: the same parameters and
    /// controls, not the same field, so each flies on its own slots (in lanes whose aerodynamic
    /// coefficients are zero for the one without), as it would alone.
    #[test]
    fn a_vehicle_without_aerodynamics_does_not_share_the_slots_of_one_with() {
        let c = [0.0, 0.46, 0.0];
        let s = SimSettings { duration: 0.1, steps_per_beat: 50, decimate: 5 };
        for model in [Model::M1, Model::M2] {
            let with = Plant::new(Params::default(), model).unwrap();
            let start = [0.05, -0.02, 1.55, 0.1];
            let vs: Vec<Vehicle> = [with.clone(), with.clone().without_aero(), with]
                .into_iter()
                .map(|plant| Vehicle { plant, controls: c, start })
                .collect();
            let runs = fly(&vs, &s, 1).unwrap();
            for (i, (v, run)) in vs.iter().zip(&runs).enumerate() {
                let h = v.plant.period() / 50.0;
                let alone = integrate(v.plant.held(&v.controls, h), &v.start, v.plant.period(), &s).unwrap();
                let d = apart(run, &alone);
                assert!(d < LANE_ROUNDING, "{model:?} vehicle {i}: {d:e}");
            }
            assert!(apart(&runs[0], &runs[1]) > 1e-6, "{model:?}: the loads make a difference");
        }
    }

    fn lane_state_of(x: &[[f64; LANES]; 4], l: usize) -> State {
        [x[0][l], x[1][l], x[2][l], x[3][l]]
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
