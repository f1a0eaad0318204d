//! Robust losses by iteratively reweighted least squares.

use serde::{Deserialize, Serialize};

/// Loss applied to standardized residuals `u = r / s`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Loss {
    /// Plain least squares.
    #[default]
    Squared,
    /// Huber: quadratic up to `k`, linear beyond (95 % efficiency at k = 1.345).
    Huber { k: f64 },
    /// Cauchy: weights `1 / (1 + (u/k)²)` (95 % efficiency at k = 2.385).
    Cauchy { k: f64 },
}

impl Loss {
    /// IRLS weight of a standardized residual.
    pub fn weight(&self, u: f64) -> f64 {
        match *self {
            Loss::Squared => 1.0,
            Loss::Huber { k } => {
                if u.abs() <= k { 1.0 } else { k / u.abs() }
            }
            Loss::Cauchy { k } => 1.0 / (1.0 + (u / k).powi(2)),
        }
    }

    /// Whether this loss needs reweighting.
    pub fn is_robust(&self) -> bool {
        !matches!(self, Loss::Squared)
    }
}

/// Robust scale of residuals: 1.4826 × median absolute deviation from zero.
pub fn robust_scale(r: &[f64]) -> f64 {
    if r.is_empty() {
        return 0.0;
    }
    let mut a: Vec<f64> = r.iter().map(|x| x.abs()).collect();
    a.sort_by(f64::total_cmp);
    let n = a.len();
    let med = if n % 2 == 1 { a[n / 2] } else { 0.5 * (a[n / 2 - 1] + a[n / 2]) };
    1.4826 * med
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_follow_their_definitions() {
        let h = Loss::Huber { k: 1.345 };
        assert_eq!(h.weight(1.0), 1.0);
        assert!((h.weight(2.69) - 0.5).abs() < 1e-12);
        let c = Loss::Cauchy { k: 2.0 };
        assert!((c.weight(2.0) - 0.5).abs() < 1e-12);
        assert_eq!(Loss::Squared.weight(100.0), 1.0);
    }

    #[test]
    fn scale_of_normal_like_data() {
        assert!((robust_scale(&[-1.0, 1.0, -1.0, 1.0, 0.0]) - 1.4826).abs() < 1e-12);
    }
}
