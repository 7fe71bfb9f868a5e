//! `hawkmoth-service`: the command line and the gRPC server of hawkmoth, as a library (the `hawkmoth`
//! binary is a few lines over [`cli::run`]; Rust tests start the server in-process with
//! [`grpc::server::serve_with`]).

pub mod cli;
pub mod cmd;
pub mod control_cmds;
pub mod grpc;
pub mod hover_cmds;
pub mod output;
pub mod plot;
pub mod progress;
pub mod reproduce;
pub mod reproduce_flight;
pub mod reproduce_model3;
pub mod support;
