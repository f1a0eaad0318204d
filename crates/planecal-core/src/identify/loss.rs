//! Robust losses by iteratively reweighted least squares.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Huber's tuning constant for 95 % asymptotic efficiency at normal errors.
pub const HUBER_K: f64 = 1.345;
/// Cauchy's tuning constant for 95 % asymptotic efficiency at normal errors.
pub const CAUCHY_K: f64 = 2.385;

/// Loss applied to standardized residuals `u = r / s`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Loss {
    /// Plain least squares.
    #[default]
    Squared,
    /// Huber: quadratic up to `k`, linear beyond (95 % efficiency at k = [`HUBER_K`]).
    Huber {
        /// Threshold in units of the residual scale.
        k: f64,
    },
    /// Cauchy: weights `1 / (1 + (u/k)²)` (95 % efficiency at k = [`CAUCHY_K`]).
    Cauchy {
        /// Scale in units of the residual scale.
        k: f64,
    },
}

impl Loss {
    /// The names of the losses, as serde's `type` tag, the CLI's `--loss` and Python's `loss=`.
    pub const NAMES: [&'static str; 3] = ["squared", "huber", "cauchy"];

    /// The loss called `name` (any case), with tuning constant `k` or the 95 %-efficiency
    /// default. A `k` for the squared loss is refused: it has no constant to tune.
    pub fn from_name(name: &str, k: Option<f64>) -> Result<Loss> {
        match name.trim().to_ascii_lowercase().as_str() {
            "squared" if k.is_some() => {
                Err(Error::Data("k is the tuning constant of a robust loss (huber or cauchy)".into()))
            }
            "squared" => Ok(Loss::Squared),
            "huber" => Ok(Loss::Huber { k: k.unwrap_or(HUBER_K) }),
            "cauchy" => Ok(Loss::Cauchy { k: k.unwrap_or(CAUCHY_K) }),
            other => Err(Error::Data(format!("unknown loss {other:?}: expected one of {}", Loss::NAMES.join(", ")))),
        }
    }

    /// Its name (one of [`Loss::NAMES`]).
    pub fn name(&self) -> &'static str {
        match self {
            Loss::Squared => Loss::NAMES[0],
            Loss::Huber { .. } => Loss::NAMES[1],
            Loss::Cauchy { .. } => Loss::NAMES[2],
        }
    }

    /// IRLS weight of a standardized residual.
    pub fn weight(&self, u: f64) -> f64 {
        match *self {
            Loss::Squared => 1.0,
            Loss::Huber { k } => {
                if u.abs() <= k {
                    1.0
                } else {
                    k / u.abs()
                }
            }
            Loss::Cauchy { k } => 1.0 / (1.0 + (u / k).powi(2)),
        }
    }

    /// Whether this loss needs reweighting.
    pub fn is_robust(&self) -> bool {
        !matches!(self, Loss::Squared)
    }
}

/// A loss by name with its default tuning constant.
impl std::str::FromStr for Loss {
    type Err = Error;
    fn from_str(s: &str) -> Result<Loss> {
        Loss::from_name(s, None)
    }
}

/// Median absolute deviation → standard deviation at normal errors (1 / Φ⁻¹(3/4)).
const MAD_TO_SIGMA: f64 = 1.4826;

/// Median of `v` (sorted in place; the mean of the middle two for an even count), 0 when empty.
/// NaN sorts last (`total_cmp`), so a few NaN cannot hide in the middle.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => 0.0,
        _ if n % 2 == 1 => v[n / 2],
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Robust scale of residuals: 1.4826 × median absolute deviation from zero.
pub(crate) fn robust_scale(r: &[f64]) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    let mut a: Vec<f64> = r.iter().map(|x| x.abs()).collect();
    MAD_TO_SIGMA * median(&mut a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_follow_their_definitions() {
        let h = Loss::Huber { k: HUBER_K };
        assert_eq!(h.weight(1.0), 1.0);
        assert!((h.weight(2.69) - 0.5).abs() < 1e-12);
        let c = Loss::Cauchy { k: 2.0 };
        assert!((c.weight(2.0) - 0.5).abs() < 1e-12);
        assert_eq!(Loss::Squared.weight(100.0), 1.0);
    }

    #[test]
    fn losses_parse_by_their_serde_names() {
        for name in Loss::NAMES {
            let loss: Loss = name.parse().unwrap();
            assert_eq!(loss.name(), name);
            let tag = serde_json::to_value(loss).unwrap();
            assert_eq!(tag["type"], name);
        }
        assert_eq!("Huber".parse::<Loss>().unwrap(), Loss::Huber { k: HUBER_K });
        assert_eq!(Loss::from_name("cauchy", Some(2.0)).unwrap(), Loss::Cauchy { k: 2.0 });
        assert!(Loss::from_name("squared", Some(1.0)).unwrap_err().to_string().contains("tuning constant"));
        assert!("l1".parse::<Loss>().unwrap_err().to_string().contains("loss"));
    }

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&mut []), 0.0);
    }

    #[test]
    fn scale_of_normal_like_data() {
        assert!((robust_scale(&[-1.0, 1.0, -1.0, 1.0, 0.0]) - 1.4826).abs() < 1e-12);
    }
}
