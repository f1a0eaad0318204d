//! Observability indices of a scaled identification Jacobian (docs/theory.md#observability-indices).

use serde::{Deserialize, Serialize};

/// The five classical observability indices, computed from singular values σ₁ ≥ … ≥ σ_L of a
/// Jacobian with `m` rows.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Indices {
    /// O1 = (σ₁⋯σ_L)^(1/L) / √m (Borm & Menq).
    pub o1: f64,
    /// O2 = σ_L / σ₁, the inverse condition number (Driels & Pathre).
    pub o2: f64,
    /// O3 = σ_L, the minimum singular value (Nahvi et al.).
    pub o3: f64,
    /// O4 = σ_L² / σ₁, noise amplification (Nahvi & Hollerbach 1996).
    pub o4: f64,
    /// O5 = 1 / Σ 1/σ_k (Sun & Hollerbach 2008).
    pub o5: f64,
}

impl Indices {
    /// Indices of singular values `s` (any order) of a Jacobian with `rows` rows.
    pub fn from_singular_values(s: &[f64], rows: usize) -> Self {
        let l = s.len();
        if l == 0 || rows == 0 {
            return Indices { o1: 0.0, o2: 0.0, o3: 0.0, o4: 0.0, o5: 0.0 };
        }
        let max = s.iter().copied().fold(0.0, f64::max);
        let min = s.iter().copied().fold(f64::INFINITY, f64::min);
        // Geometric mean through logs: the product of 40 values under- or overflows.
        let log_mean = s.iter().map(|x| x.ln()).sum::<f64>() / l as f64;
        Indices {
            o1: log_mean.exp() / (rows as f64).sqrt(),
            o2: if max > 0.0 { min / max } else { 0.0 },
            o3: min,
            o4: if max > 0.0 { min * min / max } else { 0.0 },
            o5: 1.0 / s.iter().map(|x| 1.0 / x).sum::<f64>(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Indices;

    /// Singular values 4, 2, 1 of a matrix with 16 rows, worked by hand:
    /// O1 = (4·2·1)^(1/3)/4 = 2/4 = 0.5; O2 = 1/4; O3 = 1; O4 = 1/4; O5 = 1/(1/4+1/2+1) = 4/7.
    #[test]
    fn hand_computed_example() {
        let i = Indices::from_singular_values(&[4.0, 2.0, 1.0], 16);
        assert!((i.o1 - 0.5).abs() < 1e-15);
        assert!((i.o2 - 0.25).abs() < 1e-15);
        assert!((i.o3 - 1.0).abs() < 1e-15);
        assert!((i.o4 - 0.25).abs() < 1e-15);
        assert!((i.o5 - 4.0 / 7.0).abs() < 1e-15);
    }

    #[test]
    fn a_zero_singular_value_zeroes_the_minimum_based_indices() {
        let i = Indices::from_singular_values(&[3.0, 0.0], 4);
        assert_eq!(i.o1, 0.0);
        assert_eq!(i.o2, 0.0);
        assert_eq!(i.o5, 0.0);
    }
}
