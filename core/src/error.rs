//! The one error type of the core crate.

use thiserror::Error;

/// Everything that can go wrong in the physics and the analysis.
///
/// Each variant carries the offending value, so a caller (CLI, service, FMU) can report it verbatim.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is NaN or infinite.
    #[error("parameter `{name}` must be finite, got {value}")]
    NotFinite {
        /// Parameter name, as in [`crate::model::params::PARAMETERS`].
        name: &'static str,
        /// The rejected value.
        value: f64,
    },
    /// A parameter is outside its physical range.
    #[error("parameter `{name}` = {value} is out of range: {expected}")]
    OutOfRange {
        /// Parameter name.
        name: &'static str,
        /// The rejected value (SI units, radians).
        value: f64,
        /// The rule it broke, for the message.
        expected: &'static str,
    },
    /// A parameter is outside its interval.
    #[error("parameter `{name}` = {value} is outside {}{lo}, {hi}{}", if *closed { "[" } else { "(" }, if *closed { "]" } else { ")" })]
    Range {
        /// Parameter name.
        name: &'static str,
        /// The rejected value (in the parameter's public unit: degrees for `_deg` names).
        value: f64,
        /// Lower end.
        lo: f64,
        /// Upper end.
        hi: f64,
        /// Whether the ends belong to the interval.
        closed: bool,
    },
    /// A name that does not exist: a parameter, a model, a fidelity, a feedback kind, a state or command.
    #[error("unknown {kind} `{got}` (expected one of: {expected})")]
    UnknownName {
        /// What kind of name (`parameter`, `model`, ...).
        kind: &'static str,
        /// The name that was given (long inputs shortened).
        got: String,
        /// The valid names, comma-separated.
        expected: String,
    },
    /// Text that does not read as what it should be (a number, `NAME=VALUE`).
    #[error("`{name}`: cannot read `{input}`: {expected}")]
    Parse {
        /// The field or option.
        name: String,
        /// The text given (long inputs shortened).
        input: String,
        /// What was expected.
        expected: &'static str,
    },
    /// A list of the wrong length.
    #[error("`{name}` needs exactly {expected} entries, got {got}")]
    Length {
        /// The list (`Q`, `R`, ...).
        name: &'static str,
        /// Entries given.
        got: usize,
        /// Entries needed.
        expected: usize,
    },
    /// An option that is not numeric is unusable (a setting that does not apply, a file of the wrong kind).
    #[error("invalid `{name}`: {expected}")]
    Setting {
        /// The option.
        name: &'static str,
        /// What is allowed.
        expected: &'static str,
    },
    /// A state vector entry is NaN, infinite or beyond the model's domain.
    #[error(
        "state component `{name}` must be finite and at most {bound} in magnitude (the model's domain), got {value}"
    )]
    BadState {
        /// State name (`u`, `w`, `theta`, `q`).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The domain's bound on its magnitude ([`crate::model::limits::LIMITS`]).
        bound: f64,
    },
    /// Newton iteration for the trim did not reach the tolerance.
    #[error("trim did not converge after {iterations} iterations (residual {residual:.3e})")]
    TrimNotConverged {
        /// Iterations performed.
        iterations: usize,
        /// Norm of the residual state derivative at the last iterate.
        residual: f64,
    },
    /// A simulation left the region where the model means anything (or produced NaN).
    #[error("simulation diverged at t = {time:.6} s (state {state:?})")]
    Diverged {
        /// Time of the first bad sample.
        time: f64,
        /// The state at that time.
        state: Vec<f64>,
    },
    /// The caller stopped the computation ([`crate::cancel`]).
    #[error("cancelled: the caller stopped waiting (or the server is shutting down)")]
    Cancelled,
    /// The memory a run's samples need could not be reserved before it started.
    #[error("out of memory: the run's {samples} samples need {mib:.0} MiB, which could not be reserved (raise decimate or shorten duration)")]
    OutOfMemory {
        /// Samples the run would keep.
        samples: usize,
        /// Their size (MiB).
        mib: f64,
    },
    /// A model input (a control, a torque) is unusable.
    #[error("input `{name}` = {value}: {expected}")]
    BadInput {
        /// Input name, as the model declares it.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        expected: &'static str,
    },
    /// An integrator or simulation option is unusable.
    #[error("invalid simulation setting `{name}` = {value}: {expected}")]
    BadSetting {
        /// Setting name (`duration`, `steps_per_beat`, ...).
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        expected: &'static str,
    },
    /// The Riccati equation has no stabilising solution, or the solver could not find it.
    #[error("no stabilising Riccati solution: {reason}")]
    NoStabilizingSolution {
        /// What was found (uncontrollable mode, undetectable mode, no convergence, ...).
        reason: String,
    },
    /// A weight of an LQ design is unusable.
    #[error("bad LQ weight `{name}[{index}]` = {value}: {expected}")]
    BadWeight {
        /// `Q` or `R`.
        name: &'static str,
        /// Position on the diagonal.
        index: usize,
        /// The rejected value.
        value: f64,
        /// The rule it broke.
        expected: &'static str,
    },
    /// A design request that no weight choice can meet.
    #[error("design target not reachable: {0}")]
    Unreachable(String),
    /// No periodic orbit of the time-periodic model hovers: the hover controls would leave the stroke's
    /// domain.
    #[error(
        "no periodic orbit with the requested beat mean (hover, or the steady climb or forward flight asked for) exists for this vehicle (wing_mass = {wing_mass} kg): `{control}` at {value_deg:.2} deg: {reason}"
    )]
    NoHoverOrbit {
        /// The control that ran out of its range (`phi_0`, `alpha_m`, `alpha_0`).
        control: &'static str,
        /// Its value at the last iterate (degrees).
        value_deg: f64,
        /// Mass of one wing (kg), the usual cause.
        wing_mass: f64,
        /// Why the search stopped there.
        reason: &'static str,
    },
    /// A linear-algebra step failed (singular matrix and the like).
    #[error("numerical failure: {0}")]
    Numerical(&'static str),
}

/// What kind of failure an error is, so each adapter maps it to its own form (a gRPC status, a Python
/// exception, an exit code) from one classification.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ErrorKind {
    /// The caller's input is outside the model's domain: a value, a name, a setting.
    Input,
    /// The input is well formed but has no answer: no hover orbit, no trim, no stabilising design, a
    /// numerical dead end.
    NoSolution,
    /// A run left the model's domain.
    Diverged,
    /// The caller stopped the work.
    Cancelled,
    /// The work needs more memory than the process can have.
    Memory,
}

impl Error {
    /// The kind of this failure.
    pub fn kind(&self) -> ErrorKind {
        match self {
            Error::NotFinite { .. }
            | Error::OutOfRange { .. }
            | Error::UnknownName { .. }
            | Error::Range { .. }
            | Error::Parse { .. }
            | Error::Length { .. }
            | Error::Setting { .. }
            | Error::BadState { .. }
            | Error::BadSetting { .. }
            | Error::BadInput { .. }
            | Error::BadWeight { .. } => ErrorKind::Input,
            Error::NoHoverOrbit { .. }
            | Error::Unreachable(_)
            | Error::TrimNotConverged { .. }
            | Error::NoStabilizingSolution { .. }
            | Error::Numerical(_) => ErrorKind::NoSolution,
            Error::Diverged { .. } => ErrorKind::Diverged,
            Error::Cancelled => ErrorKind::Cancelled,
            Error::OutOfMemory { .. } => ErrorKind::Memory,
        }
    }
}

/// The user's text as an error message repeats it: whole if short, else its first 60 characters and its
/// length, so that a message stays readable (and fits a gRPC status) whatever was sent. Control and
/// bidirectional-formatting characters are written as `\u{…}` escapes: echoed raw, they could rewrite a
/// terminal or reorder the text a reader sees.
pub fn echo(input: &str) -> String {
    const MAX: usize = 60;
    let n = input.chars().count();
    let mut out: String = input.chars().take(MAX).map(visible).collect();
    if n > MAX {
        out.push_str(&format!("… ({n} characters)"));
    }
    out
}

/// `c` as it may appear in a message: itself, or its `\u{…}` escape if it is a control or a
/// bidirectional-formatting character.
fn visible(c: char) -> String {
    let bidi = matches!(c, '\u{061c}' | '\u{200e}' | '\u{200f}' | '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}');
    if c.is_control() || bidi {
        c.escape_unicode().to_string()
    } else {
        c.to_string()
    }
}

/// Result alias for the core crate.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::echo;

    #[test]
    fn echo_escapes_control_and_bidirectional_characters_and_bounds_the_length() {
        assert_eq!(echo("s\u{1b}[2J\u{0}x\u{202e}y"), "s\\u{1b}[2J\\u{0}x\\u{202e}y");
        assert_eq!(echo("ordinary text, ünïcode"), "ordinary text, ünïcode");
        let long = "a".repeat(100);
        assert_eq!(echo(&long), format!("{}… (100 characters)", "a".repeat(60)));
    }
}
