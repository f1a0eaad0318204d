//! Options chosen by name. Each closed set of choices (a column scaling, a fit's status, …) is
//! one Rust type whose one spelling serves serde, the CLI's flags and the Python keywords, so a
//! word means the same thing on every front and an unknown word gets the same answer.

use crate::error::{Error, Result};

/// A closed set of choices spelled by name.
pub trait Named: Sized + Copy + 'static {
    /// What the choice is called in messages (`scaling`, `status`).
    const WHAT: &'static str;
    /// Every choice, in the order a front lists them.
    const ALL: &'static [Self];

    /// The one spelling, as serde writes it.
    fn as_str(self) -> &'static str;

    /// Older spellings still read on input (never written).
    fn aliases(self) -> &'static [&'static str] {
        &[]
    }
}

/// The choice spelled `s` (its name or an alias, any case), or an error listing the names.
pub fn parse_named<T: Named>(s: &str) -> Result<T> {
    let want = s.trim();
    T::ALL
        .iter()
        .copied()
        .find(|v| v.as_str().eq_ignore_ascii_case(want) || v.aliases().iter().any(|a| a.eq_ignore_ascii_case(want)))
        .ok_or_else(|| {
            let names: Vec<&str> = T::ALL.iter().map(|v| v.as_str()).collect();
            Error::Data(format!("unknown {} {want:?}: expected one of {}", T::WHAT, names.join(", ")))
        })
}

/// `impl FromStr` through [`Named`], so `"…".parse()` reads the one spelling (and the aliases).
macro_rules! named_str {
    ($t:ty) => {
        impl std::str::FromStr for $t {
            type Err = $crate::error::Error;
            fn from_str(s: &str) -> $crate::error::Result<Self> {
                $crate::named::parse_named(s)
            }
        }
    };
}
pub(crate) use named_str;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::identify::{Status, Termination};
    use crate::observe::Scaling;

    /// The one spelling is serde's, and every spelling (aliases too) reads back the value.
    fn spelled_once<T: Named + PartialEq + std::fmt::Debug + serde::Serialize + std::str::FromStr>() {
        for &v in T::ALL {
            assert_eq!(serde_json::to_value(v).unwrap(), v.as_str(), "{v:?}");
            assert_eq!(parse_named::<T>(v.as_str()).unwrap(), v);
            assert_eq!(parse_named::<T>(&v.as_str().to_uppercase()).unwrap(), v);
            for a in v.aliases() {
                assert_eq!(parse_named::<T>(a).unwrap(), v, "{a}");
            }
        }
        let err = parse_named::<T>("nonsense").unwrap_err().to_string();
        assert!(err.contains(T::WHAT) && err.contains(T::ALL[0].as_str()), "{err}");
    }

    #[test]
    fn scaling_and_status_have_one_spelling() {
        spelled_once::<Scaling>();
        spelled_once::<Status>();
        spelled_once::<crate::observe::LossKind>();
        assert_eq!("unit-columns".parse::<Scaling>().unwrap(), Scaling::UnitColumns);
        assert_eq!("unit".parse::<Scaling>().unwrap(), Scaling::UnitColumns);
    }

    #[test]
    fn a_termination_serialises_its_status_spelling() {
        let cases = [
            Termination::Converged("gradient below tolerance".into()),
            Termination::IterationCap,
            Termination::RankDeficient("x: y".into()),
            Termination::Diverged("ran away".into()),
        ];
        for t in &cases {
            assert_eq!(serde_json::to_value(t).unwrap()["status"], t.status().as_str());
            assert_eq!(t.refusal().is_none(), t.status() == Status::Converged);
        }
        assert_eq!(cases[0].to_string(), "converged (gradient below tolerance)");
        assert_eq!(cases[2].to_string(), "converged, but NOT a complete calibration: x: y");
        assert_eq!(format!("{:<16}|", Status::Diverged), "diverged        |");
    }
}
