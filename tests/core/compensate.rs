//! Compensation with a calibrated model: the actual tool reaches targets within the
//! calibration's verification error, against millimetres without compensation.

use nalgebra::Vector3;
use planecal_core::compensate::compensate;
use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::ik::{IkOptions, IkTarget};
use planecal_core::kinematics::tool_pose;
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{Model, PumaOptions, puma560};
use planecal_core::simulate::{JointNoise, NoiseShape, Sampling, perturb, place_touches, stream_rng};

/// Targets, and a home pose on their branch (the controller's usual start).
fn targets(model: &Model, n: usize) -> (Vec<IkTarget>, Vec<f64>) {
    // Points of a patch 250 mm above plane I with the tool pointing down, tilted up to 20°.
    let mut rng = stream_rng(42, &[9]);
    let sampling = Sampling { roughness: 0.0, max_tilt: 20f64.to_radians(), patch: [0.5, 0.5], ..Sampling::default() };
    let placed = place_touches(model, &Plane::from_height_and_tilts(0.25, 0.0, 0.0), n, &sampling, &mut rng).unwrap();
    let goals = placed
        .joints
        .iter()
        .map(|q| {
            let pose = tool_pose(model, model.values(), q).unwrap();
            IkTarget { point: pose.translation, axis: Some(pose.rotation.column(2).into_owned()) }
        })
        .collect();
    (goals, placed.joints[0].clone())
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn compensated_targets_are_reached_within_the_verification_error() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut rng = stream_rng(10, &[1]);
    let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let planes: Vec<PlaneEntry> = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)]
        .iter()
        .enumerate()
        .map(|(i, &(h, ax, ay)): (usize, &(f64, f64, f64))| PlaneEntry {
            name: format!("P{i}"),
            plane: Plane::from_height_and_tilts(h, f64::to_radians(ax), f64::to_radians(ay)),
            estimated: false,
        })
        .collect();
    let noise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };
    let mut data = DataSet::new(6, planes.clone());
    for (s, p) in planes.iter().enumerate() {
        for q in place_touches(&actual, &p.plane, 40, &Sampling::default(), &mut rng).unwrap().joints {
            data.add_touch(s, &noise.apply(&q, &mut rng)).unwrap();
        }
    }
    let cal = calibrate(&nominal, &data, &FitOptions::default()).unwrap();
    assert!(cal.is_calibration(), "{:?}", cal.termination);
    let calibrated = cal.calibrated_model();

    // Verification error of the calibration on the study's verification plane.
    let ver = place_touches(
        &actual,
        &Plane::from_height_and_tilts(0.5, 5f64.to_radians(), 10f64.to_radians()),
        20,
        &Sampling::default(),
        &mut rng,
    )
    .unwrap();
    let ver_err: Vec<f64> = ver
        .joints
        .iter()
        .zip(&ver.points)
        .map(|(q, p)| {
            (tool_pose(calibrated, calibrated.values(), &noise.apply(q, &mut rng)).unwrap().translation - p).norm()
        })
        .collect();
    let verification = mean(&ver_err);

    let (goals, home) = targets(&nominal, 30);
    let comp = compensate(&nominal, calibrated, &goals, &home, &IkOptions::default()).unwrap();
    let mut compensated = vec![];
    let mut uncompensated = vec![];
    let mut cartesian = vec![];
    for (c, g) in comp.iter().zip(&goals) {
        let (Some(q), Some(qn)) = (&c.joints, &c.nominal_joints) else {
            panic!("target {} not compensated: {:?}", c.target, c.problem)
        };
        compensated.push((tool_pose(&actual, actual.values(), q).unwrap().translation - g.point).norm());
        uncompensated.push((tool_pose(&actual, actual.values(), qn).unwrap().translation - g.point).norm());
        if c.corrected_point.is_some() {
            cartesian.push(c.target);
        }
    }
    let (ec, eu) = (mean(&compensated), mean(&uncompensated));
    println!(
        "verification {:.4} mm, compensated {:.4} mm, uncompensated {:.4} mm",
        verification * 1e3,
        ec * 1e3,
        eu * 1e3
    );
    assert!(eu > 0.5e-3, "uncompensated error should be millimetres: {eu}");
    assert!(ec < 2.0 * verification.max(0.05e-3), "compensated {ec} vs verification {verification}");
    assert!(
        cartesian.len() >= goals.len() * 9 / 10,
        "Cartesian corrections for {} of {} targets",
        cartesian.len(),
        goals.len()
    );
}

#[test]
fn compensating_with_the_nominal_model_returns_the_input() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let (goals, home) = targets(&nominal, 10);
    for c in compensate(&nominal, &nominal, &goals, &home, &IkOptions::default()).unwrap() {
        let g = &goals[c.target];
        let p: Vector3<f64> = c.corrected_point.expect("a nominal round trip always corrects");
        assert!((p - g.point).norm() < 1e-9, "{c:?}");
        assert!((c.corrected_axis.unwrap() - g.axis.unwrap()).norm() < 1e-9);
        assert_eq!(c.joints, c.nominal_joints);
    }
}

#[test]
fn unreachable_targets_are_reported_not_passed_through() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let far = IkTarget { point: Vector3::new(3.0, 0.0, 0.5), axis: None };
    let c = &compensate(&nominal, &nominal, &[far], &[0.0; 6], &IkOptions::default()).unwrap()[0];
    assert!(c.problem.is_some() && c.corrected_point.is_none() && c.joints.is_none());
}
