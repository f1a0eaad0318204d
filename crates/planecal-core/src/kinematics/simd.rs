//! Which vector width the Jacobian sweeps (and the streamed QR fold of `linalg`) run at, chosen
//! once per [`super::Workspace`] (and `Triangularizer`) from what the CPU running the program
//! offers (the pip wheel and the binaries are built for the baseline x86-64, which has SSE2
//! only; `-C target-cpu=native` would make them unportable).
//!
//! The kernels are one body compiled twice: at the baseline (two lanes) and inside a
//! `#[target_feature(enable = "avx2")]` wrapper (four lanes), over arrays of [`LANES`] values. Both evaluate every column with
//! the same operations in the same order — separate multiplies and adds, no fused
//! multiply-add — so the results are bit for bit the same on every machine. `std::arch`
//! feature detection is used rather than `pulp` (which faer uses internally): the project
//! keeps its direct dependencies to a fixed list, and the kernels need only the two
//! attributes, no intrinsics.

/// The vector width of the sweeps on this CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Width {
    /// Two lanes (SSE2, any x86-64; also every other architecture, scalar or as the compiler
    /// vectorises).
    Baseline,
    /// Four lanes (AVX2).
    #[cfg(target_arch = "x86_64")]
    Avx2,
}

/// Values per vector of the sweeps' data (the widest kernel's lanes; the baseline does a
/// vector in two halves): the layout is the same at every width.
pub(crate) const LANES: usize = 4;

impl Width {
    /// The widest kernel this CPU runs.
    pub(crate) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Width::Avx2;
        }
        Width::Baseline
    }
}
