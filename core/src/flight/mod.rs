//! The vehicle flown: open-loop runs on the three fidelities, the closed-loop runners, hover flight under
//! the beat-synchronous servos, Model 3 under its hierarchical controller, closed-loop Floquet, and the run
//! summary every adapter reports.

pub mod autopilot;
pub mod controller;
pub mod fidelity;
pub mod hover;
pub mod law;
pub mod model3;
pub mod open_loop;
pub mod run;
pub mod scenario;
pub mod summary;
