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
