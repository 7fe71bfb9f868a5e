//! # hawkmoth
//!
//! The physics and analysis of a hovering flapping-wing micro air vehicle modelled after a hawkmoth,
//! as specified by the master's thesis *Modeling and Control of Flapping Wing Micro Aerial Vehicles*:
//! a 3-DOF longitudinal body under periodic quasi-steady wing forces, averaged over a wing beat, trimmed
//! at hover and linearised for control.
//!
//! Pure Rust, no I/O, no global state. Every deviation from the thesis is recorded in `docs/model.md`
//! with the equation it replaces.
//!
//! ```
//! use hawkmoth::{analysis::averaging::Averaged, model::dynamics::{Model, Plant}, model::params::Params, analysis::trim, analysis::linearize};
//! let plant = Plant::new(Params::default(), Model::M1)?;
//! let avg = Averaged::first(plant);
//! let t = trim::trim(&avg, 0.0)?;
//! let ss = linearize::linearize(&avg, &t);
//! assert!(ss.poles()?.iter().any(|p| p.re > 0.0)); // hover is open-loop unstable
//! # Ok::<(), hawkmoth::Error>(())
//! ```

#![deny(missing_docs)]

/// The linear algebra every matrix of this crate is held in, for callers that name its types.
pub use nalgebra;

pub mod analysis;
pub mod cancel;
pub mod checksum;
pub mod control;
mod error;
pub mod flight;
pub mod integrate;
pub mod model;
mod names;
pub mod parallel;
pub mod studies;
pub mod vehicle;

pub use error::{echo, Error, ErrorKind, Result};
