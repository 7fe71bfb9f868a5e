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
        // Columns as wide as their widest entry (a derived default such as l2 has 17 digits).
        let values: Vec<String> = rows.iter().map(|r| r.default.to_string()).collect();
        let width = |f: &dyn Fn(usize) -> usize| (0..rows.len()).map(f).max().unwrap_or(0);
        let (wn, wv, wu) = (
            width(&|i| rows[i].name.chars().count()),
            width(&|i| values[i].chars().count()),
            width(&|i| rows[i].unit.chars().count()),
        );
        let text: Vec<String> = rows
            .iter()
            .zip(&values)
            .map(|(r, v)| format!("{:<wn$}  {v:>wv$} {:<wu$}  {}", r.name, r.unit, r.description))
            .collect();
        emit(&text.join("\n"))
    }
}
