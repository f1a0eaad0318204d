//! Value parsers of numeric flags. A NaN compares false with everything, so a NaN guard or
//! threshold silently switches its rule off, and a negative one makes it fire always: such
//! values are refused at parse time, with the flag named by clap (exit code 2). The core's
//! `FitOptions::validate` checks the same rules again for every front.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use planecal_core::Error;
use planecal_core::identify::Loss;
use planecal_core::named::{Named, parse_named};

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

/// The parser of a core choice (`--scaling`): the core's names listed in the help and in
/// clap's errors, its old spellings accepted unlisted, the value read by the core's `FromStr`
/// (the same one Python uses), so no front keeps a copy of the names.
pub fn named<T: Named + Send + Sync + Clone>() -> impl TypedValueParser<Value = T> {
    let values = T::ALL.iter().map(|v| PossibleValue::new(v.as_str()).aliases(v.aliases().iter().copied()));
    PossibleValuesParser::new(values).try_map(|s| parse_named::<T>(&s))
}

/// The parser of `--loss`: the core's loss names, each with its default tuning constant.
pub fn loss() -> impl TypedValueParser<Value = Loss> {
    let values: Vec<PossibleValue> = Loss::NAMES
        .iter()
        .filter_map(|name| name.parse::<Loss>().ok())
        .map(|loss| {
            let help = match loss {
                Loss::Squared => "Least squares".to_string(),
                Loss::Huber { k } => format!("Huber (k = {k})"),
                Loss::Cauchy { k } => format!("Cauchy (k = {k})"),
            };
            PossibleValue::new(loss.name()).help(help)
        })
        .collect();
    PossibleValuesParser::new(values).try_map(|s| s.parse::<Loss>())
}

/// The core names a refused fit option by its field (`drop_beyond`); at the CLI it is a flag
/// (`--drop-beyond`). Only flags given in the core's units are renamed: the others are checked
/// at parse time ([`positive`]) and never reach the core's check.
pub fn in_flag_terms(e: Error) -> Error {
    const SI_FLAGS: [&str; 3] = ["drop_beyond", "max_iterations", "rank_tolerance"];
    match e {
        Error::Data(m) => Error::Data(
            SI_FLAGS.iter().fold(m, |m, f| m.replace(&format!("`{f}`"), &format!("`--{}`", f.replace('_', "-")))),
        ),
        other => other,
    }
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
        assert!(positive(&"9".repeat(1000).replace('9', "x")).unwrap_err().len() < 80);
    }

    #[test]
    fn core_choices_parse_with_their_old_spellings() {
        use planecal_core::observe::Scaling;
        let cmd = clap::Command::new("t");
        let parse = |s: &str| named::<Scaling>().parse_ref(&cmd, None, std::ffi::OsStr::new(s));
        assert_eq!(parse("unit_columns").unwrap(), Scaling::UnitColumns);
        assert_eq!(parse("unit-columns").unwrap(), Scaling::UnitColumns);
        assert!(parse("mm").is_err());
        let loss = loss().parse_ref(&cmd, None, std::ffi::OsStr::new("cauchy")).unwrap();
        assert_eq!(loss, Loss::Cauchy { k: planecal_core::identify::CAUCHY_K });
    }
}
