//! Dense linear algebra of the core: faer's decompositions (QR, SVD with or without vectors,
//! tridiagonalisation) called with the parallelism chosen per size (small per-iteration work
//! stays on the thread: faer's threads cost more than they save there), and the kernels faer has
//! no form of — the structured fold of the streamed reduction, the Gram–Schmidt update of the
//! column selection and the largest eigenvalue by bisection.
//! The fold and the update are hand-written over [`crate::simd`]'s vector operations, which
//! give the same bits at every vector width.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::{qr::no_pivoting::factor as qr, svd};
use faer::{Mat, MatRef, Par};
use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::simd::{Baseline, Kernel, LANES, Lanes, Vector, Width};

/// Entries from which a dense operation goes to rayon's threads: below it, faer's threads cost
/// more than they save (the per-iteration factors of a fit are far smaller).
const PARALLEL_ENTRIES: usize = 1 << 18;

/// Parallelism for a dense operation on a `rows × cols` matrix.
pub(crate) fn par_for(rows: usize, cols: usize) -> Par {
    if rows * cols >= PARALLEL_ENTRIES { Par::rayon(0) } else { Par::Seq }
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

/// Streamed triangularisation: a column-major `(cols + max_block) × cols` buffer whose top
/// `cols` rows hold the running factor `T` (zero before the first block) and whose rows below
/// receive each new block; [`Triangularizer::fold`] re-factors `[T; block]` in place. Buffers
/// are allocated once, not per block.
///
/// The fold exploits that `T` is already triangular (LAPACK's `dtpqrt`, unblocked): the
/// reflector that zeroes column `j` of the block touches row `j` of `T` and the block only, so a
/// fold costs `2·rows·cols²` flops and no triangular bookkeeping. faer (the kept linear-algebra
/// library) has no such structured update, and its dense blocked QR of the stacked
/// `(cols + rows) × cols` matrix spends most of its work at these sizes on block reflectors and
/// triangular products (docs/benchmarks.md has the profile).
///
/// The buffer comes from, and goes back to, a few kept on each thread ([`SPARE_BUFFERS`]): a
/// fit reduces at every iteration with the same sizes, and zeroing a fresh buffer of a hundred
/// block rows is a pass as long as a good part of the fold itself. Only `T` must start at zero; every block
/// entry is written before a fold reads it ([`Triangularizer::block_mut`]).
pub(crate) struct Triangularizer {
    /// Column-major, leading dimension `cols + max_block`: `T` on top, the block below.
    work: Vec<f64>,
    cols: usize,
    /// The vector width of the fold on this CPU.
    width: Width,
}

/// Buffers kept per thread for the next [`Triangularizer`]: a fit's reductions (one width) and
/// its analysis's (another), with a spare.
const SPARE_BUFFERS: usize = 3;

thread_local! {
    static SPARE: std::cell::RefCell<Vec<Vec<f64>>> = const { std::cell::RefCell::new(Vec::new()) };
}

impl Triangularizer {
    /// For `cols` columns and blocks of at most `max_block` rows.
    pub(crate) fn new(cols: usize, max_block: usize) -> Self {
        let (ld, len) = (cols + max_block, (cols + max_block) * cols);
        let kept = SPARE.with_borrow_mut(|spare| {
            let fits = spare.iter().position(|b| b.len() == len)?;
            Some(spare.swap_remove(fits))
        });
        let work = match kept {
            Some(mut work) => {
                // T's columns start at zero; the block rows below are written before use.
                for column in work.chunks_exact_mut(ld.max(1)) {
                    column[..cols].fill(0.0);
                }
                work
            }
            None => vec![0.0; len],
        };
        Triangularizer { work, cols, width: Width::detect() }
    }

    /// Rows of the buffer (its leading dimension).
    fn ld(&self) -> usize {
        self.work.len().checked_div(self.cols).unwrap_or(0)
    }

    /// The rows below `T` that the next block fills (`rows` of them, all columns): the caller
    /// writes every entry (they may hold an earlier block's values).
    pub(crate) fn block_mut(&mut self, rows: usize) -> faer::MatMut<'_, f64> {
        let (n, ld) = (self.cols, self.ld());
        assert!(n + rows <= ld, "a block of {rows} rows in a buffer for {}", ld - n);
        let tail = self.work.get_mut(n..).unwrap_or_default();
        faer::MatMut::from_column_major_slice_with_stride_mut(tail, rows, n, ld)
    }

    /// Folds the `rows` rows just written by [`Triangularizer::block_mut`] into `T`.
    pub(crate) fn fold(&mut self, rows: usize) {
        let (n, ld) = (self.cols, self.ld());
        assert!(n + rows <= ld, "a block of {rows} rows in a buffer for {}", ld - n);
        /// The fold as a kernel of the triangularizer's width.
        struct Fold<'a> {
            work: &'a mut [f64],
            ld: usize,
            n: usize,
            rows: usize,
        }
        impl Kernel for Fold<'_> {
            type Output = ();
            #[inline(always)]
            fn run<L: Lanes>(self, lanes: L) {
                fold_columns(lanes, self.work, self.ld, self.n, self.rows);
            }
        }
        self.width.run(Fold { work: &mut self.work, ld, n, rows });
    }

    /// The factor `T` (`cols × cols`, upper triangular; zero before any block).
    pub(crate) fn factor(&self) -> MatRef<'_, f64> {
        let (n, ld) = (self.cols, self.ld());
        MatRef::from_column_major_slice_with_stride(&self.work, n, n, ld)
    }
}

impl Drop for Triangularizer {
    /// Keeps the buffer for the thread's next triangularisation (up to [`SPARE_BUFFERS`]).
    fn drop(&mut self) {
        let work = std::mem::take(&mut self.work);
        // `try_with`: a thread being torn down has no spare list left, and needs none.
        let _ = SPARE.try_with(|spare| {
            if let Ok(mut spare) = spare.try_borrow_mut()
                && spare.len() < SPARE_BUFFERS
            {
                spare.push(work);
            }
        });
    }
}

/// One Householder reflector per column `j` of `[T; B]` (column-major, leading dimension `ld`,
/// `T` the top `n` rows, upper triangular, `B` the `rows` rows from row `n`): it maps
/// `(T[j, j], B[:, j])` to `(β, 0)` and is applied to the columns right of `j`. Afterwards `T`
/// is the factor of the stack and `B` holds the reflectors (not needed: the caller overwrites
/// it with the next block). `T` keeps zeros below its diagonal, so `RᵀR` of the result equals
/// that of the stack up to round-off.
#[inline(always)]
fn fold_columns<L: Lanes>(lanes: L, work: &mut [f64], ld: usize, n: usize, rows: usize) {
    for j in 0..n {
        let (left, right) = work.split_at_mut((j + 1) * ld);
        let col = &mut left[j * ld..];
        let (head, tail) = col.split_at_mut(n);
        let v = &mut tail[..rows];
        let Some(tau) = make_reflector(lanes, &mut head[j], v) else { continue };
        // Two columns at a time share the loads of `v`; each column's sums are those of one.
        let mut pairs = right.chunks_exact_mut(2 * ld);
        for pair in &mut pairs {
            let (first, second) = pair.split_at_mut(ld);
            let ((t1, b1), (t2, b2)) = (first.split_at_mut(n), second.split_at_mut(n));
            let (b1, b2) = (&mut b1[..rows], &mut b2[..rows]);
            let (d1, d2) = dot2(lanes, v, b1, b2);
            let (s1, s2) = (tau * (t1[j] + d1), tau * (t2[j] + d2));
            t1[j] -= s1;
            t2[j] -= s2;
            axpy2(lanes, -s1, -s2, v, b1, b2);
        }
        if let Some(last) = pairs.into_remainder().get_mut(..ld) {
            let (t, b) = last.split_at_mut(n);
            let b = &mut b[..rows];
            let s = tau * (t[j] + dot(lanes, v, b));
            t[j] -= s;
            axpy(lanes, -s, v, b);
        }
    }
}

/// Turns `(α, x)` into the reflector `I − τ·(1, v)(1, v)ᵀ` that maps it to `(β, 0)`: `α ← β`,
/// `x ← v`; returns `τ`, or `None` when `x` is already zero (the identity). Squares are summed
/// unscaled: the reduced columns are weighted, scaled Jacobian entries and residuals, many
/// orders of magnitude inside the range where a sum of squares neither overflows nor
/// underflows to zero.
#[inline(always)]
fn make_reflector<L: Lanes>(lanes: L, alpha: &mut f64, x: &mut [f64]) -> Option<f64> {
    let sq = dot(lanes, x, x);
    if sq == 0.0 {
        return None;
    }
    let a = *alpha;
    let norm = (a * a + sq).sqrt();
    let beta = if a >= 0.0 { -norm } else { norm };
    let scale = 1.0 / (a - beta);
    for e in x.iter_mut() {
        *e *= scale;
    }
    *alpha = beta;
    Some((beta - a) / beta)
}

/// The values of `len` that fill whole vectors.
#[inline(always)]
fn whole(len: usize) -> usize {
    len / LANES * LANES
}

/// `a · b` (equal lengths) in [`LANES`] partial sums, `((s₀ + s₁) + (s₂ + s₃))` plus the tail
/// in order: the same sums at every width.
#[inline(always)]
fn dot<L: Lanes>(lanes: L, a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "a dot product of equal lengths");
    let w = whole(a.len());
    finish_dot(lanes.dot(&a[..w], &b[..w]), &a[w..], &b[w..])
}

/// A dot product from its partial sums and the values past the whole vectors:
/// `((s₀ + s₁) + (s₂ + s₃))`, then the tail in order.
#[inline(always)]
fn finish_dot(acc: Vector, a: &[f64], b: &[f64]) -> f64 {
    let mut sum = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in a.iter().zip(b) {
        sum += x * y;
    }
    sum
}

/// `(a · b, a · c)`, each summed exactly as [`dot`] sums it.
#[inline(always)]
fn dot2<L: Lanes>(lanes: L, a: &[f64], b: &[f64], c: &[f64]) -> (f64, f64) {
    assert!(a.len() == b.len() && a.len() == c.len(), "dot products of equal lengths");
    let w = whole(a.len());
    let (ab, ac) = lanes.dot2(&a[..w], &b[..w], &c[..w]);
    (finish_dot(ab, &a[w..], &b[w..]), finish_dot(ac, &a[w..], &c[w..]))
}

/// `y ← y + s·x` (equal lengths; a multiply and an add per value at every width).
#[inline(always)]
fn axpy<L: Lanes>(lanes: L, s: f64, x: &[f64], y: &mut [f64]) {
    assert_eq!(x.len(), y.len(), "an update of equal lengths");
    let w = whole(x.len());
    lanes.axpy(s, &x[..w], &mut y[..w]);
    for (y, x) in y[w..].iter_mut().zip(&x[w..]) {
        *y += s * x;
    }
}

/// `y ← y + s·x` and `z ← z + t·x`, each as [`axpy`] computes it.
#[inline(always)]
fn axpy2<L: Lanes>(lanes: L, s: f64, t: f64, x: &[f64], y: &mut [f64], z: &mut [f64]) {
    assert!(x.len() == y.len() && x.len() == z.len(), "updates of equal lengths");
    let w = whole(x.len());
    lanes.axpy2(s, t, &x[..w], &mut y[..w], &mut z[..w]);
    for ((y, z), x) in y[w..].iter_mut().zip(&mut z[w..]).zip(&x[w..]) {
        *y += s * x;
        *z += t * x;
    }
}

/// Euclidean norm of `v`, summed as [`dot`] sums (four partial sums: vectorised at the baseline
/// width, where a running sum would not be).
pub(crate) fn norm(v: &[f64]) -> f64 {
    dot(Baseline, v, v).sqrt()
}

/// The Gram–Schmidt update of the column selection as a kernel: `v ← v − (b·v)·b`, then the
/// norm of the result if `with_norm`.
struct ProjectOut<'a> {
    v: &'a mut [f64],
    b: &'a [f64],
    with_norm: bool,
}

impl Kernel for ProjectOut<'_> {
    type Output = f64;
    #[inline(always)]
    fn run<L: Lanes>(self, lanes: L) -> f64 {
        let d = dot(lanes, self.b, self.v);
        axpy(lanes, -d, self.b, self.v);
        if self.with_norm { dot(lanes, self.v, self.v).sqrt() } else { 0.0 }
    }
}

/// `v ← v − (b·v)·b`: takes the component along the unit vector `b` out of `v` (one modified
/// Gram–Schmidt update), at `width` (the same sums and so the same bits at every width).
pub(crate) fn project_out(v: &mut [f64], b: &[f64], width: Width) {
    width.run(ProjectOut { v, b, with_norm: false });
}

/// [`project_out`], then the Euclidean norm of the result: bit for bit [`norm`] of it (the same
/// four partial sums), at the width of the update, while `v` is in cache.
pub(crate) fn project_out_norm(v: &mut [f64], b: &[f64], width: Width) -> f64 {
    width.run(ProjectOut { v, b, with_norm: true })
}

/// The `cols` singular values (non-increasing) of `a` (a wide `a` is first reduced to its square
/// factor, so the missing values are zeros), by faer's SVD without vectors: the analysis reads
/// only the values (rank, condition numbers, indices), and the vectors cost most of a small SVD.
pub(crate) fn svd_values(a: MatRef<'_, f64>) -> Result<Vec<f64>> {
    let (m, n) = a.shape();
    if a.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return Err(Error::Numerical("the matrix to decompose contains NaN or infinite entries".into()));
    }
    if n == 0 {
        return Ok(vec![]);
    }
    // Work on a square factor so there are always `n` values (the missing ones are zeros).
    let square;
    let a = if m < n {
        square = r_factor(a);
        square.as_ref()
    } else {
        a
    };
    let (m, n) = a.shape();
    let par = par_for(m, n);
    let no = svd::ComputeSvdVectors::No;
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut buf = MemBuffer::new(svd::svd_scratch::<f64>(m, n, no, no, par, Default::default()));
    svd::svd(a, s.as_mut(), None, None, par, MemStack::new(&mut buf), Default::default())
        .map_err(|e| Error::Numerical(format!("SVD did not converge: {e:?}")))?;
    Ok(s.column_vector().iter().copied().collect())
}

/// A thin singular value decomposition `a = U·diag(s)·Vᵀ` (faer, with the parallelism chosen
/// here: faer's convenience methods read its global setting, which hands even a 43 × 24 solve to
/// rayon's threads): `U` is `m × p`, `V` is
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
    let p = m.min(n);
    let par = par_for(m, n);
    let (mut s, mut u, mut v) = (faer::diag::Diag::<f64>::zeros(p), Mat::<f64>::zeros(m, p), Mat::<f64>::zeros(n, p));
    let thin = svd::ComputeSvdVectors::Thin;
    let mut buf = MemBuffer::new(svd::svd_scratch::<f64>(m, n, thin, thin, par, Default::default()));
    let a = MatRef::from_column_major_slice(a.as_slice(), m, n);
    svd::svd(a, s.as_mut(), Some(u.as_mut()), Some(v.as_mut()), par, MemStack::new(&mut buf), Default::default())
        .map_err(|e| Error::Numerical(format!("SVD did not converge: {e:?}")))?;
    let s = s.column_vector();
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

/// The least-squares solutions `x` of `a·x ≈ b` (one per column of `b`, `n × cols(b)`) for `a`
/// of full column rank with at least as many rows as columns, by faer's QR.
pub(crate) fn lstsq(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    use faer::linalg::qr::no_pivoting::{factor, solve};
    let (m, n) = a.shape();
    debug_assert!(m >= n && b.nrows() == m);
    let par = par_for(m, n);
    let bs = factor::recommended_block_size::<f64>(m, n);
    let (mut qr, mut coeff, mut rhs) = (a.to_owned(), Mat::<f64>::zeros(bs, n), b.to_owned());
    let mut buf = MemBuffer::new(faer::dyn_stack::StackReq::any_of(&[
        factor::qr_in_place_scratch::<f64>(m, n, bs, par, Default::default()),
        solve::solve_lstsq_in_place_scratch::<f64>(m, n, bs, b.ncols(), par),
    ]));
    factor::qr_in_place(qr.as_mut(), coeff.as_mut(), par, MemStack::new(&mut buf), Default::default());
    let conj = faer::Conj::No;
    solve::solve_lstsq_in_place_with_conj(
        qr.as_ref(),
        coeff.as_ref(),
        qr.as_ref(),
        conj,
        rhs.as_mut(),
        par,
        MemStack::new(&mut buf),
    );
    rhs.subrows(0, n).to_owned()
}

/// The largest eigenvalue of the symmetric matrix `a` (its lower triangle is read), without
/// eigenvectors; `None` when `a` holds a non-finite entry.
///
/// faer tridiagonalizes `a` (the kept library does the `n³` work); the largest eigenvalue of the
/// tridiagonal `T` is then found by bisection on Sturm counts ([`eigenvalues_below`]) instead of
/// faer's QR iteration for every eigenvalue: the yardstick of the explanation needs only this
/// one, and bisection costs about 60 halvings of `n` divisions where the iteration finds all
/// `n` (docs/benchmarks.md has the profile).
pub(crate) fn largest_eigenvalue(a: MatRef<'_, f64>) -> Option<f64> {
    use faer::linalg::evd::tridiag;
    if a.col_iter().any(|c| c.iter().any(|x| !x.is_finite())) {
        return None;
    }
    let n = a.nrows();
    if n == 0 {
        return None;
    }
    let par = par_for(n, n);
    let mut t = Mat::<f64>::zeros(n, n);
    t.copy_from_triangular_lower(a);
    let block = qr::recommended_block_size::<f64>(n, n);
    let mut householder = Mat::<f64>::zeros(block, n - 1);
    let mut buf = MemBuffer::new(tridiag::tridiag_in_place_scratch::<f64>(n, par, Default::default()));
    tridiag::tridiag_in_place(t.as_mut(), householder.as_mut(), par, MemStack::new(&mut buf), Default::default());
    let diag: Vec<f64> = (0..n).map(|i| t[(i, i)]).collect();
    let off: Vec<f64> = (1..n).map(|i| t[(i, i - 1)]).collect();
    Some(largest_tridiagonal_eigenvalue(&diag, &off))
}

/// The largest eigenvalue of the symmetric tridiagonal matrix with diagonal `diag` and
/// off-diagonal `off`, by bisection between Gershgorin's bounds (LAPACK `dstebz`'s method): to
/// the last bits of the bracket, since each Sturm count is exact for a matrix within a few
/// round-offs of `T` (Kahan).
fn largest_tridiagonal_eigenvalue(diag: &[f64], off: &[f64]) -> f64 {
    let n = diag.len();
    let radius = |i: usize| off.get(i.wrapping_sub(1)).map_or(0.0, |e| e.abs()) + off.get(i).map_or(0.0, |e| e.abs());
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, d) in diag.iter().enumerate() {
        lo = lo.min(d - radius(i));
        hi = hi.max(d + radius(i));
    }
    // LAPACK's floor of a pivot: keeps the count's divisions finite.
    let pivot_floor = f64::MIN_POSITIVE * off.iter().fold(1.0f64, |m, e| m.max(e * e));
    // Widened by a few round-offs so that every eigenvalue lies strictly below `hi` and the
    // largest at or above `lo`.
    let margin = 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) + pivot_floor;
    (lo, hi) = (lo - margin, hi + margin);
    loop {
        let mid = 0.5 * (lo + hi);
        // Done at the bracket's last bits (or at the pivot floor, for a zero matrix).
        if mid <= lo || mid >= hi || hi - lo <= 2.0 * f64::EPSILON * lo.abs().max(hi.abs()) + pivot_floor {
            return hi;
        }
        if eigenvalues_below(diag, off, mid, pivot_floor) == n {
            hi = mid;
        } else {
            lo = mid;
        }
    }
}

/// How many eigenvalues of the symmetric tridiagonal `(diag, off)` lie below `x`: the negative
/// pivots of the `LDLᵀ` factorization of `T − x·I` (Sylvester's law of inertia), a pivot below
/// `pivot_floor` in size taken as `−pivot_floor`.
fn eigenvalues_below(diag: &[f64], off: &[f64], x: f64, pivot_floor: f64) -> usize {
    let mut count = 0;
    let mut pivot = 1.0;
    for (i, d) in diag.iter().enumerate() {
        let coupling = if i == 0 { 0.0 } else { off[i - 1] * off[i - 1] / pivot };
        pivot = d - x - coupling;
        if pivot.abs() < pivot_floor {
            pivot = -pivot_floor;
        }
        if pivot < 0.0 {
            count += 1;
        }
    }
    count
}

#[cfg(test)]
mod eigenvalue_tests {
    use super::*;
    use proptest::prelude::*;

    /// faer's full eigenvalue solve, the reference.
    fn largest_by_faer(a: MatRef<'_, f64>) -> f64 {
        a.self_adjoint_eigenvalues(faer::Side::Lower).unwrap().into_iter().fold(f64::NEG_INFINITY, f64::max)
    }

    proptest! {
        /// Symmetric matrices of every kind the yardstick meets and more: Gram matrices of
        /// rank-deficient tall matrices (a redundant parameterisation), indefinite ones, repeated
        /// columns (repeated eigenvalues), widely scaled columns (SI lengths against angles).
        #[test]
        fn the_largest_eigenvalue_is_faers(
            n in 1usize..30,
            rank in 1usize..30,
            entries in prop::collection::vec(-1.0..1.0f64, 30 * 30),
            gram in any::<bool>(),
            repeat in any::<bool>(),
            scale_exp in prop::collection::vec(-3i32..3, 30),
        ) {
            let a = if gram {
                let rank = rank.min(n);
                let b = Mat::from_fn(2 * n, n, |i, j| {
                    let c = if repeat && j + 1 == n && n > 1 { 0 } else { j };
                    (0..rank).map(|r| entries[(i % 30) * 30 + r] * entries[r * 30 + c]).sum::<f64>()
                        * 10f64.powi(scale_exp[c])
                });
                b.transpose() * &b
            } else {
                Mat::from_fn(n, n, |i, j| entries[i.max(j) * 30 + i.min(j)])
            };
            let want = largest_by_faer(a.as_ref());
            let got = largest_eigenvalue(a.as_ref()).unwrap();
            let size = a.norm_max().max(f64::MIN_POSITIVE);
            prop_assert!((got - want).abs() <= 1e-12 * size, "{got} vs {want} (size {size})");
        }
    }

    #[test]
    fn the_zero_matrix_and_a_single_value() {
        assert!(largest_eigenvalue(Mat::<f64>::zeros(5, 5).as_ref()).unwrap().abs() <= 1e-300);
        assert!((largest_eigenvalue(Mat::from_fn(1, 1, |_, _| -3.5).as_ref()).unwrap() + 3.5).abs() <= 1e-15);
        let a = Mat::from_fn(3, 3, |i, j| if i == j { 2.0 } else { 0.0 });
        assert!((largest_eigenvalue(a.as_ref()).unwrap() - 2.0).abs() <= 4.0 * f64::EPSILON * 2.0);
        assert_eq!(largest_eigenvalue(Mat::from_fn(2, 2, |_, _| f64::NAN).as_ref()), None);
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

#[cfg(test)]
mod tests {
    use faer::Mat;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::{Par, Triangularizer, Width, par_for, r_factor};

    /// Large operations go to rayon, the small ones of a fit's iterations stay on the thread.
    #[test]
    fn only_large_operations_are_parallel() {
        assert!(matches!(par_for(1 << 10, 1 << 10), Par::Rayon(_)));
        assert!(matches!(par_for(120, 42), Par::Seq));
    }

    /// Random blocks of `rows` rows and `cols` columns, with one exactly zero column (a
    /// reflector of nothing) and one column a multiple of another (rank deficiency), when there
    /// are columns for them.
    fn blocks(rng: &mut ChaCha8Rng, cols: usize, rows: &[usize]) -> Vec<Mat<f64>> {
        rows.iter()
            .map(|&m| {
                let mut b = Mat::from_fn(m, cols, |_, _| rng.random_range(-1.0..1.0));
                for i in 0..m {
                    if cols > 2 {
                        b[(i, 2)] = 0.0;
                    }
                    if cols > 5 {
                        b[(i, 5)] = 3.0 * b[(i, 1)];
                    }
                }
                b
            })
            .collect()
    }

    /// Folds `blocks` with the vector width `width`.
    fn fold_all(blocks: &[Mat<f64>], width: Width) -> Mat<f64> {
        let cols = blocks[0].ncols();
        let mut tri = Triangularizer::new(cols, blocks.iter().map(|b| b.nrows()).max().unwrap_or(0));
        tri.width = width;
        for b in blocks {
            tri.block_mut(b.nrows()).copy_from(b);
            tri.fold(b.nrows());
        }
        tri.factor().to_owned()
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

        /// The structured fold of `[T; block]` (random widths, blocks shorter and longer than
        /// the width, odd lengths for the vector tails, zero and dependent columns) gives an
        /// upper-triangular `T` with `TᵀT` = `AᵀA` of all blocks stacked, to round-off, like
        /// faer's dense QR; and every vector width gives the same bits.
        #[test]
        fn the_fold_keeps_the_normal_equations_at_every_width(
            cols in 1usize..48,
            rows in proptest::collection::vec(1usize..160, 1..5),
            seed in 0u64..1000,
        ) {
            fold_matches_the_dense_factor(cols, &rows, seed);
        }
    }

    /// The sizes of a 120-touch UR5 calibration's folds and small odd ones.
    #[test]
    fn the_fold_keeps_the_normal_equations_at_the_fit_sizes() {
        for (cols, rows) in [(26, vec![120, 120, 37]), (9, vec![3, 1, 14, 9]), (44, vec![256, 5])] {
            fold_matches_the_dense_factor(cols, &rows, 19);
        }
    }

    /// The checks of `the_fold_keeps_the_normal_equations_at_every_width` for one case.
    fn fold_matches_the_dense_factor(cols: usize, rows: &[usize], seed: u64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        {
            let blocks = blocks(&mut rng, cols, rows);
            let t = fold_all(&blocks, Width::detect());
            for j in 0..cols {
                for i in j + 1..cols {
                    assert_eq!(t[(i, j)], 0.0, "below the diagonal at ({i}, {j})");
                }
            }
            let total: usize = rows.iter().sum();
            let mut stacked = Mat::<f64>::zeros(total, cols);
            let mut at = 0;
            for b in &blocks {
                stacked.as_mut().submatrix_mut(at, 0, b.nrows(), cols).copy_from(b);
                at += b.nrows();
            }
            let dense = r_factor(stacked.as_ref());
            let (ata, ttt, rtr) = (stacked.transpose() * &stacked, t.transpose() * &t, dense.transpose() * &dense);
            let scale = ata.norm_max();
            assert!((&ttt - &ata).norm_max() <= 1e-12 * scale, "TᵀT vs AᵀA: {:e}", (&ttt - &ata).norm_max());
            assert!((&rtr - &ata).norm_max() <= 1e-12 * scale, "faer's RᵀR vs AᵀA");
            let baseline = fold_all(&blocks, Width::Baseline);
            for j in 0..cols {
                for i in 0..cols {
                    assert_eq!(t[(i, j)].to_bits(), baseline[(i, j)].to_bits(), "width bits at ({i}, {j})");
                }
            }
        }
    }
}
