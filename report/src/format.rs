//! How the report prints a number.

/// `v` with its sign and `decimals` decimals; one that prints as zero prints as `+0…`: the sign of a number
/// smaller than the last printed digit is round-off, not a result.
pub(crate) fn signed(v: f64, decimals: usize) -> String {
    let s = format!("{v:+.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        format!("+{}", &s[1..])
    } else {
        s
    }
}
