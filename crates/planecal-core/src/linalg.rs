//! Thin wrappers over faer's dense decompositions with the parallelism chosen per call:
//! small per-iteration work stays sequential (faer's threads cost more than they save there).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::{qr::no_pivoting::factor as qr, svd};
use faer::{Mat, MatRef, Par};
use nalgebra::DMatrix;

use crate::error::{Error, Result};

/// Parallelism for a dense operation on a `rows × cols` matrix.
pub(crate) fn par_for(rows: usize, cols: usize) -> Par {
    if rows * cols >= 1 << 18 { Par::rayon(0) } else { Par::Seq }
}

/// The `cols × cols` upper-triangular factor `R` of `A = QR` (rows shorter than `cols` are
/// padded with zeros). `RᵀR = AᵀA`, so `R` carries all that column geometry needs.
pub(crate) fn r_factor(a: MatRef<'_, f64>) -> Mat<f64> {
    let (m, n) = a.shape();
    let rows = m.max(n);
    let mut work = Mat::<f64>::zeros(rows, n);
    work.as_mut().submatrix_mut(0, 0, m, n).copy_from(a);
    let par = par_for(rows, n);
    let bs = qr::recommended_block_size::<f64>(rows, n);
    let mut coeff = Mat::<f64>::zeros(bs, n);
    let mut buf = MemBuffer::new(qr::qr_in_place_scratch::<f64>(rows, n, bs, par, Default::default()));
    qr::qr_in_place(work.as_mut(), coeff.as_mut(), par, MemStack::new(&mut buf), Default::default());
    let mut r = Mat::<f64>::zeros(n, n);
    for j in 0..n {
        for i in 0..=j {
            r[(i, j)] = work[(i, j)];
        }
    }
    r
}

/// `(Qᵀa, Qᵀb)` with `[a | b] = Q·R`, the zero rows below `R` dropped: at most `cols(a) + cols(b)`
/// rows instead of `rows(a)`. Norms, inner products, singular values and least-squares fits of
/// the columns of `a` and `b` are those of the originals (an orthogonal change of the row space);
/// the matrices are returned unchanged when they are not taller than wide.
pub(crate) fn compress_rows(a: &DMatrix<f64>, b: DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let (rows, na, nb) = (a.nrows(), a.ncols(), b.ncols());
    debug_assert_eq!(rows, b.nrows());
    if rows <= na + nb {
        return (a.clone(), b);
    }
    let stacked = Mat::from_fn(rows, na + nb, |i, j| if j < na { a[(i, j)] } else { b[(i, j - na)] });
    let r = r_factor(stacked.as_ref());
    (DMatrix::from_fn(na + nb, na, |i, j| r[(i, j)]), DMatrix::from_fn(na + nb, nb, |i, j| r[(i, na + j)]))
}

/// Streamed triangularisation: a `(cols + max_block) × cols` buffer whose top `cols` rows hold
/// the running factor `T` and whose rows below receive each new block; [`Triangularizer::fold`]
/// re-factors `[T; block]` in place. Buffers are allocated once, not per block.
pub(crate) struct Triangularizer {
    work: Mat<f64>,
    coeff: Mat<f64>,
    buf: MemBuffer,
    /// Rows of `work` currently holding `T` (0 before the first block).
    t_rows: usize,
}

impl Triangularizer {
    /// For `cols` columns and blocks of at most `max_block` rows.
    pub(crate) fn new(cols: usize, max_block: usize) -> Self {
        let rows = cols + max_block;
        let bs = qr::recommended_block_size::<f64>(rows, cols);
        let scratch = qr::qr_in_place_scratch::<f64>(rows, cols, bs, Par::Seq, Default::default());
        Triangularizer {
            work: Mat::zeros(rows, cols),
            coeff: Mat::zeros(bs, cols),
            buf: MemBuffer::new(scratch),
            t_rows: 0,
        }
    }

    /// The rows below `T` that the next block fills (`rows` of them, all columns).
    pub(crate) fn block_mut(&mut self, rows: usize) -> faer::MatMut<'_, f64> {
        let (t, n) = (self.t_rows, self.work.ncols());
        self.work.as_mut().submatrix_mut(t, 0, rows, n)
    }

    /// Folds the `rows` rows just written by [`Triangularizer::block_mut`] into `T`.
    pub(crate) fn fold(&mut self, rows: usize) {
        let n = self.work.ncols();
        // Fewer rows than columns: pad with zero rows so `T` stays square.
        let total = (self.t_rows + rows).max(n);
        for i in self.t_rows + rows..total {
            self.work.as_mut().row_mut(i).fill(0.0);
        }
        let bs = self.coeff.nrows();
        let coeff = self.coeff.as_mut().submatrix_mut(0, 0, bs.min(qr::recommended_block_size::<f64>(total, n)), n);
        qr::qr_in_place(
            self.work.as_mut().submatrix_mut(0, 0, total, n),
            coeff,
            Par::Seq,
            MemStack::new(&mut self.buf),
            Default::default(),
        );
        // Keep R; the reflectors stored below its diagonal are not needed.
        for j in 0..n {
            for i in j + 1..n {
                self.work[(i, j)] = 0.0;
            }
        }
        self.t_rows = n;
    }

    /// The factor `T` (`cols × cols`, upper triangular; zero before any block).
    pub(crate) fn factor(&self) -> MatRef<'_, f64> {
        let n = self.work.ncols();
        self.work.as_ref().submatrix(0, 0, n, n)
    }
}

/// The `cols` singular values (non-increasing) of `a` (a wide `a` is first reduced to its square
/// factor, so the missing values are zeros). No singular vectors: the analysis reads only the
/// values, and the vectors cost most of a small SVD.
pub(crate) fn svd_values(a: MatRef<'_, f64>) -> Result<Vec<f64>> {
    let (m, n) = a.shape();
    if a.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Err(Error::Numerical("the matrix to decompose contains NaN or infinite entries".into()));
    }
    // Work on a square factor so there are always `n` values (the missing ones are zeros).
    let square;
    let a = if m < n {
        square = r_factor(a);
        square.as_ref()
    } else {
        a
    };
    let (m, n) = (a.nrows(), n);
    let k = m.min(n);
    let par = par_for(m, n);
    let mut s = faer::diag::Diag::<f64>::zeros(k);
    let mut buf = MemBuffer::new(svd::svd_scratch::<f64>(
        m,
        n,
        svd::ComputeSvdVectors::No,
        svd::ComputeSvdVectors::No,
        par,
        Default::default(),
    ));
    svd::svd(a, s.as_mut(), None, None, par, MemStack::new(&mut buf), Default::default())
        .map_err(|e| Error::Numerical(format!("SVD did not converge: {e:?}")))?;
    Ok(s.column_vector().iter().copied().collect())
}

/// A thin singular value decomposition `a = U·diag(s)·Vᵀ` (faer): `U` is `m × p`, `V` is
/// `n × p`, `p = min(m, n)`, the values non-increasing. Pad a wide matrix with zero rows to get
/// the whole of `V`.
///
/// nalgebra's SVD is not used for vectors: on rank-deficient matrices — the null spaces the
/// observability is about — it can return factors whose product is not the matrix (nalgebra
/// issue 1172; the rank-1 18 × 2 case of `tests::the_svd_of_a_rank_deficient_matrix_is_exact`
/// is reconstructed with an error of 1.45 and solved with a misfit of 0.14 by nalgebra 0.34).
pub(crate) struct Svd {
    pub(crate) u: DMatrix<f64>,
    pub(crate) s: Vec<f64>,
    pub(crate) v: DMatrix<f64>,
}

/// The thin SVD of `a` ([`Svd`]); an error for non-finite entries or a failed iteration.
pub(crate) fn thin_svd(a: &DMatrix<f64>) -> Result<Svd> {
    let (m, n) = a.shape();
    if a.iter().any(|x| !x.is_finite()) {
        return Err(Error::Numerical("the matrix to decompose contains NaN or infinite entries".into()));
    }
    if m == 0 || n == 0 {
        return Ok(Svd { u: DMatrix::zeros(m, 0), s: vec![], v: DMatrix::zeros(n, 0) });
    }
    let f = MatRef::from_column_major_slice(a.as_slice(), m, n)
        .thin_svd()
        .map_err(|e| Error::Numerical(format!("SVD did not converge: {e:?}")))?;
    let (u, v, s) = (f.U(), f.V(), f.S().column_vector());
    let p = m.min(n);
    Ok(Svd {
        u: DMatrix::from_fn(m, p, |i, j| u[(i, j)]),
        s: (0..p).map(|i| s[i]).collect(),
        v: DMatrix::from_fn(n, p, |i, j| v[(i, j)]),
    })
}

impl Svd {
    /// The minimum-norm least-squares solution of `a·x ≈ b`, singular values at or below
    /// `cutoff` (absolute) counted as zero.
    pub(crate) fn solve(&self, b: &nalgebra::DVector<f64>, cutoff: f64) -> nalgebra::DVector<f64> {
        let mut x = nalgebra::DVector::zeros(self.v.nrows());
        for (i, &s) in self.s.iter().enumerate().filter(|(_, s)| **s > cutoff) {
            x.axpy(self.u.column(i).dot(b) / s, &self.v.column(i), 1.0);
        }
        x
    }
}

#[cfg(test)]
mod svd_tests {
    use super::*;
    use nalgebra::DVector;
    use proptest::prelude::*;

    /// A rank-1 18 × 2 matrix (a column and −2.5 times it), the case nalgebra 0.34 decomposes
    /// wrongly: faer's factors reproduce it and the solve fits a right-hand side in its range.
    #[test]
    fn the_svd_of_a_rank_deficient_matrix_is_exact() {
        let c = [
            0.6194569133859396,
            0.3539471886212002,
            -0.7825734926498276,
            0.06233136019622424,
            -0.09943556782241504,
            0.39305694979046535,
            0.32614009469404537,
            -0.907745282020165,
            -0.007020565344172421,
            -0.7891681717308819,
            0.33205979649134465,
            0.7733310349813429,
            0.5369503394942523,
            0.25702167562782535,
            -0.7518898354860899,
            0.2118889827859566,
            0.22393337300200658,
            -0.37116206448709227,
        ];
        let a = DMatrix::from_fn(18, 2, |i, j| if j == 0 { c[i] } else { -2.5 * c[i] });
        let b = &a * DVector::from_vec(vec![0.0, 0.45847872101663867]);
        let f = thin_svd(&a).unwrap();
        let rebuilt = &f.u * DMatrix::from_diagonal(&DVector::from_vec(f.s.clone())) * f.v.transpose();
        assert!((rebuilt - &a).norm() < 1e-14 * a.norm());
        let x = f.solve(&b, 1e-12);
        assert!((&a * x - &b).norm() < 1e-14 * b.norm());
    }

    proptest! {
        /// Rank-deficient matrices of every shape (repeated and combined columns): the factors
        /// reproduce the matrix, `U` and `V` are orthonormal, and a right-hand side in the range
        /// is fitted exactly.
        #[test]
        fn the_svd_reproduces_rank_deficient_matrices(
            rows in 1usize..20,
            rank in 1usize..5,
            cols in 1usize..8,
            entries in prop::collection::vec(-1.0..1.0f64, 20 * 5 + 5 * 8 + 8),
        ) {
            let left = DMatrix::from_fn(rows, rank, |i, j| entries[i * 5 + j]);
            let right = DMatrix::from_fn(rank, cols, |i, j| entries[100 + i * 8 + j]);
            let a = &left * &right;
            let f = thin_svd(&a).unwrap();
            let p = rows.min(cols);
            let rebuilt = &f.u * DMatrix::from_diagonal(&DVector::from_vec(f.s.clone())) * f.v.transpose();
            prop_assert!((rebuilt - &a).norm() <= 1e-13 * (1.0 + a.norm()));
            prop_assert!((f.u.transpose() * &f.u - DMatrix::identity(p, p)).norm() < 1e-12);
            prop_assert!((f.v.transpose() * &f.v - DMatrix::identity(p, p)).norm() < 1e-12);
            let b = &a * DVector::from_fn(cols, |i, _| entries[140 + i]);
            let x = f.solve(&b, 1e-12 * f.s[0].max(1e-300));
            prop_assert!((&a * x - &b).norm() <= 1e-11 * (1.0 + b.norm()));
        }
    }
}
