//! The one fixed-step integrator of every simulation of the time-periodic model.
//!
//! RK4 on a grid locked to the wing beat: grid point `k` is the time `t = k h` with `h = T / steps_per_beat`,
//! so every beat is integrated at the same wing phases. Every caller (open-loop runs, closed-loop
//! scenarios, the beat map, Floquet shooting, service sessions, the FMUs) advances through a [`Stepper`],
//! which checks every new state against [`LIMITS`] and stops with [`Error::Diverged`] (time and state)
//! instead of carrying a non-finite or meaningless state on.
//!
//! The state is `[f64; N]`: the body state `[u, w, θ, q]` first, then whatever a caller integrates with
//! it (servo integrators, inertial position); only the body state is held to [`LIMITS`], the rest must
//! be finite. [`Stepper::state_at`] gives the state at any time between grid points by a partial RK4 step
//! from the last grid point, without moving the grid, so an off-grid communication point is exact and the
//! next step is still phase-locked.
//!
//! [`AnyStepper`] is a [`Stepper`] for a model known only as a `dyn Periodic`, its state padded to a fixed
//! size: the same RK4 step, grid and domain check (the body state `[u, w, θ, q]`, which every model has
//! first, held to [`LIMITS`], everything finite), so a model stepped through it gives the same bits as
//! through its own typed stepper.

use crate::error::{Error, Result};
use crate::integrate::rk4::{rk4_step, rk4_step_on};
use crate::model::grid_field::GridField;
use crate::model::limits::LIMITS;
use crate::model::periodic::{Periodic, MAX_STATES};
use crate::model::phase::PhaseCache;
use crate::model::wind::Air;

/// A time grid locked to the wing beat: `steps_per_beat` points per beat of `period`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    h: f64,
    /// Grid points per second.
    rate: f64,
    /// Grid points per beat.
    steps_per_beat: u64,
}

impl Grid {
    /// `steps_per_beat` points per beat of `period` (s).
    pub fn new(period: f64, steps_per_beat: usize) -> Self {
        Grid {
            h: period / steps_per_beat as f64,
            rate: steps_per_beat as f64 / period,
            steps_per_beat: steps_per_beat as u64,
        }
    }

    /// The half-step indices within the beat (`i h/2`, [`GridField`]) of the three stage times of the step
    /// from grid point `k`: its start, its middle and its end.
    #[inline]
    pub fn halves(&self, k: u64) -> [usize; 3] {
        self.halves_in_beat((k % self.steps_per_beat) as usize)
    }

    /// [`Grid::halves`] of the step that is step `j` of its beat (`j` below the steps per beat), for a
    /// caller that counts the steps of the beat rather than divide at every step.
    #[inline(always)]
    pub fn halves_in_beat(&self, j: usize) -> [usize; 3] {
        let end = if j as u64 + 1 == self.steps_per_beat { 0 } else { 2 * j + 2 };
        [2 * j, 2 * j + 1, end]
    }

    /// Grid step (s).
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Time of grid point `k` (s): `k` over the points per second, which is `k / (steps_per_beat · f)`
    /// rounded once for a whole frequency `f` in hertz (0.01 s, where `3 h` is 0.009999999999999998).
    pub fn time(&self, k: u64) -> f64 {
        k as f64 / self.rate
    }
}

/// A phase-locked RK4 integrator of an `N`-component state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stepper<const N: usize> {
    grid: Grid,
    k: u64,
    x: [f64; N],
}

/// Whether `x` is a state the model means anything at: finite, body state inside [`LIMITS`].
#[inline]
pub fn in_domain<const N: usize>(x: &[f64; N]) -> bool {
    x.iter().all(|v| v.is_finite()) && x.iter().zip(LIMITS.iter()).all(|(v, l)| v.abs() <= *l)
}

impl<const N: usize> Stepper<N> {
    /// At point `k` of `grid` with state `x`.
    pub fn at(grid: Grid, k: u64, x: [f64; N]) -> Self {
        Stepper { grid, k, x }
    }

    /// At `t = 0` on the grid of `steps_per_beat` steps per beat of period `period`.
    pub fn new(period: f64, steps_per_beat: usize, x: [f64; N]) -> Self {
        Stepper::at(Grid::new(period, steps_per_beat), 0, x)
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        self.grid
    }

    /// Grid step (s).
    pub fn h(&self) -> f64 {
        self.grid.h
    }

    /// Grid points passed.
    pub fn k(&self) -> u64 {
        self.k
    }

    /// Time of the current grid point (s).
    pub fn time(&self) -> f64 {
        self.grid.time(self.k)
    }

    /// The state at the current grid point.
    pub fn state(&self) -> &[f64; N] {
        &self.x
    }

    /// One grid step of `ẋ = f(t, x)`. A new state outside the model's domain is refused with
    /// [`Error::Diverged`] and nothing changes.
    #[inline]
    pub fn step(&mut self, f: &impl Fn(f64, &[f64; N]) -> [f64; N]) -> Result<&[f64; N]> {
        self.step_then(f, |_, _| {})
    }

    /// [`Stepper::step`] of a [`GridField`], told each stage's half-step index.
    #[inline]
    pub fn step_on(&mut self, f: &impl GridField<N>) -> Result<&[f64; N]> {
        self.step_then(f, |_, _| {})
    }

    /// One grid step, with `finish(start, end)` applied to the new state before it is checked (for parts
    /// of the state advanced otherwise than by RK4, such as a sampled servo's forward-Euler integrators).
    #[inline]
    pub fn step_then(
        &mut self,
        f: &impl GridField<N>,
        finish: impl FnOnce(&[f64; N], &mut [f64; N]),
    ) -> Result<&[f64; N]> {
        if self.k % crate::cancel::POLL_EVERY == 0 {
            crate::cancel::check()?;
        }
        let t = self.time();
        let mut next = rk4_step_on(f, t, &self.x, self.h(), Some(self.grid.halves(self.k)));
        finish(&self.x, &mut next);
        if !in_domain(&next) {
            return Err(Error::Diverged {
                time: self.grid.time(self.k + 1),
                state: next.iter().take(4).copied().collect(),
            });
        }
        self.x = next;
        self.k += 1;
        Ok(&self.x)
    }

    /// Grid steps needed to reach the last grid point at or before `t_end` (s) (a time within 1e-12
    /// relative of a grid point counts as on it).
    pub fn steps_to(&self, t_end: f64) -> u64 {
        let target = (t_end * self.grid.rate * (1.0 + 1e-12) + 1e-9).floor();
        if target <= self.k as f64 {
            0
        } else {
            target as u64 - self.k
        }
    }

    /// The state at `t` (s), at or after the current grid point and before the next: a partial RK4 step
    /// of length `t − k h` from the current grid point; the grid does not move.
    pub fn state_at(&self, t: f64, f: &impl Fn(f64, &[f64; N]) -> [f64; N]) -> Result<[f64; N]> {
        let Some(dt) = partial_step(t, self.time(), self.h())? else {
            return Ok(self.x);
        };
        let x = rk4_step(f, self.time(), &self.x, dt);
        if in_domain(&x) {
            Ok(x)
        } else {
            Err(Error::Diverged { time: t, state: x.iter().take(4).copied().collect() })
        }
    }
}

/// The length of the partial step from the grid point at `from` to `t` within a grid step `h`: `None` when
/// `t` is the grid point itself, an error when it is not before the next.
pub(crate) fn partial_step(t: f64, from: f64, h: f64) -> Result<Option<f64>> {
    let dt = t - from;
    if !(dt.is_finite() && dt >= 0.0 && dt <= h * (1.0 + 1e-9)) {
        return Err(Error::BadSetting {
            name: "time",
            value: t,
            expected: "a partial step must end between the current grid point and the next",
        });
    }
    Ok((dt > h * 1e-12).then_some(dt))
}

/// One wing beat of `ẋ = f(t, x)` from `x0` at `t = 0` on a grid of `steps` steps over `period`: the end
/// state and the beat mean (trapezoidal over the grid), calling `each` with every new grid state. The one
/// beat loop of the beat maps, orbits and hovers of every model.
pub fn one_beat<const N: usize>(
    period: f64,
    steps: usize,
    x0: &[f64; N],
    f: &impl GridField<N>,
    mut each: impl FnMut(&[f64; N]),
) -> Result<([f64; N], [f64; N])> {
    let mut stepper = Stepper::new(period, steps, *x0);
    let mut sum = [0.0; N];
    for _ in 0..steps {
        let x = *stepper.state();
        let next = stepper.step_on(f)?;
        for i in 0..N {
            sum[i] += 0.5 * (x[i] + next[i]);
        }
        each(next);
    }
    Ok((*stepper.state(), sum.map(|v| v / steps as f64)))
}

/// [`Stepper`] for a model known only as a `dyn Periodic`: its state, of the length the model declares,
/// padded into the narrowest of 4, 8 or [`MAX_STATES`] components that holds it (the padding stays zero,
/// since the field writes only the model's own components), with the [`PhaseCache`] of its grid. The
/// narrowest, because every RK4 stage sums over the padding too: Models 1 and 2 are 4, with an inertial
/// position riding along 6.
#[derive(Debug, Clone)]
pub struct AnyStepper {
    grid: Width,
    n: usize,
    cache: PhaseCache,
}

/// The grid stepper of an [`AnyStepper`], as wide as it needs.
#[derive(Debug, Clone, PartialEq)]
enum Width {
    Four(Stepper<4>),
    Eight(Stepper<8>),
    Most(Stepper<MAX_STATES>),
}

/// `$body` with `$s` the stepper of whichever [`Width`] `$w` is (one generic body, three widths).
macro_rules! on_width {
    ($w:expr, $s:ident => $body:expr) => {
        match $w {
            Width::Four($s) => $body,
            Width::Eight($s) => $body,
            Width::Most($s) => $body,
        }
    };
}

impl PartialEq for AnyStepper {
    /// The grid and the state (the cache holds nothing but what they determine).
    fn eq(&self, o: &Self) -> bool {
        (self.n, &self.grid) == (o.n, &o.grid)
    }
}

/// `x` padded with zeros to `N` components (`x` no longer).
fn pad<const N: usize>(x: &[f64]) -> [f64; N] {
    let mut padded = [0.0; N];
    padded[..x.len()].copy_from_slice(x);
    padded
}

impl AnyStepper {
    /// At point `k` of `grid` with state `x`. `x` must have at least four and at most [`MAX_STATES`]
    /// components.
    pub fn at(grid: Grid, k: u64, x: Vec<f64>) -> Result<Self> {
        AnyStepper::with_cache(grid, k, x, PhaseCache::new())
    }

    /// [`AnyStepper::at`] reusing a cache kept from an earlier stepper (a caller that holds the state between
    /// calls, such as a service session); [`AnyStepper::into_cache`] gives it back.
    pub fn with_cache(grid: Grid, k: u64, x: Vec<f64>, cache: PhaseCache) -> Result<Self> {
        let width = match x.len() {
            4 => Width::Four(Stepper::at(grid, k, pad(&x))),
            5..=8 => Width::Eight(Stepper::at(grid, k, pad(&x))),
            9..=MAX_STATES => Width::Most(Stepper::at(grid, k, pad(&x))),
            _ => return Err(Error::Length { name: "state", expected: 4, got: x.len() }),
        };
        Ok(AnyStepper { grid: width, n: x.len(), cache })
    }

    /// The cache, to keep for the next stepper on the same grid.
    pub fn into_cache(self) -> PhaseCache {
        self.cache
    }

    /// Grid points passed.
    pub fn k(&self) -> u64 {
        on_width!(&self.grid, g => g.k())
    }

    /// Time of the current grid point (s).
    pub fn time(&self) -> f64 {
        on_width!(&self.grid, g => g.time())
    }

    /// The state.
    pub fn state(&self) -> &[f64] {
        on_width!(&self.grid, g => &g.state()[..self.n])
    }

    /// Grid step (s).
    pub fn h(&self) -> f64 {
        self.grid().h()
    }

    /// The grid.
    pub fn grid(&self) -> Grid {
        on_width!(&self.grid, g => g.grid())
    }

    /// One grid step of `plant` with inputs `u` and the wind `air` held (checked by the caller). A new
    /// state outside the model's domain is refused with [`Error::Diverged`] and nothing changes.
    pub fn step(&mut self, plant: &dyn Periodic, u: &[f64], air: Air) -> Result<&[f64]> {
        self.step_riding(plant, u, air, &|_, _| {})
    }

    /// [`AnyStepper::step`] of a state that has more components than the model's: the ones after it ride
    /// along (such as the inertial position), their rates `ride(y, dy_rest)` from the whole state.
    pub fn step_riding(
        &mut self,
        plant: &dyn Periodic,
        u: &[f64],
        air: Air,
        ride: &impl Fn(&[f64], &mut [f64]),
    ) -> Result<&[f64]> {
        // The cache is borrowed beside the grid, not taken out and put back: it is large, and that moved it
        // twice a step.
        let field = riding(plant, &self.cache, self.h(), u, air, ride);
        step_width(&mut self.grid, self.n, &field)?;
        Ok(self.state())
    }

    /// The state at `t`, between this grid point and the next, of [`AnyStepper::step_riding`]'s field
    /// (a partial step; the grid does not move).
    pub fn state_at_riding(
        &self,
        t: f64,
        plant: &dyn Periodic,
        u: &[f64],
        air: Air,
        ride: &impl Fn(&[f64], &mut [f64]),
    ) -> Result<Vec<f64>> {
        self.state_at(t, &riding(plant, &self.cache, self.h(), u, air, ride))
    }

    /// One grid step of any field `dy = f(t, y)` on this state (a model with states riding along, such
    /// as the inertial position).
    pub fn step_with(&mut self, f: &impl Fn(f64, Option<usize>, &[f64], &mut [f64])) -> Result<&[f64]> {
        step_width(&mut self.grid, self.n, f)?;
        Ok(self.state())
    }

    /// The state at `t` (s), at or after the current grid point and before the next: a partial RK4 step
    /// from the current grid point; the grid does not move (as [`Stepper::state_at`]).
    pub fn state_at(&self, t: f64, f: &impl Fn(f64, Option<usize>, &[f64], &mut [f64])) -> Result<Vec<f64>> {
        let n = self.n;
        on_width!(&self.grid, g => {
            let field = padded(n, f);
            Ok(g.state_at(t, &|t, y| field.at(t, None, y))?[..n].to_vec())
        })
    }
}

/// One grid step of the `n`-component field `f` on whichever width `grid` is.
fn step_width(grid: &mut Width, n: usize, f: &impl Fn(f64, Option<usize>, &[f64], &mut [f64])) -> Result<()> {
    on_width!(grid, g => g.step_on(&padded(n, f)).map(|_| ()))
}

/// `plant`'s field through the phase cache with `u` and `air` held, and the rates of the states riding after
/// its own.
#[inline]
fn riding<'a>(
    plant: &'a dyn Periodic,
    cache: &'a PhaseCache,
    h: f64,
    u: &'a [f64],
    air: Air,
    ride: &'a impl Fn(&[f64], &mut [f64]),
) -> impl Fn(f64, Option<usize>, &[f64], &mut [f64]) + 'a {
    move |t, half, y, dy| {
        let n = plant.states().len();
        plant.rhs_cached(cache, h, t, half, &y[..n], u, air, &mut dy[..n]);
        ride(y, &mut dy[n..]);
    }
}

/// A slice field of `n` components, told the stage's half-step index ([`GridField`]), as a field of the
/// padded state of an [`AnyStepper`].
#[inline]
pub fn padded<const N: usize>(n: usize, f: &impl Fn(f64, Option<usize>, &[f64], &mut [f64])) -> impl GridField<N> + '_ {
    crate::model::grid_field::staged(move |t, half, y: &[f64; N]| {
        let mut dy = [0.0; N];
        f(t, half, &y[..n], &mut dy[..n]);
        dy
    })
}

#[cfg(test)]
mod tests {
    use super::Grid;

    #[test]
    fn grid_times_are_rounded_once() {
        // 30 Hz, 10 points per beat: 3 h reads 0.009999999999999998, the grid's time 0.01.
        let g = Grid::new(1.0 / 30.0, 10);
        assert_eq!(3.0 * g.h(), 0.009999999999999998);
        assert_eq!(g.time(3), 0.01);
        for k in 0..100_000u64 {
            // The nearest double to k / 300: a whole number of beats at whole seconds, and so on.
            assert_eq!(g.time(k), k as f64 / 300.0);
        }
    }
}
