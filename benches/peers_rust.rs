//! Speed-target benchmarks across three arms: the PUMA 560 (built-in, Hayati/DH, 40
//! parameters), a UR5 and a Franka Panda loaded from inline URDF joint origins
//! (`benches/peers_common.rs`; 6-parameter joint frames, 60 and 67 parameters).
//!
//! ```sh
//! cargo bench -p planecal-core --bench peers_rust                 # everything but 10⁶
//! cargo bench -p planecal-core --bench peers_rust -- per_touch    # one group (criterion filter)
//! PLANECAL_BENCH_1M=1 cargo bench -p planecal-core --bench peers_rust -- calibrate_1m  # 10⁶ touches
//! ```
//!
//! Groups (ids are `group/function`):
//! - `per_touch/<arm>_<n>p`: one `kinematics::point_jacobian` (tool point + the full
//!   3 × n_params Jacobian, every parameter), reused `Workspace`, one core; the joint vector cycles
//!   through 1024 random configurations within the limits. `per_touch/<arm>_<n>p_plane_row`:
//!   one touch's identification row `nᵀ ∂r/∂p` (`kinematics::projected_jacobian`), every parameter.
//! - `linearize/<arm>_{known_planes,estimated_planes,points}`: `measure::Problem::linearize` on
//!   1000 touches (4 planes) or 1000 point measurements, every model parameter a column (plus
//!   3 per estimated plane); throughput is per touch / per point (a point is 3 rows), so
//!   criterion's "elem/s" is touches per second. 1000 < the problem's parallel chunk (1024):
//!   one core.
//! - `calibrate/…`: the whole `identify::calibrate` (observability analysis, LM, covariance)
//!   from the nominal model on data made by a perturbed "actual" robot (1 mm / 0.1°) with
//!   50 µrad joint noise. `paper_puma560_120` is the study's set-up I (24 parameters);
//!   `ur5_planes_*` uses 4 known planes and the 42 joint-frame parameters of the UR5;
//!   `ur5_points_*` the same 42 from point measurements.
//! - `observe/…`: `observe::analyze` alone on the same data.
//! - `calibrate_1m/ur5_planes/1000000`: 10⁶ touches, sample size 10; runs only with
//!   `PLANECAL_BENCH_1M=1` (it takes minutes). Peak memory: `benches/calib_scale.rs`.
//!
//! Each calibration set-up prints one line (to stderr) with its outcome: termination,
//! iterations, estimated unknowns, and the mean/max tool-point error of the calibrated model
//! against the actual robot over 2000 random configurations.

#[path = "peers_common.rs"]
mod common;

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use planecal_core::Model;
use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::kinematics::{Workspace, point_jacobian, projected_jacobian};
use planecal_core::measure::{DataSet, Estimate, Layout, Problem};
use planecal_core::observe::{ObserveOptions, analyze};

fn arms() -> Vec<(&'static str, Model, f64)> {
    // (name, model with every parameter free, reach scale for the planes)
    let all = |m: Model| m.with_free_only(&["*"]).unwrap();
    vec![("puma560", all(common::puma()), 1.0), ("ur5", all(common::ur5()), 1.0), ("panda", all(common::panda()), 1.0)]
}

fn per_touch(c: &mut Criterion) {
    let mut group = c.benchmark_group("per_touch");
    group.throughput(Throughput::Elements(1));
    for (name, model, _) in arms() {
        let values = model.values();
        let qs = common::configs(&model);
        let mut ws = Workspace::new(&model);
        group.bench_function(format!("{name}_{}p", model.n_params()), |b| {
            let mut i = 0usize;
            b.iter(|| {
                let q = &qs[i & 1023];
                i = i.wrapping_add(1);
                let tip = point_jacobian(&model, black_box(values), &mut ws, black_box(q));
                black_box((tip, ws.row(0), ws.row(1), ws.row(2)));
            })
        });
        // One touch's identification row: nᵀ ∂r/∂p for every parameter.
        let normal = nalgebra::Vector3::new(0.3, -0.5, 0.8).normalize();
        group.bench_function(format!("{name}_{}p_plane_row", model.n_params()), |b| {
            let mut i = 0usize;
            b.iter(|| {
                let q = &qs[i & 1023];
                i = i.wrapping_add(1);
                let tip = projected_jacobian(&model, black_box(values), &mut ws, black_box(q), black_box(&normal));
                black_box((tip, ws.row(0)));
            })
        });
    }
    group.finish();
}

fn linearize(c: &mut Criterion) {
    const N: usize = 1000;
    let mut group = c.benchmark_group("linearize");
    group.throughput(Throughput::Elements(N as u64));
    for (name, model, scale) in arms() {
        let sets: [(&str, DataSet); 3] = [
            ("known_planes", common::random_touches(&model, common::planes(scale, false), N)),
            ("estimated_planes", common::random_touches(&model, common::planes(scale, true), N)),
            ("points", common::random_points(&model, N)),
        ];
        for (kind, data) in &sets {
            let layout = Layout::new(data, model.free_indices());
            let problem = Problem::new(&model, data, &layout).unwrap();
            let est = Estimate::initial(&model, data);
            let mut r = vec![0.0; problem.n_rows()];
            let mut jac = vec![0.0; problem.n_rows() * problem.n_cols()];
            group.bench_function(format!("{name}_{kind}_{}cols", problem.n_cols()), |b| {
                b.iter(|| {
                    problem.linearize(black_box(&est), &mut r, &mut jac);
                    black_box((&r, &jac));
                })
            });
        }
    }
    group.finish();
}

fn made_and_described(name: &str, n: usize) -> (Model, Model, DataSet) {
    let (nominal, actual, data) = common::setup(name, n);
    common::describe(name, n, &nominal, &actual, &data);
    (nominal, actual, data)
}

fn calibrate_group(c: &mut Criterion) {
    let mut group = c.benchmark_group("calibrate");
    group.sample_size(10).measurement_time(Duration::from_secs(5)).warm_up_time(Duration::from_secs(1));
    for (name, n) in [
        ("paper_puma560", 120),
        ("ur5_planes", 120),
        ("ur5_planes", 10_000),
        ("ur5_points", 120),
        ("ur5_points", 10_000),
    ] {
        // Criterion calls the closure once per warm-up and per sample: make the data once, and
        // only when the filter selects this benchmark.
        let mut made = None;
        group.bench_function(BenchmarkId::new(name, n), |b| {
            let (nominal, _, data) = made.get_or_insert_with(|| made_and_described(name, n));
            let options = FitOptions::default();
            b.iter(|| black_box(calibrate(nominal, data, &options).unwrap()))
        });
    }
    group.finish();
}

fn observe_group(c: &mut Criterion) {
    let mut group = c.benchmark_group("observe");
    group.sample_size(10).measurement_time(Duration::from_secs(3)).warm_up_time(Duration::from_secs(1));
    for (name, n) in [("paper_puma560", 120), ("ur5_planes", 120), ("ur5_planes", 10_000), ("ur5_points", 10_000)] {
        let mut made = None;
        group.bench_function(BenchmarkId::new(name, n), |b| {
            let (nominal, _, data) = made.get_or_insert_with(|| common::setup(name, n));
            let (nominal, data) = (&*nominal, &*data);
            let layout = Layout::new(data, nominal.free_indices());
            let problem = Problem::new(nominal, data, &layout).unwrap();
            let est = Estimate::initial(nominal, data);
            let options = ObserveOptions::default();
            b.iter(|| black_box(analyze(&problem, &est, &options).unwrap()))
        });
    }
    group.finish();
}

fn calibrate_1m(c: &mut Criterion) {
    if std::env::var_os("PLANECAL_BENCH_1M").is_none() {
        eprintln!("calibrate_1m skipped: set PLANECAL_BENCH_1M=1 to run the 10^6-touch group (minutes)");
        return;
    }
    let mut group = c.benchmark_group("calibrate_1m");
    // One calibration per sample (flat sampling): ~10 runs of a few seconds each.
    group
        .sample_size(10)
        .sampling_mode(SamplingMode::Flat)
        .measurement_time(Duration::from_secs(40))
        .warm_up_time(Duration::from_millis(1));
    let mut made = None;
    group.bench_function(BenchmarkId::new("ur5_planes", 1_000_000), |b| {
        let (nominal, _, data) = made.get_or_insert_with(|| made_and_described("ur5_planes", 1_000_000));
        let options = FitOptions::default();
        b.iter(|| black_box(calibrate(nominal, data, &options).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, per_touch, linearize, calibrate_group, observe_group, calibrate_1m);
criterion_main!(benches);
