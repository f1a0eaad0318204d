//! Sine and cosine of joint angles: the one transcendental call of the kinematic inner loop.
//!
//! Joint angles are a few turns at most, so a two-term Cody–Waite reduction by π/2 and the
//! classic minimax polynomials on [−π/4, π/4] (fdlibm's kernel coefficients) give both within
//! about one ulp, at a fraction of the cost of the general libm call, which must also serve
//! huge arguments. Large or non-finite arguments go to the standard library.

/// Beyond this the reduction below loses exactness (`k · PIO2_HI` must stay exact).
const LIMIT: f64 = 1.0e5;
/// π/2 to 33 bits, so `k · PIO2_HI` is exact for |k| < 2²⁰.
const PIO2_HI: f64 = 1.570_796_326_734_125_6;
/// π/2 − PIO2_HI.
const PIO2_LO: f64 = 6.077_100_506_506_192e-11;
/// Adding and subtracting 1.5·2⁵² rounds to the nearest integer without a libm call.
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

/// `(sin x, cos x)`.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if !(x.abs() < LIMIT) {
        return x.sin_cos();
    }
    let k = (x * std::f64::consts::FRAC_2_PI + ROUNDER) - ROUNDER;
    let r = (x - k * PIO2_HI) - k * PIO2_LO;
    let z = r * r;
    let sin = r + z * r * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let w = z * z;
    let tail = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let cos = one_minus + (((1.0 - one_minus) - hz) + z * tail);
    // The quadrant of a joint angle is random from reading to reading: select without
    // branches, (sin, cos) → (cos, −sin) for odd quadrants, both negated for quadrants 2 and 3.
    let quadrant = (k as i64) as u64;
    let odd = (quadrant & 1) as f64;
    let even = 1.0 - odd;
    let sign = f64::from_bits(((quadrant & 2) << 62) | 1.0f64.to_bits());
    ((sin * even + cos * odd) * sign, (cos * even - sin * odd) * sign)
}

#[cfg(test)]
mod tests {
    use super::sin_cos;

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
