//! Independent pieces of work spread over threads: the grid points of a validity map, the vehicles of a
//! batch. Threads take the next piece as they finish one, so uneven pieces balance; results come back in
//! the items' order, the same whatever the thread count; the caller's cancellation flags
//! ([`crate::cancel`]) follow the work onto the threads.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// `f` applied to every item on at most `threads` threads, in the items' order; `done(k, n)` is called
/// after each of the `n` items finishes (`k` counts them).
pub fn map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
    done: &(dyn Fn(usize, usize) + Sync),
) -> Vec<R> {
    let (next, finished) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let results: Vec<Mutex<Option<R>>> = items.iter().map(|_| Mutex::new(None)).collect();
    let flags = crate::cancel::watched();
    std::thread::scope(|s| {
        for _ in 0..threads.clamp(1, items.len().max(1)) {
            s.spawn(|| {
                crate::cancel::cancellable(&flags, || loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    let r = f(item);
                    *results[i].lock().expect("no panic while holding") = Some(r);
                    done(finished.fetch_add(1, Ordering::Relaxed) + 1, items.len());
                })
            });
        }
    });
    results.into_iter().map(|r| r.into_inner().expect("no panic while holding").expect("every item ran")).collect()
}
