//! A vector field as the phase-locked steppers evaluate it ([`crate::integrate::stepper`]): told the stage's
//! place on the grid besides its time.

/// A field `ẋ = f(t, x)` as a phase-locked stepper evaluates it: told, besides the stage's time, the stage's
/// index on the half-step grid within the beat (`Some(i)`: the time `i h/2` of the beat; `None` off the
/// grid), so that a field that keeps what depends on the phase alone finds it without working the index out
/// of the time. Any closure `Fn(f64, &[f64; N]) -> [f64; N]` is one, ignoring the index.
pub trait GridField<const N: usize> {
    /// `ẋ` at time `t`, half-step index `half`, state `x`.
    fn at(&self, t: f64, half: Option<usize>, x: &[f64; N]) -> [f64; N];
}

impl<const N: usize, F: Fn(f64, &[f64; N]) -> [f64; N]> GridField<N> for F {
    #[inline]
    fn at(&self, t: f64, _half: Option<usize>, x: &[f64; N]) -> [f64; N] {
        self(t, x)
    }
}

/// A closure `f(t, half, x)` that reads the half-step index, as a [`GridField`].
#[derive(Debug, Clone, Copy)]
pub struct Staged<F>(F);

/// `f(t, half, x)` as a [`GridField`].
#[inline]
pub fn staged<const N: usize, F: Fn(f64, Option<usize>, &[f64; N]) -> [f64; N]>(f: F) -> Staged<F> {
    Staged(f)
}

impl<const N: usize, F: Fn(f64, Option<usize>, &[f64; N]) -> [f64; N]> GridField<N> for Staged<F> {
    #[inline]
    fn at(&self, t: f64, half: Option<usize>, x: &[f64; N]) -> [f64; N] {
        (self.0)(t, half, x)
    }
}
