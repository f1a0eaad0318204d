//! Calibrating twice (issue 14, case 1): the second run starts from the first one's output —
//! a model that is no longer exactly the nominal one (θ0/θ1 of the PUMA are then only nearly
//! redundant, `link0.a ≠ 0`) — and must be a converged calibration that moves the tool by less
//! than 1 µm RMS over the workspace.

use crate::common::robots;
use crate::common::setups;

use planecal_core::identify::{FitOptions, Termination, calibrate};
use planecal_core::measure::{DataSet, PlaneEntry};
use planecal_core::model::Model;
use planecal_core::observe::{LossKind, MOTION_TOLERANCE};
use robots::*;

/// Largest RMS tool-point change allowed between the first and the second calibration (m).
const SECOND_RUN_CHANGE: f64 = 1e-6;

fn calibrate_twice(name: &str, nominal: &Model, data: &DataSet) {
    let first = calibrate(nominal, data, &FitOptions::default()).unwrap();
    assert!(first.is_calibration(), "{name}: first run {:?}\n{}", first.termination, first.observability.summary());
    let second = calibrate(first.calibrated_model(), data, &FitOptions::default()).unwrap();
    assert!(
        matches!(second.termination, Termination::Converged(_)),
        "{name}: second run {:?}\n{}",
        second.termination,
        second.observability.summary()
    );
    // Every loss of the second run is harmless and checked: nothing that moves the tool.
    for l in &second.observability.lost {
        assert!(!l.kind.is_incomplete(), "{name}: {l:?}");
        if l.kind == LossKind::Redundant {
            assert!(l.tool_motion <= MOTION_TOLERANCE, "{name}: {l:?}");
        }
    }
    let change = rms_difference(first.calibrated_model(), second.calibrated_model(), 500, 9);
    assert!(change < SECOND_RUN_CHANGE, "{name}: the second run moved the tool by {:.3} µm RMS", change * 1e6);
}

fn known(planes: Vec<planecal_core::measure::Plane>) -> Vec<PlaneEntry> {
    planes
        .into_iter()
        .enumerate()
        .map(|(i, p)| PlaneEntry { name: format!("plane{i}"), plane: p, estimated: false })
        .collect()
}

#[test]
fn puma_setups_i_to_iii_calibrate_again_from_their_own_output() {
    let nominal = puma();
    for (k, setup) in ["I", "II", "III"].iter().enumerate() {
        let actual = actual_of(&nominal, 10 + k as u64);
        let data = touches(&actual, known(setups::setup_planes(setup)), 40, &NOISE, 20 + k as u64);
        calibrate_twice(&format!("PUMA set-up {setup}"), &nominal, &data);
    }
}

/// The case as reported: a calibrated `link0.a` of 1 µm is enough to make θ0/θ1 only nearly
/// redundant; it must stay redundant (below the stated tolerance), never "unobservable".
#[test]
fn puma_with_link0_a_of_one_micrometre_keeps_the_joint1_offsets_redundant() {
    let mut nominal = puma();
    let actual = actual_of(&nominal, 3);
    let data = touches(&actual, known(setups::setup_planes("I")), 40, &NOISE, 4);
    nominal = nominal.with_value("link0.a", 1e-6).unwrap();
    let cal = calibrate(&nominal, &data, &FitOptions::default()).unwrap();
    assert!(cal.is_calibration(), "{:?}\n{}", cal.termination, cal.observability.summary());
    let lost = &cal.observability.lost;
    assert_eq!(lost.len(), 1, "{}", cal.observability.summary());
    assert_eq!(lost[0].kind, LossKind::Redundant, "{:?}", lost[0]);
    assert!(
        lost[0].combination.iter().any(|c| c.0 == "link0.theta")
            && lost[0].combination.iter().any(|c| c.0 == "link1.theta"),
        "{:?}",
        lost[0]
    );
}

/// Joint offsets and frame translations free: the frame rotations of a URDF arm add directions
/// so weak (condition number ~5e4 in SI) that two fits of the same data differ by micrometres
/// along them, which is the conditioning of that parameter set, not a second-run defect.
const URDF_FREE: [&str; 4] = ["*.offset", "*.x", "*.y", "*.z"];

#[test]
fn ur5_with_known_planes_calibrates_again_from_its_own_output() {
    let mut nominal = ur5([0.1, 0.0, 0.05]);
    nominal = nominal.with_free_only(&URDF_FREE).unwrap();
    nominal = nominal.with_free(&["base.*", "tool.*"], false).unwrap();
    let actual = actual_of(&nominal, 31);
    let data = touches(&actual, four_planes(1.0, false), 60, &NOISE, 32);
    calibrate_twice("UR5", &nominal, &data);
}

#[test]
fn panda_with_known_planes_calibrates_again_from_its_own_output() {
    let mut nominal = panda([0.05, 0.0, 0.1034]);
    nominal = nominal.with_free_only(&URDF_FREE).unwrap();
    nominal = nominal.with_free(&["base.*", "tool.*"], false).unwrap();
    let actual = actual_of(&nominal, 41);
    let data = touches(&actual, four_planes(1.0, false), 60, &NOISE, 42);
    calibrate_twice("Panda", &nominal, &data);
}
