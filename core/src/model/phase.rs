//! The field at the phases of a phase-locked grid, compiled once and reused every beat.
//!
//! On a grid of `n` RK4 steps per beat the field of Models 1 and 2 is evaluated at `2n` wing phases only:
//! the grid points and the midpoints between them. What depends on the phase alone — the stroke's angles
//! and rates, the wing frames, four of the field's six transcendental functions, Model 2's inertial terms
//! and mass matrix — is the same at the same phase in every beat while the stroke controls are held, so a
//! [`PhaseCache`] compiles the field there into a [`Slot`] the first time a phase is reached and serves it
//! again afterwards.
//!
//! The phase of a time on the half-step grid is taken within the beat: the time `s h/2` is served the
//! slot `s mod 2n`, computed at `(s mod 2n) h/2`. On the grid the time-periodic model is then
//! periodic to the bit, however long the run: beat 10⁶ sees the wing where beat 1 saw it, instead of at
//! `sin(ω t)` of a large `t` that has lost its last digits. Off the grid (a partial step to an off-grid
//! communication point) the slot is compiled at the time itself.

use crate::model::params::Stroke;
use crate::model::slot::Slot;
use std::cell::RefCell;

/// The field per half-step phase of one grid, for the stroke (with its controls) last asked for.
///
/// Not `Sync`: one cache per stepping loop. Changing the controls costs nothing (the slots of the old
/// controls are retired by a generation count, not cleared).
#[derive(Debug, Clone, Default)]
pub struct PhaseCache {
    inner: RefCell<(Option<Stroke>, Phases)>,
}

impl PhaseCache {
    /// An empty cache.
    pub fn new() -> Self {
        PhaseCache::default()
    }

    /// `then` applied to the slot at `t` for `stroke` on the grid of step `h`, from the cache on the
    /// half-step grid (compiling the slot with `compile(τ)` at its phase time `τ` the first time); `direct()`
    /// off the grid, and for a stroke other than the last one asked for: a slot pays off only where the
    /// phase comes back with the same controls, and a field whose controls change at every stage (a
    /// continuous servo's) is cheaper evaluated as derived. `half` is the time's half-step index within the
    /// beat when the caller knows it (a stepper, [`crate::model::grid_field::GridField`]); else it is worked
    /// out of the time.
    #[allow(clippy::too_many_arguments)] // the time, its index and grid, the stroke, and the three closures
    #[inline]
    pub fn with<R>(
        &self,
        t: f64,
        half: Option<usize>,
        h: f64,
        stroke: &Stroke,
        compile: impl Fn(f64) -> Slot,
        then: impl FnOnce(&Slot) -> R,
        direct: impl FnOnce() -> R,
    ) -> R {
        let mut c = self.inner.borrow_mut();
        let (key, phases) = &mut *c;
        if phases.h != h || key.as_ref() != Some(stroke) {
            phases.renew(stroke.period(), h);
            *key = Some(*stroke);
        }
        phases.with(t, half, compile, then, direct)
    }
}

/// The slots of one stroke on one grid.
#[derive(Debug, Clone, Default)]
pub(crate) struct Phases {
    h: f64,
    inv_half_h: f64,
    /// `2n` for a grid of `n` steps per beat; 0 when the step does not divide the beat (no caching).
    count: f64,
    inv_count: f64,
    generation: u64,
    slots: Vec<(u64, Slot)>,
    /// No call since the slots were renewed: the next one is evaluated as derived ([`PhaseCache::with`]).
    fresh: bool,
}

impl Phases {
    /// The slots of a stroke of period `period` on the grid of step `h`, none computed yet.
    pub(crate) fn new(period: f64, h: f64) -> Phases {
        let mut p = Phases::default();
        p.renew(period, h);
        p
    }

    fn renew(&mut self, period: f64, h: f64) {
        let halves = 2.0 * period / h;
        let count = halves.round();
        let locked = (2.0..=1e7).contains(&count) && (halves - count).abs() <= 1e-9 * count;
        self.count = if locked { count } else { 0.0 };
        self.inv_count = 1.0 / count;
        (self.h, self.inv_half_h) = (h, 2.0 / h);
        self.generation += 1;
        self.fresh = true;
        if self.slots.len() != self.count as usize {
            self.slots = vec![(0, Slot::default()); self.count as usize];
        }
    }

    /// [`PhaseCache::with`] for the stroke these slots belong to.
    #[inline]
    pub(crate) fn with<R>(
        &mut self,
        t: f64,
        half: Option<usize>,
        compute: impl Fn(f64) -> Slot,
        then: impl FnOnce(&Slot) -> R,
        direct: impl FnOnce() -> R,
    ) -> R {
        if self.fresh {
            self.fresh = false;
            return direct();
        }
        match half {
            Some(i) if i < self.slots.len() => {
                debug_assert!(
                    (t * self.inv_half_h - i as f64)
                        .rem_euclid(self.count)
                        .min(self.count - (t * self.inv_half_h - i as f64).rem_euclid(self.count))
                        < 1e-6,
                    "half-step index {i} is not the time {t}'s on this grid"
                );
                self.at(i, compute, then)
            }
            _ => self.with_time(t, compute, then, direct),
        }
    }

    /// [`Phases::with`] of a time whose index is not known.
    #[inline]
    fn with_time<R>(
        &mut self,
        t: f64,
        compute: impl Fn(f64) -> Slot,
        then: impl FnOnce(&Slot) -> R,
        direct: impl FnOnce() -> R,
    ) -> R {
        // Rounding and `mod 2n` by casts and floating-point products (exact for whole numbers below 2⁵³),
        // not libm's `round` and `floor` calls and an integer division, on the path of every stage; signed
        // casts, one instruction each where unsigned ones take several (a negative time fails the test below
        // either way).
        let halves = t * self.inv_half_h;
        let s = (halves + 0.5) as i64 as f64;
        if self.count == 0.0 || !(halves > -0.5 && (halves - s).abs() < 1e-6) {
            return direct();
        }
        let mut i = s - ((s * self.inv_count) as i64 as f64) * self.count;
        if i >= self.count {
            i -= self.count;
        } else if i < 0.0 {
            i += self.count;
        }
        self.at(i as i64 as usize, compute, then)
    }

    /// Slot `i` (below the slot count).
    #[inline]
    fn at<R>(&mut self, i: usize, compute: impl Fn(f64) -> Slot, then: impl FnOnce(&Slot) -> R) -> R {
        let (generation, h) = (self.generation, self.h);
        let slot = &mut self.slots[i];
        if slot.0 != generation {
            fill(slot, generation, i, h, compute);
        }
        then(&slot.1)
    }
}

/// Compiles slot `i` of the grid of step `h` (once per phase and controls: kept off the stepping path).
#[cold]
#[inline(never)]
fn fill(slot: &mut (u64, Slot), generation: u64, i: usize, h: f64, compute: impl Fn(f64) -> Slot) {
    *slot = (generation, compute(slot_time(i, h)));
}

/// The phase time of half-step slot `i` on the grid of step `h`, written as the steppers write their stage
/// times (`k h` and `k h + h/2`), so that the first beat sees the same field with or without the slots.
pub(crate) fn slot_time(i: usize, h: f64) -> f64 {
    (i / 2) as f64 * h + if i % 2 == 1 { 0.5 * h } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dynamics::{Model, Plant};
    use crate::model::params::Params;

    #[test]
    fn serves_each_phase_compiled_once_and_later_beats_periodic() {
        use crate::model::wind::Air;
        let p = Plant::new(Params::default(), Model::M2).unwrap();
        let c = [0.0, 0.46, 0.01];
        let n = 40;
        let h = p.period() / n as f64;
        let cache = PhaseCache::new();
        let x = [0.1, -0.2, 1.5, 0.3];
        let compiled = |t: f64| p.rates(&p.slot_at(t, &c), &x, None);
        // The first call with these controls is the field as derived; every later one the phase's slot,
        // compiled at the slot's own time.
        assert_eq!(p.rhs_cached_in(&cache, h, 0.0, None, &x, &c, Air::STILL), p.rhs(0.0, &x, &c));
        for k in 0..n {
            for t in [k as f64 * h, k as f64 * h + 0.5 * h] {
                assert_eq!(p.rhs_cached_in(&cache, h, t, None, &x, &c, Air::STILL), compiled(t));
            }
        }
        // Three beats on, the same phase gives the first beat's field exactly, and the direct field to
        // rounding; told the half-step index, the same.
        for k in 0..n {
            let t = (k + 3 * n) as f64 * h;
            let cached = p.rhs_cached_in(&cache, h, t, None, &x, &c, Air::STILL);
            assert_eq!(cached, compiled(k as f64 * h));
            assert_eq!(p.rhs_cached_in(&cache, h, t, Some(2 * k), &x, &c, Air::STILL), cached);
            let direct = p.rhs(t, &x, &c);
            for i in 0..4 {
                assert!((cached[i] - direct[i]).abs() <= 1e-10 * (1.0 + direct[i].abs()));
            }
        }
        // Off the grid, or with other controls, the field as derived.
        let t = 0.3 * h;
        assert_eq!(p.rhs_cached_in(&cache, h, t, None, &x, &c, Air::STILL), p.rhs(t, &x, &c));
        let c2 = [0.0, 0.5, 0.0];
        assert_eq!(p.rhs_cached_in(&cache, h, h, None, &x, &c2, Air::STILL), p.rhs(h, &x, &c2));
    }

    #[test]
    fn a_step_that_does_not_divide_the_beat_is_not_cached() {
        let p = Plant::new(Params::default(), Model::M1).unwrap();
        let c = [0.0, 0.46, 0.0];
        let h = p.period() / 40.3;
        let cache = PhaseCache::new();
        let x = [0.0; 4];
        let t = 100.0 * h;
        assert_eq!(p.rhs_cached_in(&cache, h, t, None, &x, &c, crate::model::wind::Air::STILL), p.rhs(t, &x, &c));
    }
}
