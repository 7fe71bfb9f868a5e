//! LQ-servo control of the averaged linear model (chapter 5): the Riccati solver, the servo design with
//! integrators on the tracked outputs (Fig. 5.1), its loop maps and singular values (Figs. 5.2–5.9), and
//! the weight search that produces design families (Tables 5.1, 5.4).

pub mod beat_servo;
pub mod care;
pub mod dare;
pub mod design;
pub mod flap_loop;
pub mod loops;
pub mod servo;

pub use beat_servo::{design_beat_servo, BeatServo};
pub use care::{solve_care, CareSolution};
pub use dare::{solve_dare, DareSolution};
pub use servo::{design_servo, ServoDesign, Weights};
