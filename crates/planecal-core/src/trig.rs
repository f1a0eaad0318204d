//! Sine and cosine of joint angles: the one transcendental call of the kinematic inner loop.
//!
//! Joint angles are a few turns at most, so a two-term Cody–Waite reduction by π/2 and the
//! classic minimax polynomials on [−π/4, π/4] (fdlibm's kernel coefficients) give both within
//! about one ulp, at a fraction of the cost of the general libm call, which must also serve
//! huge arguments. Large or non-finite arguments go to the standard library.

use crate::simd::LANES;

/// Beyond this the reduction below loses exactness (`k · PIO2_HI` must stay exact).
const LIMIT: f64 = 1.0e5;
/// π/2 to 33 bits, so `k · PIO2_HI` is exact for |k| < 2²⁰.
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
/// π/2 − PIO2_HI.
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;
/// Adding and subtracting 1.5·2⁵² rounds to the nearest integer without a libm call (and the
/// sum holds that integer in its low mantissa bits).
const ROUNDER: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_2e-1;
const S2: f64 = 8.333_333_333_322_49e-3;
const S3: f64 = -1.984_126_982_985_795e-4;
const S4: f64 = 2.755_731_370_707_006_8e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;

const C1: f64 = 4.166_666_666_666_66e-2;
const C2: f64 = -1.388_888_888_887_411e-3;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;

/// The sign bit of an `f64`.
const SIGN: u64 = 1 << 63;

/// `(sin x, cos x)`.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() < LIMIT) {
        return x.sin_cos();
    }
    let ([s], [c]) = reduced([x]);
    (s, c)
}

/// Sines and cosines of `x`, a whole number of [`LANES`]-wide vectors at a time (all three
/// slices have the same length, a multiple of `LANES`), equal bit for bit to [`sin_cos`] of
/// each value: the kinematic sweeps take every joint's pair at once.
#[inline(always)]
pub(crate) fn sin_cos_lanes(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    for ((x, s), c) in x.chunks_exact(LANES).zip(sin.chunks_exact_mut(LANES)).zip(cos.chunks_exact_mut(LANES)) {
        let x: [f64; LANES] = x.try_into().expect("a chunk of LANES values");
        if x.iter().all(|x| x.abs() < LIMIT) {
            let (xs, xc) = reduced(x);
            s.copy_from_slice(&xs);
            c.copy_from_slice(&xc);
        } else {
            for ((x, s), c) in x.iter().zip(s.iter_mut()).zip(c.iter_mut()) {
                (*s, *c) = sin_cos(*x);
            }
        }
    }
}

/// `(sin x, cos x)` of each lane for `|x| < LIMIT`, without branches, so that a vector of
/// lanes runs as one.
#[inline(always)]
fn reduced<const L: usize>(x: [f64; L]) -> ([f64; L], [f64; L]) {
    let (mut sin, mut cos) = ([0.0; L], [0.0; L]);
    for i in 0..L {
        // `ROUNDER + k`: k = round(x·2/π) is the integer in the low mantissa bits.
        let shifted = x[i] * std::f64::consts::FRAC_2_PI + ROUNDER;
        let k = shifted - ROUNDER;
        let r = (x[i] - k * PIO2_HI) - k * PIO2_LO;
        let z = r * r;
        let s = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
        let w = z * z;
        let tail = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
        let hz = 0.5 * z;
        let one_minus = 1.0 - hz;
        let c = one_minus + (((1.0 - one_minus) - hz) + z * tail);
        // The quadrant k mod 4 of a joint angle is random from reading to reading: select
        // without branches, (sin, cos) → (cos, −sin) for odd quadrants, both negated for
        // quadrants 2 and 3 (as bit operations, which vectorise).
        let quadrant = shifted.to_bits();
        let odd = 0u64.wrapping_sub(quadrant & 1);
        let negate = (quadrant & 2) << 62;
        let (s, c) = (s.to_bits(), c.to_bits());
        sin[i] = f64::from_bits(((s & !odd) | (c & odd)) ^ negate);
        cos[i] = f64::from_bits(((c & !odd) | ((s ^ SIGN) & odd)) ^ negate);
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::{LANES, sin_cos, sin_cos_lanes};

    /// The vector form equals the scalar one bit for bit, also for a vector with one lane out
    /// of the reduced range (which takes the standard library for its lanes).
    #[test]
    fn lanes_equal_the_scalar_form() {
        let mut x: Vec<f64> = (0..4000).map(|i| (i as f64 - 2000.0) * 0.004_37).collect();
        x.extend([1e6, 0.5, -0.0, f64::NAN, 3.0, -2.0, 7.5, 1e-300]);
        x.truncate(x.len() / LANES * LANES);
        let (mut s, mut c) = (vec![0.0; x.len()], vec![0.0; x.len()]);
        sin_cos_lanes(&x, &mut s, &mut c);
        for ((x, s), c) in x.iter().zip(&s).zip(&c) {
            let (s0, c0) = sin_cos(*x);
            assert!(s.to_bits() == s0.to_bits() || (s.is_nan() && s0.is_nan()), "sin({x})");
            assert!(c.to_bits() == c0.to_bits() || (c.is_nan() && c0.is_nan()), "cos({x})");
        }
    }

    /// Within 1.5 ulp of the standard library's (itself within an ulp of the truth), relative
    /// to the value, down to 10⁻²⁰ absolute near the zeros.
    #[test]
    fn agrees_with_the_standard_library() {
        let close = |a: f64, b: f64| (a - b).abs() <= 1.5 * f64::EPSILON * b.abs() + 1e-20;
        let mut x = -40.0;
        while x < 40.0 {
            for y in [x, x * 1e-3, x * 1e-9, x * 2000.0] {
                let ((s, c), (s0, c0)) = (sin_cos(y), y.sin_cos());
                assert!(close(s, s0) && close(c, c0), "sin_cos({y}) = ({s:e}, {c:e}), std ({s0:e}, {c0:e})");
            }
            x += 0.000_731;
        }
        for y in [0.0, -0.0, 1e6, -3e7, f64::INFINITY, f64::NAN, std::f64::consts::FRAC_PI_2, std::f64::consts::PI] {
            let (s, c) = sin_cos(y);
            let (s0, c0) = y.sin_cos();
            assert!((s - s0).abs() <= 2.0 * f64::EPSILON || (s.is_nan() && s0.is_nan()), "sin({y})");
            assert!((c - c0).abs() <= 2.0 * f64::EPSILON || (c.is_nan() && c0.is_nan()), "cos({y})");
        }
    }
}
