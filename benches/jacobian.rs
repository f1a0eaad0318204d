//! Time per touch of the identification hot path on the PUMA 560: a touch's identification
//! row `nᵀ ∂r/∂p` (`kinematics::projected_jacobian`), the tool point with its full 3-D parameter
//! Jacobian (`kinematics::point_jacobian`), both over all 40 parameters with a reused `Workspace`
//! and no allocation, and plain FK (`kinematics::tool_pose`, checked). The benchmark ids keep
//! their earlier names so figures stay comparable across versions.
//!
//! Run: `cargo bench -p planecal-core --bench jacobian` (add `-- --quick` for a short run).
//! Each iteration is one touch: the joint vector cycles through 1024 pre-drawn configurations
//! within the joint limits, so branch predictors and caches see varying input.

use planecal_core::kinematics::tool_pose;
use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use planecal_core::kinematics::{Workspace, point_jacobian, projected_jacobian};
use planecal_core::model::{PumaOptions, puma560};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N_CONFIGS: usize = 1024; // power of two: the index wraps with a mask

fn configs(model: &planecal_core::Model) -> Vec<[f64; 6]> {
    let mut rng = ChaCha8Rng::seed_from_u64(560);
    (0..N_CONFIGS)
        .map(|_| {
            std::array::from_fn(|j| {
                let (lo, hi) = model.joints()[j].limits;
                rng.random_range(lo..hi)
            })
        })
        .collect()
}

fn per_touch(c: &mut Criterion) {
    let model = puma560(PumaOptions::default()).expect("built-in model");
    let n_params = model.n_params();
    let values = model.values();
    let qs = configs(&model);

    let mut group = c.benchmark_group("puma560_per_touch");
    group.throughput(Throughput::Elements(1));

    let mut ws = Workspace::new(&model);
    group.bench_function(format!("point_jacobian_into_all_{n_params}_params"), |b| {
        let mut i = 0usize;
        b.iter(|| {
            let q = &qs[i & (N_CONFIGS - 1)];
            i = i.wrapping_add(1);
            let tip = point_jacobian(&model, black_box(values), &mut ws, black_box(q));
            black_box((tip, ws.row(0), ws.row(1), ws.row(2)));
        })
    });

    let normal = nalgebra::Vector3::new(0.3, -0.5, 0.8).normalize();
    group.bench_function(format!("plane_row_all_{n_params}_params"), |b| {
        let mut i = 0usize;
        b.iter(|| {
            let q = &qs[i & (N_CONFIGS - 1)];
            i = i.wrapping_add(1);
            let tip = projected_jacobian(&model, black_box(values), &mut ws, black_box(q), black_box(&normal));
            black_box((tip, ws.row(0)));
        })
    });

    group.bench_function("tool_point", |b| {
        let mut i = 0usize;
        b.iter(|| {
            let q = &qs[i & (N_CONFIGS - 1)];
            i = i.wrapping_add(1);
            black_box(tool_pose(&model, model.values(), black_box(q)).expect("valid joints").translation)
        })
    });

    group.finish();
}

criterion_group!(benches, per_touch);
criterion_main!(benches);
