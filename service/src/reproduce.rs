//! `hawkmoth reproduce`: the thesis's tables beside ours.
pub fn report() -> Result<String, crate::cli::CliError> {
    Ok(String::new())
}
