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
