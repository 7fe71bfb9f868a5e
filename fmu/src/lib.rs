//! # hawkmoth-fmu
//!
//! The hawkmoth plants, its LQ servo and the closed loop as FMI 2.0 and FMI 3.0 FMUs (co-simulation and
//! model exchange), from one binary. The C ABI is written here by hand, in one module, [`ffi`] (`fmi2`,
//! `fmi3` and what they share): every function of `fmi2Functions.h` and `fmi3Functions.h` is exported;
//! those we do not support log and return an error. Every entry point catches panics, so none crosses
//! into the importer. The model is chosen at instantiation by its GUID / instantiation token. `unsafe`
//! is refused everywhere but in `ffi`.

#![deny(unsafe_code)]

pub mod description;
#[allow(unsafe_code)] // the C ABI: raw pointers from the importer, each use under the module's contract
pub mod ffi;
pub mod instance;
pub mod models;
pub mod ssp;
pub mod units;
pub mod variables;
