//! `hawkmoth-service`: the command line of hawkmoth, as a library (the `hawkmoth` binary is a few lines
//! over [`cli::run`]); its `serve` and `health` run the `hawkmoth-grpc` crate's server.

pub mod cli;
pub mod cmd;
pub mod control_cmds;
pub mod hover_cmds;
pub mod output;
pub mod plot;
pub mod progress;
pub mod support;
