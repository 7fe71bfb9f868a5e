//! `hawkmoth`: the command line of the hawkmoth flapping-wing MAV model.
//!
//! Every subcommand prints JSON with `--json` (or CSV where it says so); errors are one line on stderr
//! and a non-zero exit: 2 for bad input, 3 for a simulation that diverged, 1 for anything else.

mod cli;
pub mod control_cmds;
mod grpc;
mod hover_cmds;
mod output;
mod plot;
mod reproduce;
mod reproduce_flight;

use clap::Parser;

fn main() {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(()) | Err(cli::CliError::Closed) => {}
        Err(e) => {
            eprintln!("hawkmoth: {e}");
            std::process::exit(e.exit_code());
        }
    }
}
