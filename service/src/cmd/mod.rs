//! One module per command of the command line: its options and its run function. (The control and hover
//! commands' work is in `control_cmds` and `hover_cmds`, shared with the reproduction report, the `hawkmoth-report` crate.)

pub mod floquet;
pub mod health;
pub mod linearize;
pub mod lqr;
pub mod map;
pub mod model3;
pub mod params;
pub mod scenario;
pub mod serve;
pub mod simulate;
pub mod study;
pub mod sweep;
pub mod trim;

/// What the command modules share.
mod prelude {
    pub(crate) use crate::output;
    pub(crate) use crate::support::AveragingArgs;
    pub(crate) use crate::support::{averaged, check_speed, emit, parse_perturbation, plant, print_json, unknowns};
    pub(crate) use crate::support::{CliError, ModelArgs, Result};
    pub(crate) use hawkmoth::analysis::averaging::Averaged;
    pub(crate) use hawkmoth::analysis::averaging::Coordinates;
    pub(crate) use hawkmoth::analysis::linearize::{dc_svd, linearize, stroke_jacobian};
    pub(crate) use hawkmoth::analysis::trim::trim_with;
    pub(crate) use hawkmoth::studies::trade as studies;
    pub(crate) use hawkmoth::{flight::fidelity::Fidelity, integrate::sampled::SimSettings};
    pub(crate) use std::io::Write;
    pub(crate) use std::path::PathBuf;
}
