//! The scale direction (docs/observability.md, "Scale"): scaling the whole robot by `1 + ε`
//! about a point `c` that lies on every known plane, with every estimated plane's offset
//! following (`δd = d + n·c`), keeps each touch on its plane — every residual is multiplied by
//! `1 + ε`, so its only trace in the data is the residual itself (`J·δ = e`). At noisy data the
//! SVD sees it as a weak but finite direction along which the cost even falls as the arm
//! shrinks, so it is constructed here rather than found by rank.
//!
//! The construction does not assume which parameters are lengths: it asks the free robot
//! columns for the tool field `r_i − c` at every reading (least squares, `c` free within the
//! known planes' common points). The symmetry exists only when that field is reproduced
//! exactly; a prismatic joint, a fixed non-zero length or a point measurement breaks it.

use nalgebra::{DMatrix, DVector, Vector3};

use crate::measure::{Estimate, Problem};

/// Relative least-squares misfit below which the scale field counts as exactly reproduced.
/// An exact symmetry leaves round-off (≈1e-14); the nearest non-symmetries (a fixed tool
/// length of millimetres on a metre-sized arm) leave 1e-3 and more.
const EXACT_FIELD: f64 = 1e-8;

/// The scale direction in column space (SI units, `ε = 1`) and its centre, when the free
/// unknowns can express it; `j3` and `tips` are the tool Jacobian and points at the readings.
pub(super) fn scale_direction(
    problem: &Problem<'_>,
    est: &Estimate,
    j3: &DMatrix<f64>,
    tips: &[Vector3<f64>],
) -> Option<(Vec<f64>, Vector3<f64>)> {
    let (data, layout) = (problem.data, problem.layout);
    if data.n_points() > 0 || tips.is_empty() || j3.ncols() == 0 {
        return None; // a measured point fixes the size; without robot columns nothing scales
    }
    let touched = data.touches_per_plane();
    if data.gauges().iter().any(|g| g.faces.iter().all(|&f| touched[f] > 0)) {
        return None; // a gauge block touched on both faces: its separation is a known length
    }
    let known: Vec<usize> =
        (0..data.planes().len()).filter(|&s| !data.planes()[s].estimated && touched[s] > 0).collect();
    // Centres allowed: c = c0 + N·w, every point common to the known planes.
    let (c0, free) = if known.is_empty() {
        (Vector3::zeros(), DMatrix::identity(3, 3))
    } else {
        let a = DMatrix::from_fn(known.len(), 3, |i, j| est.planes[known[i]].normal()[j]);
        let b = DVector::from_fn(known.len(), |i, _| -est.planes[known[i]].offset());
        // Padded to at least three rows so the SVD returns the whole of V.
        let padded = DMatrix::from_fn(known.len().max(3), 3, |i, j| if i < known.len() { a[(i, j)] } else { 0.0 });
        let svd = crate::linalg::thin_svd(&padded).ok()?;
        let bp = DVector::from_fn(known.len().max(3), |i, _| if i < known.len() { b[i] } else { 0.0 });
        let c = svd.solve(&bp, 1e-9);
        if (&a * &c - &b).amax() > 1e-9 {
            return None; // the known planes share no point: they fix scale
        }
        let rank = svd.s.iter().filter(|&&s| s > 1e-9).count();
        let null = DMatrix::from_fn(3, 3 - rank, |i, j| svd.v[(i, rank + j)]);
        (Vector3::new(c[0], c[1], c[2]), null)
    };
    let (n_robot, m) = (j3.ncols(), free.ncols());
    // [J3 | 1⊗N] (δ, w) = r_i − c0.
    let a =
        DMatrix::from_fn(
            j3.nrows(),
            n_robot + m,
            |i, j| if j < n_robot { j3[(i, j)] } else { free[(i % 3, j - n_robot)] },
        );
    let b = DVector::from_fn(j3.nrows(), |i, _| tips[i / 3][i % 3] - c0[i % 3]);
    if !field_may_be_exact(&a, &b) {
        return None;
    }
    let x = crate::linalg::thin_svd(&a).ok()?.solve(&b, SOLVE_CUTOFF);
    if (&a * &x - &b).norm() > EXACT_FIELD * b.norm() {
        return None;
    }
    let shift = &free * x.rows(n_robot, m).into_owned();
    let centre = c0 + Vector3::new(shift[0], shift[1], shift[2]);
    let mut delta = vec![0.0; layout.n_cols()];
    delta[..n_robot].copy_from_slice(&x.as_slice()[..n_robot]);
    for (s, col) in layout.plane_columns.iter().enumerate() {
        if let Some(c) = *col {
            delta[c + 2] = est.planes[s].offset() + est.planes[s].normal().dot(&centre);
        }
    }
    Some((delta, centre))
}

/// Whether the fit `a·x ≈ b` (rows in triples, one per reading) can meet [`EXACT_FIELD`]: the
/// same fit on a spread subset of the readings, about twice as many rows as columns, can only
/// fit better than the whole, so a subset misfit above the test (against the whole ‖b‖) refuses
/// the scale at the cost of a small SVD instead of one of three rows per reading. Most data sets
/// fix the scale, so this is the usual answer; when it passes, the fit is made on the whole
/// system, as before.
fn field_may_be_exact(a: &DMatrix<f64>, b: &DVector<f64>) -> bool {
    /// Factor by which the subset's misfit must exceed the test before the full fit is skipped:
    /// round-off of either fit is ~1e-14 of ‖b‖, far below the 1e-8 test.
    const MARGIN: f64 = 2.0;
    let readings = a.nrows() / 3;
    let wanted = (2 * a.ncols()).div_ceil(3).max(1);
    let stride = (readings / wanted).max(1);
    if stride == 1 {
        return true; // the subset would be the whole: test the whole
    }
    let rows: Vec<usize> = (0..readings).step_by(stride).flat_map(|i| 3 * i..3 * i + 3).collect();
    let sub_a = DMatrix::from_fn(rows.len(), a.ncols(), |i, j| a[(rows[i], j)]);
    let sub_b = DVector::from_fn(rows.len(), |i, _| b[rows[i]]);
    misfit(sub_a, sub_b, SOLVE_CUTOFF) <= MARGIN * EXACT_FIELD * b.norm()
}

/// Size at or below which the fits here count a direction of the columns as absent (absolute:
/// the columns are SI tool motions of order 0.1–1 m): round-off of exactly dependent columns.
const SOLVE_CUTOFF: f64 = 1e-12;

/// `‖b − a·x‖` of the least-squares fit `a·x ≈ b` on the columns a column-pivoted QR keeps (those
/// whose remaining part exceeds `cutoff`): the part of `b` outside their span, read off `Qᵀb`.
/// The span of the kept columns lies in the range of `a`, so this never understates the misfit
/// beyond the directions of size `cutoff` that the SVD's solve leaves out as well. Only the
/// misfit is needed here, not `x`: a pivoted QR costs a fraction of the SVD with vectors.
fn misfit(a: DMatrix<f64>, mut b: DVector<f64>, cutoff: f64) -> f64 {
    let qr = a.col_piv_qr();
    let r = qr.r();
    let rank = (0..r.nrows().min(r.ncols())).take_while(|&i| r[(i, i)].abs() > cutoff).count();
    qr.q_tr_mul(&mut b);
    b.rows(rank, b.len() - rank).norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The pivoted-QR misfit equals the misfit of the SVD's least-squares solve, also with
        /// exactly dependent columns (a redundancy of the robot's parameters repeats a column).
        /// (This test found nalgebra's SVD failing on such a matrix: `linalg::Svd`.)
        #[test]
        fn the_pivoted_misfit_is_the_svd_fit_misfit(
            rows in 6usize..40,
            cols in 1usize..6,
            entries in prop::collection::vec(-1.0..1.0f64, 40 * 8),
            repeat in prop::option::of(0usize..6),
            in_range in any::<bool>(),
        ) {
            let cols = cols.min(rows - 1);
            let mut a = DMatrix::from_fn(rows, cols + 1, |i, j| entries[i * 8 + j]);
            // The extra column repeats one of the others (scaled), or is independent.
            if let Some(c) = repeat {
                let c = c % cols;
                let col = a.column(c) * -2.5;
                a.set_column(cols, &col);
            }
            let b = if in_range {
                &a * DVector::from_fn(cols + 1, |i, _| entries[300 + i])
            } else {
                DVector::from_fn(rows, |i, _| entries[(i * 8 + 7) % 320])
            };
            let svd_fit = crate::linalg::thin_svd(&a).unwrap().solve(&b, SOLVE_CUTOFF);
            let want = (&a * svd_fit - &b).norm();
            let got = misfit(a, b.clone(), SOLVE_CUTOFF);
            prop_assert!((got - want).abs() <= 1e-10 * b.norm(), "{got} vs {want}");
        }
    }
}
