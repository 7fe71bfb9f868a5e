//! Progress on standard error for anything that can take over a second: a bar when the total is known, a
//! spinner with the current step otherwise. Drawn only when standard error is a terminal (indicatif hides
//! itself otherwise), so pipes, logs and tests see nothing.

use indicatif::{ProgressBar, ProgressStyle};
use std::time::Duration;

/// A bar of `total` steps, labelled `what`.
pub fn bar(total: u64, what: &str) -> ProgressBar {
    let b = ProgressBar::new(total);
    b.set_style(
        ProgressStyle::with_template("{msg} [{bar:30}] {pos}/{len} {elapsed} (eta {eta})")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    b.set_message(what.to_string());
    b
}

/// A spinner labelled `what`, ticking on its own; [`ProgressBar::set_message`] names the current step.
pub fn spinner(what: &str) -> ProgressBar {
    let b = ProgressBar::new_spinner();
    b.set_style(ProgressStyle::with_template("{spinner} {elapsed} {msg}").expect("a valid template"));
    b.set_message(what.to_string());
    b.enable_steady_tick(Duration::from_millis(120));
    b
}
