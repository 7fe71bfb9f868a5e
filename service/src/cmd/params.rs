//! `hawkmoth params`: List every parameter with its unit, default and description.

use super::prelude::*;

/// The options of `hawkmoth params`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `hawkmoth params`.
pub fn run(Args { json }: Args) -> Result<()> {
    let rows = output::param_rows();
    if json {
        print_json(&rows)
    } else {
        for r in rows {
            emit(&format!("{:<24} {:>12} {:<8} {}", r.name, r.default, r.unit, r.description))?;
        }
        Ok(())
    }
}
