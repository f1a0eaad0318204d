use std::f64::consts::PI;
use std::time::Instant;

use planecal_core::identify::{calibrate, FitOptions, Loss};
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{puma560, KinematicModel, PumaOptions};
use planecal_core::simulate::{perturb, place_touches, stream_rng, JointNoise, NoiseShape, Sampling};

const DEG: f64 = PI / 180.0;

fn setup_planes(setup: &str) -> Vec<Plane> {
    let (a, b, c) = match setup {
        "I" => (10.0, -10.0, 5.0),
        "IV" => (0.0, 0.0, 0.0),
        _ => unreachable!(),
    };
    vec![
        Plane::from_height_and_tilts(0.0, 0.0, 0.0),
        Plane::from_height_and_tilts(0.3, a * DEG, 0.0),
        Plane::from_height_and_tilts(0.5, b * DEG, c * DEG),
    ]
}

#[test]
fn explore() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let names: Vec<&str> = planecal_core::model::PUMA_STUDY_PARAMETERS.iter().copied().filter(|n| *n != "link1.theta").collect();
    let idx = nominal.select(&names).unwrap();
    let mut rng = stream_rng(42, &[0]);
    let actual = perturb(&nominal, &idx, 1e-3, 0.1 * DEG, &mut rng).unwrap();
    let planes = setup_planes("I");
    let s0 = Sampling { roughness: 0.0, ..Default::default() };
    let t = Instant::now();
    let placed: Vec<_> = planes.iter().enumerate().map(|(s, p)| place_touches(&actual, p, 40, &s0, &mut stream_rng(42, &[1, s as u64])).unwrap()).collect();
    println!("placing {:?}", t.elapsed());
    let entries: Vec<PlaneEntry> = planes.iter().enumerate().map(|(s, p)| PlaneEntry { name: format!("P{s}"), plane: *p, estimated: false }).collect();
    let mut data = DataSet::new(6, entries.clone());
    for (s, pl) in placed.iter().enumerate() { for q in &pl.joints { data.add_touch(s, q).unwrap(); } }
    let t = Instant::now();
    let cal = calibrate(&nominal, &data, &FitOptions::default()).unwrap();
    println!("cal {:?} {:?} it {} hist {:?}", t.elapsed(), cal.termination, cal.iterations, cal.cost_history);
    let m = cal.calibrated_model();
    let mut worst: f64 = 0.0;
    for n in &names { let (a, b) = (m.value(n).unwrap(), actual.value(n).unwrap()); worst = worst.max((a-b).abs()/b.abs().max(0.1)); println!("{n}: {:.3e} {:.3e}", a - b, b); }
    println!("worst {worst:e}; fixed {:?}", cal.fixed);
    // MC
    let noise = JointNoise { shape: NoiseShape::Gaussian, intensity: 50e-6 };
    let t = Instant::now();
    let reps = 200;
    let mut vals: Vec<Vec<f64>> = vec![];
    let mut pred: Vec<Vec<f64>> = vec![];
    let mut unames = vec![];
    for rep in 0..reps {
        let mut nr = stream_rng(43, &[rep]);
        let mut d = DataSet::new(6, entries.clone());
        for (s, pl) in placed.iter().enumerate() { for q in &pl.joints { d.add_touch(s, &noise.apply(q, &mut nr)).unwrap(); } }
        let cal = calibrate(&nominal, &d, &FitOptions::default()).unwrap();
        assert!(cal.is_calibration());
        let u = cal.uncertainty.clone().unwrap();
        unames = u.names.clone();
        let m = cal.calibrated_model();
        vals.push(u.names.iter().map(|n| m.value(n).unwrap()).collect());
        pred.push(u.std_dev.iter().map(|s| s * s).collect());
    }
    println!("MC {:?}", t.elapsed());
    for (j, n) in unames.iter().enumerate() {
        let mean = vals.iter().map(|v| v[j]).sum::<f64>() / reps as f64;
        let var = vals.iter().map(|v| (v[j] - mean).powi(2)).sum::<f64>() / (reps - 1) as f64;
        let p = pred.iter().map(|v| v[j]).sum::<f64>() / reps as f64;
        println!("{n}: ratio {:.3}  bias/sd {:.2}", var / p, (mean - actual.value(n).unwrap()) / p.sqrt());
    }
}
