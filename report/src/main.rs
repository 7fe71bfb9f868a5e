//! `hawkmoth-report`: regenerates `docs/reproduction.md` and its figures, the thesis's tables beside our
//! numbers (`cargo xtask reproduce` runs it), or with `--check` fails if the committed ones are stale.

use clap::Parser;
use hawkmoth_service::support::CliError;
use std::path::{Path, PathBuf};

/// Regenerate docs/reproduction.md: the thesis's tables beside our numbers.
#[derive(Debug, Parser)]
#[command(name = "hawkmoth-report", version)]
struct Args {
    /// Where to write the report (its figures go to `figures/` beside it).
    #[arg(long, default_value = "docs/reproduction.md")]
    output: PathBuf,
    /// Do not write; exit 1 if the report or a figure differs from what would be written.
    #[arg(long)]
    check: bool,
}

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("hawkmoth-report: {e}");
        std::process::exit(e.exit_code());
    }
}

fn run(Args { output, check }: Args) -> Result<(), CliError> {
    // Refuse before minutes of work: outside the repository there is no report to check or folder to write.
    let folder = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if (check && !output.is_file()) || !folder.is_dir() {
        return Err(CliError::File {
            path: hawkmoth::echo(&output.display().to_string()),
            error: if check {
                "no report there to check (run from the repository root)"
            } else {
                "its folder does not exist (run from the repository root, or give --output)"
            }
            .into(),
        });
    }
    let spin = hawkmoth_service::progress::spinner("computing the reproduction report (about 3 min)");
    let report = hawkmoth_report::report();
    spin.finish_and_clear();
    let (text, figures) = report?;
    let dir = folder.join("figures");
    let files: Vec<(PathBuf, String)> = std::iter::once((output.clone(), text))
        .chain(figures.into_iter().map(|(name, svg)| (dir.join(name), svg)))
        .collect();
    if check {
        for (path, content) in &files {
            if std::fs::read_to_string(path).unwrap_or_default() != *content {
                return Err(CliError::Other(format!(
                    "{} is stale: run `cargo xtask reproduce` and commit it",
                    path.display()
                )));
            }
        }
        eprintln!("{} and its figures are current", output.display());
        return Ok(());
    }
    std::fs::create_dir_all(&dir).map_err(|e| CliError::Other(format!("{}: {e}", dir.display())))?;
    for (path, content) in &files {
        std::fs::write(path, content).map_err(|e| CliError::Other(format!("{}: {e}", path.display())))?;
        eprintln!("wrote {}", path.display());
    }
    Ok(())
}
