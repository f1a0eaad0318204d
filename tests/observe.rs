use std::f64::consts::PI;
use std::time::Instant;

use nalgebra::Vector3;
use planecal_core::measure::{DataSet, Estimate, Layout, Plane, PlaneEntry, Problem};
use planecal_core::model::{puma560, scara_rrp, KinematicModel, PumaOptions};
use planecal_core::observe::{analyze, LossKind, ObservabilityReport, ObserveOptions};
use planecal_core::simulate::{perturb, place_touches, stream_rng, Sampling};

const DEG: f64 = PI / 180.0;

fn setup_planes(setup: &str) -> Vec<Plane> {
    let (a, b, c) = match setup {
        "I" => (10.0, -10.0, 5.0),
        "II" => (20.0, -20.0, 10.0),
        "III" => (2.0, -2.0, 1.0),
        "IV" => (0.0, 0.0, 0.0),
        _ => unreachable!(),
    };
    vec![
        Plane::from_height_and_tilts(0.0, 0.0, 0.0),
        Plane::from_height_and_tilts(0.3, a * DEG, 0.0),
        Plane::from_height_and_tilts(0.5, b * DEG, c * DEG),
    ]
}

fn data_on(model: &KinematicModel, planes: &[Plane], estimated: &[bool], n: usize, sampling: &Sampling, seed: u64) -> DataSet {
    let entries = planes
        .iter()
        .enumerate()
        .map(|(s, p)| PlaneEntry { name: format!("P{s}"), plane: *p, estimated: estimated[s] })
        .collect();
    let mut data = DataSet::new(model.n_joints(), entries);
    for (s, p) in planes.iter().enumerate() {
        let mut rng = stream_rng(seed, &[s as u64]);
        let t = place_touches(model, p, n, sampling, &mut rng).unwrap();
        for q in &t.joints {
            data.add_touch(s, q).unwrap();
        }
    }
    data
}

fn report(model: &KinematicModel, data: &DataSet, opt: &ObserveOptions) -> ObservabilityReport {
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout).unwrap();
    analyze(&problem, &Estimate::initial(model, data), opt).unwrap()
}

#[test]
fn explore() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let t = Instant::now();
    for setup in ["I", "II", "III", "IV"] {
        let data = data_on(&nominal, &setup_planes(setup), &[false; 3], 40, &Sampling::default(), 7);
        println!("place {setup}: {:?}", t.elapsed());
        let r = report(&nominal, &data, &ObserveOptions::default());
        println!("== {setup}\n{}", r.summary());
    }
    let data = data_on(&nominal, &setup_planes("I")[..1], &[false; 1], 40, &Sampling::default(), 7);
    println!("== one plane\n{}", report(&nominal, &data, &ObserveOptions::default()).summary());
    let m = puma560(PumaOptions { tool_a: 0.0, ..Default::default() }).unwrap();
    let data = data_on(&m, &setup_planes("I"), &[false; 3], 40, &Sampling::default(), 7);
    println!("== tool a 0\n{}", report(&m, &data, &ObserveOptions::default()).summary());
    let mut m = nominal.clone();
    m.set_free(&["base.*"], true).unwrap();
    let s0 = Sampling { roughness: 0.0, ..Default::default() };
    let data = data_on(&m, &setup_planes("I"), &[false; 3], 40, &s0, 7);
    println!("== full base\n{}", report(&m, &data, &ObserveOptions::default()).summary());
    let mut planes = setup_planes("I");
    planes.push(Plane::from_height_and_tilts(0.5, 5.0 * DEG, 10.0 * DEG));
    let data = data_on(&m, &planes, &[false; 4], 40, &s0, 7);
    println!("== full base 4\n{}", report(&m, &data, &ObserveOptions::default()).summary());
    let data = data_on(&m, &setup_planes("I"), &[true; 3], 40, &s0, 7);
    println!("== all est\n{}", report(&m, &data, &ObserveOptions::default()).summary());
    let data = data_on(&m, &setup_planes("I"), &[false, true, true], 40, &s0, 7);
    println!("== one known\n{}", report(&m, &data, &ObserveOptions::default()).summary());
    println!("total {:?}", t.elapsed());
}
