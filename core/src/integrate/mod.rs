//! Integration on the grid locked to the wing beat: the RK4 step, the phase-locked steppers and the beat
//! routine, sampled runs, and many vehicles at once; Dormand–Prince to check them. Imports only from
//! [`crate::model`].

pub mod batch;
pub mod rk4;
pub mod sampled;
pub mod stepper;
