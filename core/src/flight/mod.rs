//! The vehicle flown: open-loop runs on the three fidelities; the controllers (`controller`, `autopilot`)
//! behind one control-law interface (`law`); the one closed-loop runner over any plant and law (`run`)
//! and what it is told and tells (`scenario`); hover flight about the exact hover (`hover`) and Model 3
//! under its hierarchical controller (`model3`), with their closed-loop Floquet analyses; and the run
//! summary every adapter reports (`summary`).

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
