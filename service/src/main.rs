//! `hawkmoth`: the command line of the hawkmoth flapping-wing MAV model (the library `hawkmoth_service`
//! does the work).
//!
//! Every subcommand prints JSON with `--json` (or CSV where it says so); errors are one line on stderr
//! and a non-zero exit: 2 for bad input, 3 for a simulation that diverged, 4 for a closed-loop run that did
//! not follow its command, 1 for anything else.

use clap::Parser;
use hawkmoth_service::cli;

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
