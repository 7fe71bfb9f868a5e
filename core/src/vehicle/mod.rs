//! A vehicle, its controller and its scenario, described, and the factory from that description to what
//! flies. Adapters build through it.

pub mod factory;
pub mod spec;
