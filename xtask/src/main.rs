//! Build chores: `cargo xtask <task>`.

use std::process::{exit, Command};

fn run(cmd: &mut Command) {
    let status = cmd.status().unwrap_or_else(|e| {
        eprintln!("xtask: cannot run {cmd:?}: {e}");
        exit(2)
    });
    if !status.success() {
        exit(status.code().unwrap_or(1));
    }
}

fn main() {
    let task = std::env::args().nth(1).unwrap_or_default();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    match task.as_str() {
        "reproduce" => run(Command::new(&cargo).args([
            "run",
            "--release",
            "-q",
            "-p",
            "hawkmoth-service",
            "--",
            "reproduce",
            "--output",
            "docs/reproduction.md",
        ])),
        "bench" => run(Command::new(&cargo).args(["bench", "-p", "hawkmoth"])),
        "fmu" => {
            eprintln!("xtask fmu: the FMU crate is not built yet (issue 4)");
            exit(2)
        }
        _ => {
            eprintln!("usage: cargo xtask <reproduce|bench|fmu>");
            exit(2)
        }
    }
}
