//! Calibrating twice: the second run starts from the first one's output.

#[path = "common/robots.rs"]
mod robots;
#[path = "common/setups.rs"]
mod setups;

use planecal_core::identify::{calibrate, FitOptions};
use planecal_core::measure::PlaneEntry;
use robots::*;

#[test]
fn explore_puma() {
    let nominal = puma();
    let actual = actual_of(&nominal, 5);
    let planes: Vec<PlaneEntry> = setups::setup_planes("I").into_iter().enumerate().map(|(i, p)| PlaneEntry { name: format!("p{i}"), plane: p, estimated: false }).collect();
    let data = touches(&actual, planes, 40, &NOISE, 6);
    let first = calibrate(&nominal, &data, &FitOptions::default()).unwrap();
    println!("first {:?}\n{}", first.termination, first.observability.summary());
    let second = calibrate(first.calibrated_model(), &data, &FitOptions::default()).unwrap();
    println!("second {:?}\n{}", second.termination, second.observability.summary());
    println!("link0.a {}", first.calibrated_model().value("link0.a").unwrap());
}

#[test]
fn explore_ur5_scale() {
    let mut nominal = ur5([0.01, 0.02, 0.1]);
    println!("{:?}", nominal.parameters().iter().filter(|p| p.free).map(|p| (&p.name, p.value)).collect::<Vec<_>>());
    nominal.set_free_only(&["shoulder_*", "elbow_*", "wrist_*"]).unwrap();
    println!("{:?}", nominal.parameters().iter().map(|p| (&p.name, p.value, p.free)).collect::<Vec<_>>());
    let actual = actual_of(&nominal, 5);
    let data = touches(&actual, four_planes(0.6, true), 100, &NOISE, 6);
    let first = calibrate(&nominal, &data, &FitOptions::default()).unwrap();
    println!("first {:?}\n{}", first.termination, first.observability.summary());
}
