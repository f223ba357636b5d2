//! How numbers and long lines are written into messages: short numbers (`1e300`, not 301
//! digits) and lines cut to a length (a parser's message quotes the offending line).

/// A number as the messages print it: as Rust prints it (`0.2`, `-1.5`, `NaN`, `inf`), but in
/// scientific notation from 1e7 or below 1e-5 in magnitude, so that `1e300` is not
/// printed with 301 digits.
pub fn show(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && v != 0.0 && !(1e-5..1e7).contains(&a) {
        format!("{v:e}")
    } else {
        v.to_string()
    }
}

/// `text` with every line longer than `max` characters cut to `max` and the number of
/// characters left out said (a parser's message quotes the offending line: a 50 MB one-line
/// file would otherwise be printed whole).
pub fn truncate_lines(text: &str, max: usize) -> String {
    let mut out = String::with_capacity(text.len().min(64 * 1024));
    for (k, line) in text.split('\n').enumerate() {
        if k > 0 {
            out.push('\n');
        }
        let n = line.chars().count();
        if n > max {
            out.extend(line.chars().take(max));
            out.push_str(&format!(" ... ({} more characters)", n - max));
        } else {
            out.push_str(line);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_short() {
        assert_eq!(show(1e300), "1e300");
        assert_eq!(show(-2.5e-9), "-2.5e-9");
        assert_eq!(show(0.2), "0.2");
        assert_eq!(show(1490.0), "1490");
        assert_eq!(show(1e9), "1e9");
        assert_eq!(show(1e6), "1000000");
        assert_eq!(show(f64::NAN), "NaN");
        assert_eq!(show(f64::NEG_INFINITY), "-inf");
        assert_eq!(show(-0.0), "-0");
    }

    #[test]
    fn long_lines_are_cut() {
        let long = "x".repeat(1000);
        let t = truncate_lines(&format!("a\n{long}\nb"), 10);
        assert_eq!(t, "a\nxxxxxxxxxx ... (990 more characters)\nb");
        assert_eq!(truncate_lines("short", 10), "short");
    }
}
