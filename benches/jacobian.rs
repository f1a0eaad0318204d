//! Time per touch of the identification hot path on the PUMA 560: a touch's identification
//! row `nᵀ ∂r/∂p` (`projected_jacobian_into`), the tool point with its full 3-D parameter
//! Jacobian (`point_jacobian_into`), both over all 40 parameters with a reused `Scratch` and no
//! allocation, and plain FK (`tool_point`, checked).
//!
//! Run: `cargo bench -p planecal-core --bench jacobian` (add `-- --quick` for a short run).
//! Each iteration is one touch: the joint vector cycles through 1024 pre-drawn configurations
//! within the joint limits, so branch predictors and caches see varying input.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use planecal_core::model::{puma560, PumaOptions};
use planecal_core::Scratch;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N_CONFIGS: usize = 1024; // power of two: the index wraps with a mask

fn configs(model: &planecal_core::KinematicModel) -> Vec<[f64; 6]> {
    let mut rng = ChaCha8Rng::seed_from_u64(560);
    (0..N_CONFIGS)
        .map(|_| std::array::from_fn(|j| {
            let (lo, hi) = model.joints()[j].limits;
            rng.random_range(lo..hi)
        }))
        .collect()
}

fn per_touch(c: &mut Criterion) {
    let model = puma560(PumaOptions::default()).expect("built-in model");
    let n_params = model.n_params();
    let values = model.values();
    let qs = configs(&model);

    let mut group = c.benchmark_group("puma560_per_touch");
    group.throughput(Throughput::Elements(1));

    let mut scratch = Scratch::new(&model);
    let mut jac = vec![0.0; 3 * n_params];
    group.bench_function(format!("point_jacobian_into_all_{n_params}_params"), |b| {
        let mut i = 0usize;
        b.iter(|| {
            let q = &qs[i & (N_CONFIGS - 1)];
            i = i.wrapping_add(1);
            let tip = model.point_jacobian_into(black_box(&values), black_box(q), &mut scratch, &mut jac);
            black_box((tip, &jac));
        })
    });

    let normal = nalgebra::Vector3::new(0.3, -0.5, 0.8).normalize();
    let mut row = vec![0.0; n_params];
    group.bench_function(format!("plane_row_all_{n_params}_params"), |b| {
        let mut i = 0usize;
        b.iter(|| {
            let q = &qs[i & (N_CONFIGS - 1)];
            i = i.wrapping_add(1);
            let tip = model.projected_jacobian_into(black_box(&values), black_box(q), black_box(&normal), &mut scratch, &mut row);
            black_box((tip, &row));
        })
    });

    group.bench_function("tool_point", |b| {
        let mut i = 0usize;
        b.iter(|| {
            let q = &qs[i & (N_CONFIGS - 1)];
            i = i.wrapping_add(1);
            black_box(model.tool_point(black_box(q)).expect("valid joints"))
        })
    });

    group.finish();
}

criterion_group!(benches, per_touch);
criterion_main!(benches);
