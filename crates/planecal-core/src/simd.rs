//! The vector width of the hand-written kernels (the Jacobian sweeps of `kinematics`, the
//! streamed QR fold and the Gram–Schmidt update of `linalg`), chosen at run time from what the
//! CPU offers: the pip wheel and the binaries are built for the baseline x86-64 (SSE2), and
//! `-C target-cpu=native` would make them unportable.
//!
//! A kernel is written once, generic over [`Lanes`] (the few vector operations it needs), and
//! run through [`Width::run`]: at the baseline with plain arrays (which the compiler
//! vectorises at two lanes), or with AVX2 intrinsics inside a function compiled for AVX2. Both
//! widths do the same operations in the same order — separate multiplies and adds, no fused
//! multiply-add — so the results are bit for bit the same on every machine.
//!
//! The AVX2 operations rest on one fact, that the CPU has AVX2, and [`Avx2`] is its proof: the
//! token's only constructor is [`Avx2::detect`], which asks the CPU. `std::arch` rather than
//! `pulp` (faer's SIMD layer): pulp's portable types choose the widest vectors of the CPU
//! (eight lanes with AVX-512), while the bits must not depend on the width.

/// Values per vector of the kernels' data: an AVX2 vector of `f64`; the baseline does a vector
/// as an array (two SSE2 halves), so the layout and the order of the sums are the same at
/// every width.
pub(crate) const LANES: usize = 4;

/// A vector of [`LANES`] values.
pub(crate) type Vector = [f64; LANES];

/// The widest kernels this CPU runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Width {
    /// Plain arrays (SSE2 on any x86-64; every other architecture as the compiler vectorises).
    Baseline,
    /// AVX2 vectors.
    #[cfg(target_arch = "x86_64")]
    Avx2(Avx2),
}

impl Width {
    /// The widest kernels this CPU runs.
    pub(crate) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if let Some(token) = Avx2::detect() {
            return Width::Avx2(token);
        }
        Width::Baseline
    }

    /// Runs `kernel` at this width.
    #[inline(always)]
    pub(crate) fn run<K: Kernel>(self, kernel: K) -> K::Output {
        match self {
            Width::Baseline => kernel.run(Baseline),
            #[cfg(target_arch = "x86_64")]
            Width::Avx2(token) => token.vectorize(kernel),
        }
    }
}

/// A computation written once over the vector operations of [`Lanes`]; its `run` is inlined
/// (`#[inline(always)]` in every implementation) into the function compiled for the width.
pub(crate) trait Kernel {
    /// What the kernel returns.
    type Output;
    /// The computation at the width of `lanes`.
    fn run<L: Lanes>(self, lanes: L) -> Self::Output;
}

/// The vector operations of the kernels, on slices whose length is a multiple of [`LANES`]
/// (checked: a wrong length panics).
pub(crate) trait Lanes: Copy {
    /// The lane-wise sums `Σ a[i]·b[i]` over `i ≡ l` (mod [`LANES`]), in order.
    fn dot(self, a: &[f64], b: &[f64]) -> Vector;
    /// [`Lanes::dot`] of `a` with `b` and with `c`, the loads of `a` shared.
    fn dot2(self, a: &[f64], b: &[f64], c: &[f64]) -> (Vector, Vector);
    /// `y ← y + s·x`.
    fn axpy(self, s: f64, x: &[f64], y: &mut [f64]);
    /// `y ← y + s·x` and `z ← z + t·x`, the loads of `x` shared.
    fn axpy2(self, s: f64, t: f64, x: &[f64], y: &mut [f64], z: &mut [f64]);
    /// `out[block] = lines · wrench` for each block of six lines (one vector each).
    fn block_columns(self, blocks: &[[Vector; 6]], wrench: [f64; 6], out: &mut [f64]);
}

/// Equal lengths, a whole number of vectors: what every [`Lanes`] operation needs.
#[inline(always)]
fn check_lengths(len: usize, others: &[usize]) {
    assert!(len.is_multiple_of(LANES) && others.iter().all(|&o| o == len), "whole vectors of equal lengths");
}

/// The baseline width: plain arrays.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Baseline;

impl Lanes for Baseline {
    #[inline(always)]
    fn dot(self, a: &[f64], b: &[f64]) -> Vector {
        check_lengths(a.len(), &[b.len()]);
        let mut acc = [0.0; LANES];
        for (x, y) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
            for l in 0..LANES {
                acc[l] += x[l] * y[l];
            }
        }
        acc
    }

    #[inline(always)]
    fn dot2(self, a: &[f64], b: &[f64], c: &[f64]) -> (Vector, Vector) {
        (self.dot(a, b), self.dot(a, c))
    }

    #[inline(always)]
    fn axpy(self, s: f64, x: &[f64], y: &mut [f64]) {
        check_lengths(x.len(), &[y.len()]);
        for (y, x) in y.iter_mut().zip(x) {
            *y += s * x;
        }
    }

    #[inline(always)]
    fn axpy2(self, s: f64, t: f64, x: &[f64], y: &mut [f64], z: &mut [f64]) {
        self.axpy(s, x, y);
        self.axpy(t, x, z);
    }

    #[inline(always)]
    fn block_columns(self, blocks: &[[Vector; 6]], wrench: [f64; 6], out: &mut [f64]) {
        check_lengths(out.len(), &[blocks.len() * LANES]);
        let [f0, f1, f2, n0, n1, n2] = wrench;
        for (o, [a, b, c, d, e, g]) in out.chunks_exact_mut(LANES).zip(blocks) {
            for j in 0..LANES {
                o[j] = a[j] * f0 + b[j] * f1 + c[j] * f2 + d[j] * n0 + e[j] * n1 + g[j] * n2;
            }
        }
    }
}

/// Proof that the CPU running the program has AVX2: made only by [`Avx2::detect`], so a
/// function that holds one may use AVX2 instructions. Every `unsafe` block of this module
/// rests on it (and only on it: loads and stores go through whole `[f64; 4]` chunks of
/// slices, so they are in bounds by construction).
#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Avx2(());

#[cfg(target_arch = "x86_64")]
impl Avx2 {
    /// The token, if this CPU has AVX2.
    pub(crate) fn detect() -> Option<Self> {
        std::arch::is_x86_feature_detected!("avx2").then_some(Avx2(()))
    }

    /// Runs `kernel` inside a function compiled for AVX2, so the kernel's inlined body and the
    /// intrinsics it calls are compiled with AVX2 instructions.
    #[inline(always)]
    fn vectorize<K: Kernel>(self, kernel: K) -> K::Output {
        #[target_feature(enable = "avx2")]
        fn with_avx2<K: Kernel>(token: Avx2, kernel: K) -> K::Output {
            kernel.run(token)
        }
        // SAFETY: the token exists, so the CPU has AVX2 (`Avx2::detect`).
        unsafe { with_avx2(self, kernel) }
    }
}

#[cfg(target_arch = "x86_64")]
impl Lanes for Avx2 {
    #[inline(always)]
    fn dot(self, a: &[f64], b: &[f64]) -> Vector {
        use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd};
        check_lengths(a.len(), &[b.len()]);
        let mut out = [0.0; LANES];
        // SAFETY: the token (AVX2); whole chunks of four values.
        unsafe {
            let mut acc = _mm256_setzero_pd();
            for (x, y) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)) {
                acc = _mm256_add_pd(acc, _mm256_mul_pd(_mm256_loadu_pd(x.as_ptr()), _mm256_loadu_pd(y.as_ptr())));
            }
            _mm256_storeu_pd(out.as_mut_ptr(), acc);
        }
        out
    }

    #[inline(always)]
    fn dot2(self, a: &[f64], b: &[f64], c: &[f64]) -> (Vector, Vector) {
        use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_setzero_pd, _mm256_storeu_pd};
        check_lengths(a.len(), &[b.len(), c.len()]);
        let mut out = ([0.0; LANES], [0.0; LANES]);
        // SAFETY: the token (AVX2); whole chunks of four values.
        unsafe {
            let (mut ab, mut ac) = (_mm256_setzero_pd(), _mm256_setzero_pd());
            for ((x, y), z) in a.chunks_exact(LANES).zip(b.chunks_exact(LANES)).zip(c.chunks_exact(LANES)) {
                let x = _mm256_loadu_pd(x.as_ptr());
                ab = _mm256_add_pd(ab, _mm256_mul_pd(x, _mm256_loadu_pd(y.as_ptr())));
                ac = _mm256_add_pd(ac, _mm256_mul_pd(x, _mm256_loadu_pd(z.as_ptr())));
            }
            _mm256_storeu_pd(out.0.as_mut_ptr(), ab);
            _mm256_storeu_pd(out.1.as_mut_ptr(), ac);
        }
        out
    }

    #[inline(always)]
    fn axpy(self, s: f64, x: &[f64], y: &mut [f64]) {
        use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd};
        check_lengths(x.len(), &[y.len()]);
        // SAFETY: the token (AVX2); whole chunks of four values.
        unsafe {
            let s = _mm256_set1_pd(s);
            for (x, y) in x.chunks_exact(LANES).zip(y.chunks_exact_mut(LANES)) {
                let sum = _mm256_add_pd(_mm256_loadu_pd(y.as_ptr()), _mm256_mul_pd(s, _mm256_loadu_pd(x.as_ptr())));
                _mm256_storeu_pd(y.as_mut_ptr(), sum);
            }
        }
    }

    #[inline(always)]
    fn axpy2(self, s: f64, t: f64, x: &[f64], y: &mut [f64], z: &mut [f64]) {
        use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd};
        check_lengths(x.len(), &[y.len(), z.len()]);
        // SAFETY: the token (AVX2); whole chunks of four values.
        unsafe {
            let (s, t) = (_mm256_set1_pd(s), _mm256_set1_pd(t));
            for ((x, y), z) in x.chunks_exact(LANES).zip(y.chunks_exact_mut(LANES)).zip(z.chunks_exact_mut(LANES)) {
                let v = _mm256_loadu_pd(x.as_ptr());
                _mm256_storeu_pd(y.as_mut_ptr(), _mm256_add_pd(_mm256_loadu_pd(y.as_ptr()), _mm256_mul_pd(s, v)));
                _mm256_storeu_pd(z.as_mut_ptr(), _mm256_add_pd(_mm256_loadu_pd(z.as_ptr()), _mm256_mul_pd(t, v)));
            }
        }
    }

    /// One block per vector. (Intrinsics because the compiler, left to itself, vectorises
    /// across blocks with gathers instead.)
    #[inline(always)]
    fn block_columns(self, blocks: &[[Vector; 6]], wrench: [f64; 6], out: &mut [f64]) {
        use std::arch::x86_64::{_mm256_add_pd, _mm256_loadu_pd, _mm256_mul_pd, _mm256_set1_pd, _mm256_storeu_pd};
        check_lengths(out.len(), &[blocks.len() * LANES]);
        let [f0, f1, f2, n0, n1, n2] = wrench;
        // SAFETY: the token (AVX2); whole arrays and chunks of four values.
        unsafe {
            let (f0, f1, f2) = (_mm256_set1_pd(f0), _mm256_set1_pd(f1), _mm256_set1_pd(f2));
            let (n0, n1, n2) = (_mm256_set1_pd(n0), _mm256_set1_pd(n1), _mm256_set1_pd(n2));
            for (o, [a, b, c, d, e, g]) in out.chunks_exact_mut(LANES).zip(blocks) {
                let mut sum = _mm256_mul_pd(_mm256_loadu_pd(a.as_ptr()), f0);
                sum = _mm256_add_pd(sum, _mm256_mul_pd(_mm256_loadu_pd(b.as_ptr()), f1));
                sum = _mm256_add_pd(sum, _mm256_mul_pd(_mm256_loadu_pd(c.as_ptr()), f2));
                sum = _mm256_add_pd(sum, _mm256_mul_pd(_mm256_loadu_pd(d.as_ptr()), n0));
                sum = _mm256_add_pd(sum, _mm256_mul_pd(_mm256_loadu_pd(e.as_ptr()), n1));
                sum = _mm256_add_pd(sum, _mm256_mul_pd(_mm256_loadu_pd(g.as_ptr()), n2));
                _mm256_storeu_pd(o.as_mut_ptr(), sum);
            }
        }
    }
}
