//! Thin wrappers over faer's dense decompositions with the parallelism chosen per call:
//! small per-iteration work stays sequential (faer's threads cost more than they save there).

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::{qr::no_pivoting::factor as qr, svd};
use faer::{Mat, MatRef, Par};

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

/// Singular values (non-increasing) and right singular vectors (columns of `V`) of `a`.
pub(crate) fn svd_values_vectors(a: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>)> {
    let (m, n) = a.shape();
    if a.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Err(Error::Numerical("the matrix to decompose contains NaN or infinite entries".into()));
    }
    // Work on a square factor so V is always n × n.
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
    let mut v = Mat::<f64>::zeros(n, k);
    let mut buf = MemBuffer::new(svd::svd_scratch::<f64>(m, n, svd::ComputeSvdVectors::No, svd::ComputeSvdVectors::Thin, par, Default::default()));
    svd::svd(a, s.as_mut(), None, Some(v.as_mut()), par, MemStack::new(&mut buf), Default::default())
        .map_err(|e| Error::Numerical(format!("SVD did not converge: {e:?}")))?;
    Ok((s.column_vector().iter().copied().collect(), v))
}
