//! `hawkmoth reproduce`: Regenerate docs/reproduction.md: the thesis's tables beside our numbers.

use super::prelude::*;

/// The options of `hawkmoth reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Where to write the report.
    #[arg(long, default_value = "docs/reproduction.md")]
    pub output: PathBuf,
    /// Do not write; exit 1 if the file differs from what would be written.
    #[arg(long)]
    pub check: bool,
}

/// Runs `hawkmoth reproduce`.
pub fn run(Args { output, check }: Args) -> Result<()> {
    // Refuse before a minute of work: outside the repository there is no report to check or folder to write.
    let folder = output.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(std::path::Path::new("."));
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
    let spin = crate::progress::spinner("computing the reproduction report (about 20 s)");
    let report = crate::reproduce::report();
    spin.finish_and_clear();
    let (text, figures) = report?;
    let dir = output.parent().unwrap_or(std::path::Path::new(".")).join("figures");
    let files: Vec<(PathBuf, String)> = std::iter::once((output.clone(), text))
        .chain(figures.into_iter().map(|(name, svg)| (dir.join(name), svg)))
        .collect();
    if check {
        for (path, content) in &files {
            if std::fs::read_to_string(path).unwrap_or_default() != *content {
                return Err(CliError::Other(format!(
                    "{} is stale: run `hawkmoth reproduce` (or `cargo xtask reproduce`) and commit it",
                    path.display()
                )));
            }
        }
        eprintln!("{} and its figures are current", output.display());
        Ok(())
    } else {
        std::fs::create_dir_all(&dir).map_err(|e| CliError::Other(format!("{}: {e}", dir.display())))?;
        for (path, content) in &files {
            std::fs::write(path, content).map_err(|e| CliError::Other(format!("{}: {e}", path.display())))?;
            eprintln!("wrote {}", path.display());
        }
        Ok(())
    }
}
