//! Cooperative cancellation of long computations: a caller that may stop waiting (a service request, a
//! server shutting down) runs the work inside [`cancellable`] with flags it can set from another thread;
//! every stepper polls them every [`POLL_EVERY`] grid steps and stops with [`Error::Cancelled`]. The flags
//! are per thread and scoped, so core keeps no global state and code outside a scope pays one
//! thread-local read per poll.

use crate::error::{Error, Result};
use std::cell::RefCell;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Grid steps between polls (a poll is a few nanoseconds; a grid step of Model 2 about 0.6 µs).
pub const POLL_EVERY: u64 = 64;

thread_local! {
    static FLAGS: RefCell<Vec<Arc<AtomicBool>>> = const { RefCell::new(Vec::new()) };
}

/// Runs `f` on this thread with `flags` watched: once any is set, the steppers inside `f` stop with
/// [`Error::Cancelled`]. Scopes nest; the flags are dropped when `f` returns.
pub fn cancellable<T>(flags: &[Arc<AtomicBool>], f: impl FnOnce() -> T) -> T {
    let n = FLAGS.with(|s| {
        let mut s = s.borrow_mut();
        s.extend(flags.iter().cloned());
        flags.len()
    });
    struct Pop(usize);
    impl Drop for Pop {
        fn drop(&mut self) {
            FLAGS.with(|s| {
                let mut s = s.borrow_mut();
                let keep = s.len().saturating_sub(self.0);
                s.truncate(keep);
            });
        }
    }
    let _pop = Pop(n);
    f()
}

/// [`Error::Cancelled`] if a watched flag is set.
#[inline]
pub fn check() -> Result<()> {
    if FLAGS.with(|s| s.borrow().iter().any(|f| f.load(Ordering::Relaxed))) {
        Err(Error::Cancelled)
    } else {
        Ok(())
    }
}

/// The flags this thread watches, to hand to threads it spawns for the same work.
pub fn watched() -> Vec<Arc<AtomicBool>> {
    FLAGS.with(|s| s.borrow().clone())
}
