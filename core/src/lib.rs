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
//! use hawkmoth::{averaging::Averaged, dynamics::{Model, Plant}, params::Params, trim, linearize};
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

pub mod aero;
pub mod averaging;
pub mod batch;
pub mod beatmap;
pub mod cancel;
pub mod closed_loop;
pub mod control;
pub mod dual;
pub mod dynamics;
pub mod envelope;
mod error;
pub mod flight;
pub mod floquet;
pub mod frames;
pub mod kinematics;
pub mod linearize;
pub mod model3;
pub mod parallel;
pub mod params;
pub mod periodic;
pub mod phase;
pub mod robustness;
pub mod scenario;
pub mod sim;
pub mod stepper;
pub mod studies;
pub mod trim;
pub mod validity;

pub use error::{echo, Error, ErrorKind, Result};
