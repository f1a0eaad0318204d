//! Singular values, without vectors, of the small dense matrices the analysis decomposes: a
//! Golub–Kahan bidiagonalization by Householder reflectors, then implicit-shift QR sweeps on the
//! bidiagonal (Golub & Van Loan, *Matrix Computations*, 4th ed., §8.6.1–8.6.2).
//!
//! Hand-written because neither kept library offers a cheap values-only path at these sizes.
//! faer's SVD bidiagonalizes with blocked reflectors whose block factors only its singular
//! vectors use, several times the work of the unblocked reduction here at the analysis's sizes
//! (docs/benchmarks.md has the profile); and its values differ from these in the last bits,
//! which every report prints. nalgebra's SVD returns wrong values
//! for some inputs (nalgebra issues 983, 1172 and 1211). The values are those of faer's SVD to a
//! few round-offs of the largest (the property tests below compare them): absolute accuracy,
//! which is what a rank decision at a relative tolerance and a condition number need.

use faer::MatRef;

use super::{axpy, dot, make_reflector};
use crate::error::{Error, Result};
use crate::simd::{Kernel, Lanes, Width};

/// Most QR sweeps per value before the iteration counts as failed: a bidiagonal's values
/// converge in two or three sweeps each (the Wilkinson shift converges cubically), so the cap
/// only stops a cycle.
const MAX_SWEEPS_PER_VALUE: usize = 30;

/// The `n` singular values, non-increasing, of the `m × n` matrix `a` with `m ≥ n` (finite
/// entries; the caller checks both). The matrix is scaled by its largest entry first, so no sum
/// of squares overflows whatever its units, and an entry small enough to underflow when squared
/// is below the round-off of the largest anyway.
pub(crate) fn singular_values(a: MatRef<'_, f64>) -> Result<Vec<f64>> {
    let (m, n) = a.shape();
    assert!(m >= n, "a matrix at least as tall as wide ({m} × {n})");
    let mut largest = 0.0f64;
    for j in 0..n {
        for i in 0..m {
            largest = largest.max(a[(i, j)].abs());
        }
    }
    if n == 0 || largest == 0.0 {
        return Ok(vec![0.0; n]);
    }
    let mut work = Vec::with_capacity(m * n);
    for j in 0..n {
        work.extend((0..m).map(|i| a[(i, j)] / largest));
    }
    let (mut d, mut e) = (vec![0.0; n], vec![0.0; n - 1]);
    Width::detect().run(Bidiagonalize { work: &mut work, m, n, d: &mut d, e: &mut e });
    bidiagonal_values(&mut d, &mut e)?;
    let mut values: Vec<f64> = d.iter().map(|x| x.abs() * largest).collect();
    values.sort_by(|x, y| y.total_cmp(x));
    Ok(values)
}

/// [`bidiagonalize`] as a kernel of one width.
struct Bidiagonalize<'a> {
    work: &'a mut [f64],
    m: usize,
    n: usize,
    d: &'a mut [f64],
    e: &'a mut [f64],
}

impl Kernel for Bidiagonalize<'_> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) {
        bidiagonalize(lanes, self.work, self.m, self.n, self.d, self.e);
    }
}

/// Reduces the column-major `m × n` matrix in `work` (`m ≥ n`) to the upper bidiagonal
/// `(d, e)` with the same singular values: for each column a reflector from the left zeroes it
/// below the diagonal, then one from the right zeroes its row right of the superdiagonal
/// (LAPACK's `dgebd2`). Only the bidiagonal is kept; the reflectors, which only the singular
/// vectors would need, are dropped.
#[inline(always)]
fn bidiagonalize<L: Lanes>(lanes: L, work: &mut [f64], m: usize, n: usize, d: &mut [f64], e: &mut [f64]) {
    let mut row = vec![0.0; n];
    let mut image = vec![0.0; m];
    for j in 0..n {
        // From the left: column j, rows j.., onto its diagonal.
        let (left, right) = work.split_at_mut((j + 1) * m);
        let (head, v) = left[j * m + j..].split_first_mut().expect("row j of column j");
        let tau = make_reflector(lanes, head, v);
        d[j] = *head;
        if let Some(tau) = tau {
            for col in right.chunks_exact_mut(m) {
                let (top, below) = col[j..].split_first_mut().expect("row j of a later column");
                let s = tau * (*top + dot(lanes, v, below));
                *top -= s;
                axpy(lanes, -s, v, below);
            }
        }
        if j + 1 == n {
            break;
        }
        // From the right: row j, columns j + 1.., onto its superdiagonal.
        let width = n - j - 1;
        let u = &mut row[..width];
        for (k, x) in u.iter_mut().enumerate() {
            *x = work[(j + 1 + k) * m + j];
        }
        let (head, tail) = u.split_first_mut().expect("a superdiagonal entry");
        let tau = make_reflector(lanes, head, tail);
        e[j] = *head;
        let (Some(tau), true) = (tau, j + 1 < m) else { continue };
        // The block B = rows j + 1.., columns j + 1..; B ← B − τ·(B u)·uᵀ with u = (1, tail).
        let rows = m - j - 1;
        let w = &mut image[..rows];
        w.copy_from_slice(&work[(j + 1) * m + j + 1..(j + 2) * m]);
        for (k, &uk) in tail.iter().enumerate() {
            let c = j + 2 + k;
            axpy(lanes, uk, &work[c * m + j + 1..(c + 1) * m], w);
        }
        for k in 0..width {
            let c = j + 1 + k;
            let uk = if k == 0 { 1.0 } else { tail[k - 1] };
            axpy(lanes, -tau * uk, w, &mut work[c * m + j + 1..(c + 1) * m]);
        }
    }
}

/// Below this, `a² + b²` may have lost bits to underflow and [`rotation`] takes `hypot`'s
/// scaled path; above it the plain root is as accurate and several times cheaper (the matrix
/// is scaled to entries of at most 1, so the bidiagonal's are at most √(mn): no square
/// overflows).
const PLAIN_ROOT_FROM: f64 = 1e-290;

/// The rotation `(c, s, r)` with `c·a + s·b = r` and `−s·a + c·b = 0`: `r ≥ 0`, except for
/// `b = 0`, where it is the identity.
fn rotation(a: f64, b: f64) -> (f64, f64, f64) {
    if b == 0.0 {
        return (1.0, 0.0, a);
    }
    let squares = a * a + b * b;
    let r = if squares >= PLAIN_ROOT_FROM { squares.sqrt() } else { a.hypot(b) };
    (a / r, b / r, r)
}

/// Overwrites the upper bidiagonal `(d, e)` (`e.len() = d.len() − 1`) with a diagonal of the
/// same singular values up to sign and round-offs of its norm.
///
/// Golub–Kahan–Reinsch: a superdiagonal entry negligible next to its neighbours (or to the
/// matrix) splits the problem; a negligible diagonal entry is set to zero and its row's or
/// column's superdiagonal chased out by rotations (§8.6.2), which splits it too; otherwise an
/// implicit QR sweep with the Wilkinson shift of `BᵀB`'s trailing 2 × 2 runs on the bottom
/// unreduced block.
fn bidiagonal_values(d: &mut [f64], e: &mut [f64]) -> Result<()> {
    let n = d.len();
    let norm = d.iter().chain(e.iter()).fold(0.0f64, |m, x| m.max(x.abs()));
    let negligible = f64::EPSILON * norm;
    let mut sweeps = 0;
    let mut hi = n.saturating_sub(1);
    while hi > 0 {
        for i in 0..hi {
            if e[i].abs() <= f64::EPSILON * (d[i].abs() + d[i + 1].abs()) || e[i].abs() <= negligible {
                e[i] = 0.0;
            }
        }
        if e[hi - 1] == 0.0 {
            hi -= 1;
            continue;
        }
        let mut lo = hi - 1;
        while lo > 0 && e[lo - 1] != 0.0 {
            lo -= 1;
        }
        if let Some(k) = (lo..=hi).find(|&k| d[k].abs() <= negligible) {
            d[k] = 0.0;
            if k < hi {
                chase_row(&mut d[k..=hi], &mut e[k..hi]);
            } else {
                chase_column(&mut d[lo..=hi], &mut e[lo..hi]);
            }
            continue;
        }
        sweeps += 1;
        if sweeps > MAX_SWEEPS_PER_VALUE * n {
            return Err(Error::Numerical(format!("the singular values did not converge in {} sweeps", sweeps - 1)));
        }
        qr_sweep(&mut d[lo..=hi], &mut e[lo..hi]);
    }
    Ok(())
}

/// With `d[0] = 0`, rotations of row 0 against rows 1, 2, … from the left move its
/// superdiagonal entry along the row and out of the matrix: `e[0]` becomes 0.
fn chase_row(d: &mut [f64], e: &mut [f64]) {
    let mut bulge = e[0];
    e[0] = 0.0;
    for j in 1..d.len() {
        let (c, s, r) = rotation(d[j], bulge);
        d[j] = r;
        if j < e.len() {
            bulge = -s * e[j];
            e[j] *= c;
        }
    }
}

/// With the last diagonal entry 0, rotations of the last column against columns `n − 2`,
/// `n − 3`, … from the right move its superdiagonal entry up the column and out: the last
/// superdiagonal entry becomes 0.
fn chase_column(d: &mut [f64], e: &mut [f64]) {
    let last = e.len();
    let mut bulge = e[last - 1];
    e[last - 1] = 0.0;
    for j in (0..last).rev() {
        let (c, s, r) = rotation(d[j], bulge);
        d[j] = r;
        if j > 0 {
            bulge = -s * e[j - 1];
            e[j - 1] *= c;
        }
    }
}

/// One implicit QR sweep on the unreduced upper bidiagonal `(d, e)` (at least 2 × 2): the
/// shift μ is the eigenvalue of `BᵀB`'s trailing 2 × 2 nearer its last entry (Wilkinson), the
/// first rotation that of `(d₀² − μ, d₀e₀)`, and the bulge it makes is chased down the band
/// by alternating rotations from the right and the left (Golub & Van Loan, Algorithm 8.6.1).
fn qr_sweep(d: &mut [f64], e: &mut [f64]) {
    let n = d.len();
    let (dm, dn, em) = (d[n - 2], d[n - 1], e[n - 2]);
    let above = if n > 2 { e[n - 3] } else { 0.0 };
    let (t11, t12, t22) = (dm * dm + above * above, dm * em, dn * dn + em * em);
    let delta = 0.5 * (t11 - t22);
    let denominator = delta + delta.signum() * delta.hypot(t12);
    let shift = if denominator == 0.0 { t22 } else { t22 - t12 * t12 / denominator };
    let (mut y, mut z) = (d[0] * d[0] - shift, d[0] * e[0]);
    for k in 0..n - 1 {
        // From the right, columns k and k + 1: zero z at (k − 1, k + 1) against y at (k − 1, k).
        let (c, s, r) = rotation(y, z);
        if k > 0 {
            e[k - 1] = r;
        }
        let (dk, ek) = (c * d[k] + s * e[k], -s * d[k] + c * e[k]);
        let bulge = s * d[k + 1];
        let next = c * d[k + 1];
        // From the left, rows k and k + 1: zero the bulge at (k + 1, k) against (k, k).
        let (c, s, r) = rotation(dk, bulge);
        d[k] = r;
        y = c * ek + s * next;
        d[k + 1] = -s * ek + c * next;
        if k + 2 < n {
            z = s * e[k + 1];
            e[k + 1] *= c;
        }
        e[k] = y;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::svd;
    use proptest::prelude::*;

    /// faer's singular values, the reference.
    fn faer_values(a: MatRef<'_, f64>) -> Vec<f64> {
        let (m, n) = a.shape();
        let mut s = faer::diag::Diag::<f64>::zeros(n);
        let par = faer::Par::Seq;
        let no = svd::ComputeSvdVectors::No;
        let mut buf = MemBuffer::new(svd::svd_scratch::<f64>(m, n, no, no, par, Default::default()));
        svd::svd(a, s.as_mut(), None, None, par, MemStack::new(&mut buf), Default::default()).unwrap();
        s.column_vector().iter().copied().collect()
    }

    /// Both widths' values agree with faer's to a few round-offs of the largest.
    fn assert_agrees(a: MatRef<'_, f64>) -> std::result::Result<(), TestCaseError> {
        let expected = faer_values(a);
        let scale = expected.first().copied().unwrap_or(0.0);
        let got = singular_values(a).unwrap();
        prop_assert_eq!(got.len(), expected.len());
        let tolerance = 64.0 * f64::EPSILON * scale * (a.ncols() as f64).sqrt();
        for (i, (g, x)) in got.iter().zip(&expected).enumerate() {
            prop_assert!((g - x).abs() <= tolerance, "value {}: {:e} vs faer's {:e} (largest {:e})", i, g, x, scale);
        }
        // The sum of squares is the Frobenius norm squared (a check faer does not need to pass).
        let frobenius: f64 = a.col_iter().flat_map(|c| c.iter().map(|x| x * x).collect::<Vec<_>>()).sum();
        let squares: f64 = got.iter().map(|s| s * s).sum();
        prop_assert!((squares - frobenius).abs() <= 1e-12 * frobenius.max(f64::MIN_POSITIVE));
        Ok(())
    }

    proptest! {
        /// Random shapes (square, tall), ranks from 0 to full (products of factors), columns of
        /// very different sizes (the SI-scaled Jacobians mix metres and radians), exact zero
        /// and repeated columns, and upper-triangular inputs (the reductions' factors).
        #[test]
        fn the_values_are_faers(
            cols in 1usize..46,
            extra_rows in 0usize..8,
            rank_cut in 0usize..46,
            grades in prop::collection::vec(-5.0..2.0f64, 46),
            entries in prop::collection::vec(-1.0..1.0f64, 54 * 46 * 2),
            zero_col in prop::option::of(0usize..46),
            repeated in prop::option::of((0usize..46, 0usize..46)),
            triangular in any::<bool>(),
        ) {
            let rows = cols + extra_rows;
            let rank = rank_cut.min(cols);
            let left = Mat::from_fn(rows, rank, |i, j| entries[i * 46 + j]);
            let right = Mat::from_fn(rank, cols, |i, j| entries[54 * 46 + i * 46 + j]);
            let mut a = if rank == cols { Mat::from_fn(rows, cols, |i, j| entries[i * 46 + j]) } else { &left * &right };
            for j in 0..cols {
                let g = 10f64.powf(grades[j]);
                for i in 0..rows {
                    a[(i, j)] *= g;
                    if triangular && i > j {
                        a[(i, j)] = 0.0;
                    }
                }
            }
            if let Some(z) = zero_col.filter(|&z| z < cols) {
                for i in 0..rows {
                    a[(i, z)] = 0.0;
                }
            }
            if let Some((p, q)) = repeated.filter(|&(p, q)| p < cols && q < cols) {
                for i in 0..rows {
                    a[(i, q)] = a[(i, p)];
                }
            }
            assert_agrees(a.as_ref())?;
        }
    }

    /// Exact cases: the zero matrix, one value, a diagonal with zeros between (the chases), a
    /// bidiagonal with a zero at the bottom and at the top, and a units-far-apart matrix whose
    /// squares would underflow unscaled.
    #[test]
    fn exact_cases() {
        assert_eq!(singular_values(Mat::<f64>::zeros(5, 3).as_ref()).unwrap(), vec![0.0; 3]);
        assert_eq!(singular_values(Mat::from_fn(1, 1, |_, _| -2.5).as_ref()).unwrap(), vec![2.5]);
        let diagonal = Mat::from_fn(5, 5, |i, j| if i == j { [3.0, 0.0, -1.0, 0.0, 2.0][i] } else { 0.0 });
        assert_eq!(singular_values(diagonal.as_ref()).unwrap(), vec![3.0, 2.0, 1.0, 0.0, 0.0]);
        for zero in [0, 3] {
            let b = Mat::from_fn(4, 4, |i, j| match (i, j) {
                (i, j) if i == j && i == zero => 0.0,
                (i, j) if i == j => 1.0 + i as f64,
                (i, j) if j == i + 1 => 0.5,
                _ => 0.0,
            });
            assert_agrees(b.as_ref()).unwrap();
        }
        let tiny = Mat::from_fn(6, 4, |i, j| 1e-170 * ((i * 4 + j) as f64).sin());
        let values = singular_values(tiny.as_ref()).unwrap();
        let reference = faer_values(Mat::from_fn(6, 4, |i, j| ((i * 4 + j) as f64).sin()).as_ref());
        for (v, r) in values.iter().zip(&reference) {
            assert!((v / 1e-170 - r).abs() <= 1e-14 * reference[0], "{v:e} vs {r:e}e-170");
        }
    }

    /// Both vector widths give the same values (the same operations in the same order).
    #[test]
    fn every_width_gives_the_same_values() {
        let a = Mat::from_fn(44, 42, |i, j| ((i * 42 + j) as f64 * 0.37).sin() * 10f64.powi((j % 5) as i32 - 3));
        let run = |width: Width| {
            let mut work: Vec<f64> = a.col_iter().flat_map(|c| c.iter().copied().collect::<Vec<_>>()).collect();
            let (mut d, mut e) = (vec![0.0; 42], vec![0.0; 41]);
            width.run(Bidiagonalize { work: &mut work, m: 44, n: 42, d: &mut d, e: &mut e });
            (d, e)
        };
        assert_eq!(run(Width::detect()), run(Width::Baseline));
    }
}
