//! The model: parameters and every limit of its domain, the wing's kinematics and frames, the quasi-steady
//! aerodynamics, the phase cache, the [`periodic::Periodic`] interface, the body models (Models 1 and 2)
//! and the torque-driven Model 3. Imports nothing from the layers above.

pub mod aero;
pub mod dual;
pub mod dynamics;
pub mod frames;
pub mod grid_field;
pub mod kinematics;
pub mod limits;
pub mod model3;
pub mod momentum;
pub mod params;
pub mod periodic;
pub mod phase;
pub mod slot;
pub mod trig;
pub mod wind;
