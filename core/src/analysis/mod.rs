//! What is computed about the model without a controller: averaging (first and second order), trim,
//! linearisation, the exact hover and beat map, shooting for periodic orbits and their Floquet
//! multipliers, the flight envelope. Imports only from [`crate::model`] and [`crate::integrate`].

pub mod averaging;
pub mod beatmap;
pub mod driven;
pub mod envelope;
pub mod floquet;
pub mod linearize;
pub mod momentum_averaging;
pub mod numeric;
pub mod shooting;
pub mod trim;
