//! Value parsers of numeric flags. A NaN compares false with everything, so a NaN guard or
//! threshold silently switches its rule off, and a negative one makes it fire always: such
//! values are refused at parse time, with the flag named by clap (exit code 2). The core's
//! `FitOptions::validate` checks the same rules again for every front.

/// A positive finite number (`--max-angle-change`, `--drop-beyond`, …).
pub fn positive(s: &str) -> Result<f64, String> {
    let v: f64 = s.trim().parse().map_err(|_| format!("`{}` is not a number", cut(s)))?;
    if v.is_finite() && v > 0.0 { Ok(v) } else { Err(format!("{v} is not a positive finite number")) }
}

/// A count of at least 1 (`--max-iterations`: zero iterations would return the start as
/// "converged").
pub fn at_least_one(s: &str) -> Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("`{}` is not a whole number ≥ 1", cut(s))),
    }
}

/// A number strictly between 0 and 1 (a relative tolerance).
pub fn fraction(s: &str) -> Result<f64, String> {
    let v = positive(s)?;
    if v < 1.0 { Ok(v) } else { Err(format!("{v} is not below 1")) }
}

/// Longest input echoed back in a message.
const ECHO_MAX: usize = 40;

/// `s`, shortened for an error message.
fn cut(s: &str) -> String {
    match s.char_indices().nth(ECHO_MAX) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_what_would_switch_a_rule_off() {
        for bad in ["nan", "NaN", "inf", "-inf", "-1", "0", "-0", "x", ""] {
            assert!(positive(bad).is_err(), "{bad}");
        }
        assert_eq!(positive("2.5"), Ok(2.5));
        assert!(fraction("1").is_err() && fraction("1e-8").is_ok());
        assert!(positive(&"9".repeat(1000) .replace('9', "x")).unwrap_err().len() < 80);
    }
}
