//! Criterion benchmark of the whole identification of the paper-size problem: 120 touches on
//! three known planes (set-up I), 24 free parameters of the PUMA 560, joint noise 50 µrad.

use criterion::{Criterion, criterion_group, criterion_main};
use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::measure::{DataSet, PlaneEntry};
use planecal_core::measure::{Estimate, Layout, Problem};
use planecal_core::model::{PumaOptions, puma560};
use planecal_core::observe::{ObserveOptions, analyze};
use planecal_core::simulate::{
    JointNoise, NoiseShape, PAPER_STUDY, Sampling, Scenario, perturb, place_touches, stream_rng,
};
use std::hint::black_box;

fn paper_problem() -> (planecal_core::Model, DataSet) {
    let scenario = Scenario::from_toml(PAPER_STUDY, std::path::Path::new("paper")).unwrap();
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut rng = stream_rng(7, &[0]);
    let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let planes: Vec<PlaneEntry> = scenario.setups[0]
        .planes
        .iter()
        .map(|p| PlaneEntry { name: p.name.clone(), plane: p.plane(), estimated: false })
        .collect();
    let noise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };
    let mut data = DataSet::new(nominal.n_joints(), planes.clone());
    for (s, p) in planes.iter().enumerate() {
        for q in place_touches(&actual, &p.plane, 40, &Sampling::default(), &mut rng).unwrap().joints {
            data.add_touch(s, &noise.apply(&q, &mut rng)).unwrap();
        }
    }
    (nominal, data)
}

fn bench_fit(c: &mut Criterion) {
    let (nominal, data) = paper_problem();
    let options = FitOptions::default();
    c.bench_function("calibrate/paper_120_touches_24_params", |b| {
        b.iter(|| black_box(calibrate(&nominal, &data, &options).unwrap()))
    });
    let layout = Layout::new(&data, nominal.free_indices());
    let problem = Problem::new(&nominal, &data, &layout).unwrap();
    let est = Estimate::initial(&nominal, &data);
    c.bench_function("observe/paper_120_touches_24_params", |b| {
        b.iter(|| black_box(analyze(&problem, &est, &ObserveOptions::default()).unwrap()))
    });
}

criterion_group!(benches, bench_fit);
criterion_main!(benches);
