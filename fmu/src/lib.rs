//! # hawkmoth-fmu
//!
//! The hawkmoth plant, its LQ servo and the closed loop as FMI 2.0 and FMI 3.0 co-simulation FMUs, from
//! one binary. The C ABI is written here by hand (`fmi2.rs`, `fmi3.rs`): every function of
//! `fmi2Functions.h` and `fmi3Functions.h` is exported; those we do not support log and return an error.
//! Every entry point catches panics, so none crosses into the importer. The model is chosen at
//! instantiation by its GUID / instantiation token.

mod abi;
pub mod description;
pub mod fmi2;
pub mod fmi3;
pub mod instance;
pub mod models;
pub mod ssp;
pub mod variables;
