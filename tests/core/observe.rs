//! Integration tests of planecal-core's observability analysis (`observe::analyze`) and of the
//! identification Jacobian it reads (`measure::Problem::linearize`).
//!
//! Every expectation comes from the theory in docs/theory.md (the study, the touch row, Theorem 1 on), not from the
//! code under test: which directions a set-up must lose, and of which kind, is derived by hand
//! for each case, and the numbers (singular values, condition number, indices) are recomputed
//! independently from the Jacobian with nalgebra or worked out in closed form.

use crate::common::setups;
use planecal_core::kinematics::tool_pose;
use setups::setup_planes;
use std::f64::consts::PI;
use std::sync::OnceLock;

use nalgebra::{DMatrix, Vector3};
use planecal_core::Error;
use planecal_core::ik::{self, IkOptions, IkTarget};
use planecal_core::measure::{DataSet, Estimate, Layout, Plane, PlaneEntry, Problem};
use planecal_core::model::{Model, PUMA_STUDY_PARAMETERS, PumaOptions, puma560, scara_rrp};
use planecal_core::observe::{
    LossKind, LostDirection, ObservabilityReport, ObserveOptions, Scaling, analyze, planes_meeting_point,
};
use planecal_core::simulate::{Sampling, perturb, place_touches, stream_rng};
use rand::Rng;

const DEG: f64 = PI / 180.0;
const SEED: u64 = 1999;

// ----------------------------------------------------------------------------------------------
// Helpers
// ----------------------------------------------------------------------------------------------

/// Joint readings of `n` touches per plane placed by IK of `model` (true joints, no noise).
fn place(model: &Model, planes: &[Plane], n: usize, sampling: &Sampling, seed: u64) -> Vec<Vec<Vec<f64>>> {
    planes
        .iter()
        .enumerate()
        .map(|(s, p)| {
            let mut rng = stream_rng(seed, &[s as u64]);
            place_touches(model, p, n, sampling, &mut rng).expect("the arm reaches the patch").joints
        })
        .collect()
}

/// A data set over `planes` (estimated where `estimated[s]`) with the given touches.
fn dataset(n_joints: usize, planes: &[Plane], estimated: &[bool], joints: &[Vec<Vec<f64>>]) -> DataSet {
    let entries = planes
        .iter()
        .enumerate()
        .map(|(s, p)| PlaneEntry { name: ["I", "II", "III", "IV", "V"][s].into(), plane: *p, estimated: estimated[s] })
        .collect();
    let mut data = DataSet::new(n_joints, entries);
    for (s, qs) in joints.iter().enumerate() {
        for q in qs {
            data.add_touch(s, q).unwrap();
        }
    }
    data
}

fn analyze_with(model: &Model, data: &DataSet, options: &ObserveOptions) -> ObservabilityReport {
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout).unwrap();
    analyze(&problem, &Estimate::initial(model, data), options).unwrap()
}

fn report_of(model: &Model, data: &DataSet) -> ObservabilityReport {
    analyze_with(model, data, &ObserveOptions::default())
}

/// The identification Jacobian (row-major → nalgebra) of `model`'s free parameters at its values.
fn jacobian(model: &Model, data: &DataSet) -> DMatrix<f64> {
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout).unwrap();
    let (m, l) = (problem.n_rows(), problem.n_cols());
    let mut r = vec![0.0; m];
    let mut rows = vec![0.0; m * l];
    problem.linearize(&Estimate::initial(model, data), &mut r, &mut rows);
    DMatrix::from_row_slice(m, l, &rows)
}

fn check<'a>(report: &'a ObservabilityReport, name: &str) -> &'a planecal_core::observe::Check {
    report
        .checks
        .iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no check `{name}` in\n{}", report.summary()))
}

fn lost_named<'a>(report: &'a ObservabilityReport, parameter: &str) -> &'a LostDirection {
    report
        .lost
        .iter()
        .find(|l| l.parameter == parameter)
        .unwrap_or_else(|| panic!("`{parameter}` not lost in\n{}", report.summary()))
}

fn count(report: &ObservabilityReport, kind: LossKind) -> usize {
    report.lost.iter().filter(|l| l.kind == kind).count()
}

fn combination_names(l: &LostDirection) -> Vec<&str> {
    let mut v: Vec<&str> = l.combination.iter().map(|c| c.0.as_str()).collect();
    v.sort_unstable();
    v
}

fn coefficient(l: &LostDirection, name: &str) -> f64 {
    l.combination.iter().find(|c| c.0 == name).unwrap_or_else(|| panic!("`{name}` not in {:?}", l.combination)).1
}

/// No NaN anywhere in a report (infinite condition numbers are legitimate).
fn assert_no_nan(report: &ObservabilityReport) {
    assert!(report.singular_values.iter().all(|s| s.is_finite() && *s >= 0.0), "{:?}", report.singular_values);
    assert!(!report.condition_number.is_nan() && !report.condition_number_all.is_nan());
    let i = &report.indices;
    for v in [i.o1, i.o2, i.o3, i.o4, i.o5] {
        assert!(v.is_finite(), "index {v} in {i:?}");
    }
    for l in &report.lost {
        assert!(l.combination.iter().all(|c| c.1.is_finite()), "{l:?}");
        assert!(!l.description.contains("NaN") && !l.description.contains("inf"), "{l:?}");
    }
    for c in &report.checks {
        assert!(!c.message.contains("NaN"), "{c:?}");
    }
}

/// PUMA 560 of the study on set-up I: true joints of 40 touches per plane placed on the
/// nominal arm with the default sampling (tool tilt ≤ 30°, 10 µm roughness). Placed once.
fn puma_setup_i() -> &'static (Model, DataSet) {
    static CELL: OnceLock<(Model, DataSet)> = OnceLock::new();
    CELL.get_or_init(|| {
        let nominal = puma560(PumaOptions::default()).unwrap();
        let planes = setup_planes("I");
        let joints = place(&nominal, &planes, 40, &Sampling::default(), SEED);
        let data = dataset(6, &planes, &[false; 3], &joints);
        (nominal, data)
    })
}

/// Set-up I placed on the nominal PUMA with zero roughness, so every nominal tool point lies
/// exactly on its plane (the scale direction, docs/theory.md#scale, is then exactly in the null space).
fn puma_setup_i_exact() -> &'static (Model, Vec<Vec<Vec<f64>>>) {
    static CELL: OnceLock<(Model, Vec<Vec<Vec<f64>>>)> = OnceLock::new();
    CELL.get_or_init(|| {
        let nominal = puma560(PumaOptions::default()).unwrap();
        let sampling = Sampling { roughness: 0.0, ..Sampling::default() };
        let mut planes = setup_planes("I");
        planes.push(fourth_plane());
        let joints = place(&nominal, &planes, 40, &sampling, SEED + 1);
        (nominal, joints)
    })
}

/// The study's verification plane (Rx 5°, Ry 10°, h 500 mm): it does not pass through the
/// point where the three calibration planes of set-up I meet.
fn fourth_plane() -> Plane {
    Plane::from_height_and_tilts(0.5, 5.0 * DEG, 10.0 * DEG)
}

fn complete_base(model: &Model) -> Model {
    model.with_free(&["base.*"], true).unwrap()
}

// ----------------------------------------------------------------------------------------------
// SCARA (docs/theory.md#one-plane-is-not-enough): one plane with its normal along x
// ----------------------------------------------------------------------------------------------

/// Joint readings of the SCARA at random points of a plane region, by IK (position only).
fn scara_touches(
    model: &Model,
    plane: &Plane,
    n: usize,
    point: impl Fn(f64, f64) -> Vector3<f64>,
    seed: u64,
) -> Vec<Vec<f64>> {
    let mut rng = stream_rng(seed, &[]);
    let values = model.values();
    let mut out = vec![];
    while out.len() < n {
        let p = point(rng.random_range(0.0..1.0), rng.random_range(0.0..1.0));
        assert!(plane.signed_distance(&p).abs() < 1e-12, "the target must lie on the plane");
        let target = IkTarget { point: p, axis: None };
        let sol =
            ik::solve(model, values, &target, &[0.3, 0.5, 0.1], &IkOptions::default(), &mut rng).expect("reachable");
        assert!(
            plane.signed_distance(&tool_pose(model, model.values(), &sol.joints).unwrap().translation).abs() < 1e-9
        );
        out.push(sol.joints);
    }
    out
}

#[test]
fn scara_plane_normal_along_x_loses_the_prismatic_offset_and_a_tilted_plane_recovers_it() {
    let model = scara_rrp().unwrap();
    // Plane x = 0.5 m: the prismatic joint moves the tool along z, parallel to the plane.
    let plane = Plane::new(Vector3::x(), -0.5).unwrap();
    let joints = scara_touches(&model, &plane, 30, |a, b| Vector3::new(0.5, -0.25 + 0.5 * a, 0.25 * b), 1);
    let data = dataset(3, &[plane], &[false], &[joints]);
    let report = report_of(&model, &data);
    assert_eq!(report.columns, ["link1.theta", "link2.theta", "link3.d"]);
    assert_eq!(report.rank, 2, "{}", report.summary());
    assert_eq!(report.lost.len(), 1, "{}", report.summary());
    let lost = lost_named(&report, "link3.d");
    assert_eq!(lost.kind, LossKind::Unobservable, "{}", report.summary());
    assert!(
        lost.description.contains("translation along") && lost.description.contains("parallel to every known plane"),
        "{}",
        lost.description
    );
    assert!(!report.full_rank() && report.has_unobservable());
    let mut ident = report.identifiable_names();
    ident.sort_unstable();
    assert_eq!(ident, ["link1.theta", "link2.theta"]);
    assert!(!check(&report, "normals_independent").passed);
    assert!(report.condition_number_all.is_infinite());

    // A plane whose normal has a z component sees the prismatic offset: full rank.
    let tilted = Plane::new(Vector3::new(1.0, 0.0, 1.0), -0.6).unwrap(); // through (0.5, 0, 0.1)
    let joints = scara_touches(
        &model,
        &tilted,
        30,
        |a, b| {
            let z = 0.05 + 0.2 * b;
            Vector3::new(0.6 - z, -0.15 + 0.3 * a, z)
        },
        2,
    );
    let data = dataset(3, &[tilted], &[false], &[joints]);
    let report = report_of(&model, &data);
    assert_eq!(report.rank, 3, "{}", report.summary());
    assert!(report.full_rank() && report.lost.is_empty(), "{}", report.summary());
    assert_eq!(report.identifiable.len(), 3);
    assert!(report.condition_number.is_finite());
    assert!((report.condition_number / report.condition_number_all - 1.0).abs() < 1e-9);
}

// ----------------------------------------------------------------------------------------------
// PUMA 560 of the study
// ----------------------------------------------------------------------------------------------

#[test]
fn puma_one_plane_is_rank_deficient_and_names_the_lost_motions() {
    let (nominal, full) = puma_setup_i();
    let on_first: Vec<usize> = (0..full.n_touches()).filter(|&i| full.touch(i).0 == 0).collect();
    assert_eq!(on_first.len(), 40);
    let data = full.subset(&on_first, &[]);
    let report = report_of(nominal, &data);
    assert_eq!(report.columns.len(), 24);
    assert!(report.rank < 23, "{}", report.summary());
    // Plane I passes through the origin of the reference frame, so scaling the robot about the
    // origin keeps every touch on it: that loss is found on top of the rank deficiency.
    assert_eq!(report.identifiable.len(), report.rank - 1, "{}", report.summary());
    assert_eq!(report.lost.len(), 24 - report.identifiable.len());
    assert!(
        report.lost.iter().any(|l| l.description.starts_with("uniform scale about (0.0, 0.0, 0.0) mm")),
        "{}",
        report.summary()
    );
    assert!(report.has_unobservable(), "{}", report.summary());
    // Plane I is z = 0: a turn about the vertical joint-1 axis and a horizontal shift of the arm
    // (link0.a moves it along y) are invisible to its normal.
    let unobservable: Vec<&LostDirection> = report.lost.iter().filter(|l| l.kind == LossKind::Unobservable).collect();
    assert!(
        unobservable.iter().any(
            |l| l.description.contains("rotation about the axis") && l.description.contains("about a plane normal")
        ),
        "{}",
        report.summary()
    );
    assert!(
        unobservable
            .iter()
            .any(|l| l.description.contains("translation along")
                && l.description.contains("parallel to every known plane")),
        "{}",
        report.summary()
    );
    assert!(report.lost.iter().all(|l| !l.description.is_empty() && !l.combination.is_empty()));
    let normals = check(&report, "normals_independent");
    assert!(!normals.passed && normals.message.contains("1 touched plane"), "{normals:?}");
    assert!(report.condition_number_all.is_infinite());
    assert_no_nan(&report);
}

#[test]
fn puma_setup_iv_parallel_planes_is_rank_deficient_and_fails_the_normals_check() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let planes = setup_planes("IV");
    let data = dataset(6, &planes, &[false; 3], &place(&nominal, &planes, 40, &Sampling::default(), SEED + 4));
    let report = report_of(&nominal, &data);
    assert!(report.rank < 23, "{}", report.summary());
    assert!(report.has_unobservable());
    let normals = check(&report, "normals_independent");
    assert!(!normals.passed, "{normals:?}");
    assert!(normals.message.contains("linearly dependent"), "{normals:?}");
    assert!(!check(&report, "planes_meet").passed);
    // Horizontal planes cannot see a horizontal shift nor a turn about the vertical.
    assert!(
        report.lost.iter().any(|l| l.kind == LossKind::Unobservable && l.description.contains("translation along")),
        "{}",
        report.summary()
    );
    assert!(
        report
            .lost
            .iter()
            .any(|l| l.kind == LossKind::Unobservable && l.description.contains("rotation about the axis")),
        "{}",
        report.summary()
    );
    assert_no_nan(&report);
}

#[test]
fn puma_setups_i_to_iii_identify_23_of_24_with_the_joint1_offsets_redundant() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut seen = vec![];
    for setup in ["I", "II", "III"] {
        let data = if setup == "I" {
            puma_setup_i().1.clone()
        } else {
            let planes = setup_planes(setup);
            dataset(6, &planes, &[false; 3], &place(&nominal, &planes, 40, &Sampling::default(), SEED))
        };
        let report = report_of(&nominal, &data);
        assert_eq!(report.scaling, Scaling::Si);
        let mut cols: Vec<&str> = report.columns.iter().map(String::as_str).collect();
        cols.sort_unstable();
        let mut study = PUMA_STUDY_PARAMETERS.to_vec();
        study.sort_unstable();
        assert_eq!(cols, study, "the columns are the study's 24 parameters");
        assert_eq!(report.rows, 120);
        assert_eq!(report.rank, 23, "set-up {setup}\n{}", report.summary());
        assert_eq!(report.identifiable.len(), 23);
        assert_eq!(report.lost.len(), 1, "set-up {setup}\n{}", report.summary());
        let lost = &report.lost[0];
        assert_eq!(lost.kind, LossKind::Redundant);
        assert!(["link0.theta", "link1.theta"].contains(&lost.parameter.as_str()));
        assert_eq!(combination_names(lost), ["link0.theta", "link1.theta"]);
        assert!(lost.description.contains("turn about the same axis"), "{}", lost.description);
        // θ0 + θ1 is what matters: the lost combination changes them by opposite amounts.
        let ratio = coefficient(lost, "link0.theta") / coefficient(lost, "link1.theta");
        assert!((ratio + 1.0).abs() < 1e-9, "ratio {ratio}");
        assert!(!report.has_unobservable());
        assert!(check(&report, "normals_independent").passed);
        assert!(check(&report, "planes_meet").passed);
        assert!(check(&report, "enough_measurements").passed);

        // Independent recomputation of the singular values and of the condition number of the
        // identifiable columns, in SI units.
        let j = jacobian(&nominal, &data);
        let mut sv: Vec<f64> = j.clone().singular_values().iter().copied().collect();
        sv.sort_by(|a, b| b.total_cmp(a));
        assert_eq!(report.singular_values.len(), 24);
        for (a, b) in report.singular_values.iter().zip(&sv) {
            assert!((a - b).abs() <= 1e-9 * sv[0], "singular values {:?} vs {sv:?}", report.singular_values);
        }
        assert!(sv[23] < 1e-12 * sv[0] && sv[22] > 1e-6 * sv[0]);
        let sub = DMatrix::from_fn(j.nrows(), 23, |r, c| j[(r, report.identifiable[c])]);
        let sub_sv = sub.singular_values();
        let cond = sub_sv.max() / sub_sv.min();
        assert!((report.condition_number - cond).abs() <= 1e-8 * cond, "{} vs {cond}", report.condition_number);
        assert!(
            report.condition_number.is_finite() && report.condition_number > 50.0 && report.condition_number < 5000.0,
            "set-up {setup}: {}",
            report.condition_number
        );
        assert!(report.condition_number_all.is_infinite());
        println!("set-up {setup}: rank {} of 24, SI condition number {:.1}", report.rank, report.condition_number);
        seen.push(report.condition_number);
    }
    // Very small tilts (III) make the normals nearly dependent: worse conditioned than I and II.
    assert!(seen[2] > seen[0] && seen[2] > seen[1], "{seen:?}");
}

#[test]
fn tool_point_on_the_joint6_axis_makes_two_wrist_parameters_redundant() {
    let model = puma560(PumaOptions { tool_a: 0.0, ..PumaOptions::default() }).unwrap();
    let planes = setup_planes("I");
    let data = dataset(6, &planes, &[false; 3], &place(&model, &planes, 40, &Sampling::default(), SEED + 6));
    let report = report_of(&model, &data);
    assert_eq!(report.rank, 21, "{}", report.summary());
    assert_eq!(report.identifiable.len(), 21);
    assert_eq!(report.lost.len(), 3, "{}", report.summary());
    assert!(report.lost.iter().all(|l| l.kind == LossKind::Redundant), "{}", report.summary());
    let pairs: Vec<Vec<&str>> = report.lost.iter().map(combination_names).collect();
    for expected in [["link0.theta", "link1.theta"], ["link5.a", "link5.theta"], ["link5.alpha", "link5.d"]] {
        assert!(pairs.iter().any(|p| p == &expected), "{expected:?} not among {pairs:?}\n{}", report.summary());
    }
    // docs/theory.md#the-reference-study: ∂r/∂θ5 = d6·∂r/∂a5 and ∂r/∂α5 = −d6·∂r/∂d5 with d6 = 0.1 m, so the lost
    // combinations are δa5 = −d6·δθ5 and δd5 = d6·δα5.
    let d6 = 0.100;
    let wrist_a = report.lost.iter().find(|l| combination_names(l) == ["link5.a", "link5.theta"]).unwrap();
    let ratio = coefficient(wrist_a, "link5.a") / coefficient(wrist_a, "link5.theta");
    assert!((ratio + d6).abs() < 1e-8, "δa5/δθ5 = {ratio}");
    let wrist_d = report.lost.iter().find(|l| combination_names(l) == ["link5.alpha", "link5.d"]).unwrap();
    let ratio = coefficient(wrist_d, "link5.d") / coefficient(wrist_d, "link5.alpha");
    assert!((ratio - d6).abs() < 1e-8, "δd5/δα5 = {ratio}");
    // Off the axis (the default a6 = 50 mm) the same touches' arm identifies 23.
    assert_eq!(puma_setup_i().0.value("link6.a").unwrap(), 0.050);
}

#[test]
fn complete_base_three_planes_lose_scale_about_their_meeting_point_and_four_planes_do_not() {
    let (nominal, joints) = puma_setup_i_exact();
    let model = complete_base(nominal);
    let three = setup_planes("I");
    let data = dataset(6, &three, &[false; 3], &joints[..3]);
    let report = report_of(&model, &data);
    assert_eq!(report.columns.len(), 30);
    assert_eq!(report.rank, 25, "{}", report.summary());
    assert_eq!(count(&report, LossKind::Scale), 1, "{}", report.summary());
    assert_eq!(count(&report, LossKind::Unobservable), 0, "{}", report.summary());
    assert_eq!(count(&report, LossKind::Redundant), 4, "{}", report.summary());
    assert_eq!(count(&report, LossKind::Gauge), 0);
    let scale = report.lost.iter().find(|l| l.kind == LossKind::Scale).unwrap();
    assert!(scale.description.contains("uniform scale about"), "{}", scale.description);
    assert!(scale.description.contains("the point where the planes meet"), "{}", scale.description);
    // The redundancies are those of the base with row 0 (and θ0/θ1): only such names dropped.
    for l in report.lost.iter().filter(|l| l.kind == LossKind::Redundant) {
        assert!(l.combination.len() == 2, "{l:?}");
        assert!(
            l.combination.iter().all(|c| c.0.starts_with("base.") || c.0.starts_with("link0.") || c.0 == "link1.theta"),
            "{l:?}"
        );
    }

    // Independent construction of the scale field: every length × (1 + ε) and the base moved
    // to p* + (1 + ε)(0 − p*). It must be (numerically) in the null space of the Jacobian, and
    // the reported combination must be parallel to it.
    let layout = Layout::new(&data, model.free_indices());
    let problem = Problem::new(&model, &data, &layout).unwrap();
    let meet = planes_meeting_point(&problem, &Estimate::initial(&model, &data)).expect("independent normals");
    let cols = &report.columns;
    // link0.d (dropped as redundant with base.z) hands its share of the scale to base.z in the
    // reported combination; link0.a = 0 has no share.
    let d0 = model.value("link0.d").unwrap();
    let dir: Vec<f64> = cols
        .iter()
        .map(|name| match name.as_str() {
            "base.x" => -meet.x,
            "base.y" => -meet.y,
            "base.z" => -meet.z,
            "link0.d" if scale.combination.iter().all(|c| c.0 != "link0.d") => 0.0,
            n => {
                let i = model.param_index(n).unwrap();
                if model.parameters()[i].kind == planecal_core::ParamKind::Length {
                    model.parameters()[i].value
                } else {
                    0.0
                }
            }
        })
        .collect();
    let mut full_dir = dir.clone();
    if let Some(i) = cols.iter().position(|n| n == "link0.d") {
        full_dir[i] = d0;
    }
    let j = jacobian(&model, &data);
    let dv = nalgebra::DVector::from_vec(full_dir);
    let seen = (&j * &dv).norm() / (j.norm() * dv.norm());
    assert!(seen < 1e-12, "scale about p* is seen: {seen:e}");
    let reference = "link2.a";
    for (name, c) in &scale.combination {
        let at = |n: &str| dir[cols.iter().position(|x| x == n).unwrap()];
        let expected = if name == "base.z" { at("base.z") + d0 } else { at(name) } / at(reference);
        let got = c / coefficient(scale, reference);
        assert!((got - expected).abs() <= 1e-6 * expected.abs().max(1.0), "{name}: {got} vs {expected}");
    }

    // A fourth plane not through p* fixes the scale: only the four redundancies remain.
    let mut four = three.clone();
    four.push(fourth_plane());
    assert!(fourth_plane().signed_distance(&meet).abs() > 0.1, "the fourth plane must miss p*");
    let data4 = dataset(6, &four, &[false; 4], joints);
    let report4 = report_of(&model, &data4);
    assert_eq!(report4.rank, 26, "{}", report4.summary());
    assert_eq!(report4.lost.len(), 4);
    assert!(report4.lost.iter().all(|l| l.kind == LossKind::Redundant), "{}", report4.summary());
    assert!(!report4.has_unobservable());
    let j4 = jacobian(&model, &data4);
    assert!((&j4 * &dv).norm() / (j4.norm() * dv.norm()) > 1e-4, "the fourth plane must see the scale");
}

#[test]
fn unknown_planes_lose_the_gauge_and_the_scale() {
    let (nominal, joints) = puma_setup_i_exact();
    let model = complete_base(nominal);
    let planes = setup_planes("I");

    // Nothing known: the six rigid motions of base + planes are a gauge, scale is unobservable
    // (docs/theory.md#estimated-planes), and the base/row-0 redundancies stay redundant.
    let data = dataset(6, &planes, &[true; 3], &joints[..3]);
    let report = report_of(&model, &data);
    assert_eq!(report.columns.len(), 30 + 9);
    assert_eq!(report.rank, 39 - 11, "{}", report.summary());
    assert_eq!(count(&report, LossKind::Gauge), 6, "{}", report.summary());
    assert_eq!(count(&report, LossKind::Redundant), 4, "{}", report.summary());
    assert_eq!(count(&report, LossKind::Scale), 1, "{}", report.summary());
    let gauge: Vec<&LostDirection> = report.lost.iter().filter(|l| l.kind == LossKind::Gauge).collect();
    assert!(
        gauge.iter().all(|l| l.description.contains("of the base together with the estimated planes")),
        "{}",
        report.summary()
    );
    assert_eq!(gauge.iter().filter(|l| l.description.starts_with("translation")).count(), 3, "{}", report.summary());
    assert_eq!(gauge.iter().filter(|l| l.description.starts_with("rotation")).count(), 3, "{}", report.summary());
    assert!(gauge.iter().all(|l| {
        l.combination.iter().any(|c| c.0.starts_with("II.") || c.0.starts_with("III.") || c.0.starts_with("I."))
    }));
    let scale = report.lost.iter().find(|l| l.kind == LossKind::Scale).unwrap();
    assert!(scale.description.starts_with("uniform scale"), "{}", scale.description);
    assert!(report.checks.iter().filter(|c| c.name == "touches_not_collinear").all(|c| c.passed));
    assert_eq!(report.checks.iter().filter(|c| c.name == "touches_not_collinear").count(), 3);
    assert_no_nan(&report);

    // Independent check that a rigid shift of base + planes is invisible: base.x += ε and each
    // plane offset d −= nₓ·ε (chart columns `<plane>.d`).
    let j = jacobian(&model, &data);
    let mut shift = nalgebra::DVector::zeros(39);
    shift[report.columns.iter().position(|c| c == "base.x").unwrap()] = 1.0;
    for (s, name) in ["I", "II", "III"].iter().enumerate() {
        shift[report.columns.iter().position(|c| *c == format!("{name}.d")).unwrap()] = -planes[s].normal().x;
    }
    assert!((&j * &shift).norm() < 1e-12 * j.norm());

    // Plane I known: it pins z, and the tilts about x and y; what stays a gauge are the two
    // shifts along plane I and the turn about its normal.
    let data = dataset(6, &planes, &[false, true, true], &joints[..3]);
    let known = report_of(&model, &data);
    assert_eq!(known.columns.len(), 36);
    assert_eq!(count(&known, LossKind::Gauge), 3, "{}", known.summary());
    assert!(count(&known, LossKind::Gauge) < count(&report, LossKind::Gauge));
    assert_eq!(count(&known, LossKind::Redundant), 4, "{}", known.summary());
    assert_eq!(count(&known, LossKind::Scale), 1, "{}", known.summary());
    let gauge: Vec<&LostDirection> = known.lost.iter().filter(|l| l.kind == LossKind::Gauge).collect();
    assert_eq!(
        gauge
            .iter()
            .filter(
                |l| l.description.starts_with("translation") && l.description.contains("parallel to every known plane")
            )
            .count(),
        2,
        "{}",
        known.summary()
    );
    assert_eq!(
        gauge
            .iter()
            .filter(|l| l.description.starts_with("rotation") && l.description.contains("about a plane normal"))
            .count(),
        1,
        "{}",
        known.summary()
    );
    assert!(gauge.iter().all(|l| l.description.contains("keeping the known plane(s) in place")));
    let scale = known.lost.iter().find(|l| l.kind == LossKind::Scale).unwrap();
    assert!(scale.description.starts_with("uniform scale"), "{}", scale.description);
    assert_no_nan(&known);
}

// ----------------------------------------------------------------------------------------------
// The Jacobian the analysis reads
// ----------------------------------------------------------------------------------------------

#[test]
fn linearize_matches_central_differences_of_the_residuals_for_every_column() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let model = nominal.with_free(&["*"], true).unwrap();
    let all: Vec<usize> = (0..model.n_params()).collect();
    let mut rng = stream_rng(SEED, &[77]);
    // Away from the nominal values so no column is special by accident.
    let model = perturb(&model, &all, 0.01, 2.0 * DEG, &mut rng).unwrap();
    let planes = [
        setup_planes("I")[1],                                     // known
        Plane::new(Vector3::new(0.1, -0.2, 1.0), -0.35).unwrap(), // estimated, normal near z
        Plane::new(Vector3::new(1.0, 0.3, -0.2), -0.4).unwrap(),  // estimated, normal near x
    ];
    let entries: Vec<PlaneEntry> = planes
        .iter()
        .enumerate()
        .map(|(s, p)| PlaneEntry { name: format!("P{s}"), plane: *p, estimated: s > 0 })
        .collect();
    let mut data = DataSet::new(6, entries);
    for i in 0..24 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
        data.add_touch(i % 3, &q).unwrap();
    }
    for _ in 0..5 {
        let q: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
        let target = tool_pose(&model, model.values(), &q).unwrap().translation + Vector3::new(0.001, -0.002, 0.003);
        data.add_point(&q, target).unwrap();
    }
    let layout = Layout::new(&data, model.free_indices());
    let problem = Problem::new(&model, &data, &layout).unwrap();
    let est = Estimate::initial(&model, &data);
    let (m, l) = (problem.n_rows(), problem.n_cols());
    assert_eq!(m, 24 + 15);
    assert_eq!(l, model.n_params() + 6);
    let mut r = vec![0.0; m];
    let mut rows = vec![0.0; m * l];
    problem.linearize(&est, &mut r, &mut rows);
    let mut r_check = vec![0.0; m];
    problem.residuals(&est, &mut r_check);
    assert!(
        r.iter().zip(&r_check).all(|(a, b)| (a - b).abs() < 1e-14),
        "linearize and residuals disagree on the residuals"
    );

    let h = 1e-6;
    let (mut plus, mut minus) = (vec![0.0; m], vec![0.0; m]);
    let names = layout.column_names(&model, &data);
    let mut nonzero = 0;
    for c in 0..l {
        let mut delta = vec![0.0; l];
        delta[c] = h;
        problem.residuals(&est.step(&layout, &delta), &mut plus);
        delta[c] = -h;
        problem.residuals(&est.step(&layout, &delta), &mut minus);
        let fd: Vec<f64> = plus.iter().zip(&minus).map(|(a, b)| (a - b) / (2.0 * h)).collect();
        let analytic: Vec<f64> = (0..m).map(|i| rows[i * l + c]).collect();
        let scale = analytic.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let err = analytic.iter().zip(&fd).fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
        assert!(err <= 1e-6 * scale + 1e-9, "column {} ({}): max error {err:e}, column size {scale:e}", c, names[c]);
        if scale > 1e-3 {
            nonzero += 1;
        }
    }
    // Everything but the tool rotation (which cannot move the tool point) is exercised.
    assert!(nonzero >= l - 3, "{nonzero} of {l} columns are non-zero");
}

// ----------------------------------------------------------------------------------------------
// Indices at report level, on a Jacobian with hand-known singular values
// ----------------------------------------------------------------------------------------------

/// Only the base translation free: each touch row is nᵀ (the unit normal), so touches on planes
/// with normals x, y, z in numbers 16, 4, 1 give JᵀJ = diag(16, 4, 1): σ = 4, 2, 1 with 21 rows.
fn axis_aligned_problem(planes_used: usize) -> (Model, DataSet) {
    let mut model = scara_rrp().unwrap();
    model = model.with_free_only(&["base.x", "base.y", "base.z"]).unwrap();
    let planes = [
        Plane::new(Vector3::x(), -0.5).unwrap(),
        Plane::new(Vector3::y(), 0.2).unwrap(),
        Plane::new(Vector3::z(), -0.1).unwrap(),
    ];
    let entries = planes
        .iter()
        .enumerate()
        .map(|(s, p)| PlaneEntry { name: format!("P{s}"), plane: *p, estimated: false })
        .collect();
    let mut data = DataSet::new(3, entries);
    let mut rng = stream_rng(SEED, &[5]);
    for (s, n) in [16, 4, 1].into_iter().enumerate().take(planes_used) {
        for _ in 0..n {
            let q = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(0.0..0.3)];
            data.add_touch(s, &q).unwrap();
        }
    }
    (model, data)
}

#[test]
fn indices_of_a_report_with_known_singular_values() {
    let (model, data) = axis_aligned_problem(3);
    let report = report_of(&model, &data);
    assert_eq!(report.rows, 21);
    assert_eq!(report.rank, 3);
    for (got, want) in report.singular_values.iter().zip([4.0, 2.0, 1.0]) {
        assert!((got - want).abs() < 1e-12, "{:?}", report.singular_values);
    }
    assert!((report.condition_number - 4.0).abs() < 1e-12);
    assert!((report.condition_number_all - 4.0).abs() < 1e-12);
    // O1 = (4·2·1)^(1/3)/√21 = 2/√21; O2 = 1/4; O3 = 1; O4 = 1²/4; O5 = 1/(1/4 + 1/2 + 1) = 4/7.
    let i = report.indices;
    assert!((i.o1 - 2.0 / 21f64.sqrt()).abs() < 1e-12, "{i:?}");
    assert!((i.o2 - 0.25).abs() < 1e-12, "{i:?}");
    assert!((i.o3 - 1.0).abs() < 1e-12, "{i:?}");
    assert!((i.o4 - 0.25).abs() < 1e-12, "{i:?}");
    assert!((i.o5 - 4.0 / 7.0).abs() < 1e-12, "{i:?}");
    assert!(report.lost.is_empty());

    // Unit column norms: the columns are orthogonal, so every singular value becomes 1.
    let unit =
        analyze_with(&model, &data, &ObserveOptions { scaling: Scaling::UnitColumns, ..ObserveOptions::default() });
    assert_eq!(unit.scaling, Scaling::UnitColumns);
    assert!(unit.singular_values.iter().all(|s| (s - 1.0).abs() < 1e-12), "{:?}", unit.singular_values);
    let i = unit.indices;
    assert!((i.o1 - 1.0 / 21f64.sqrt()).abs() < 1e-12 && (i.o2 - 1.0).abs() < 1e-12 && (i.o3 - 1.0).abs() < 1e-12);
    assert!((i.o4 - 1.0).abs() < 1e-12 && (i.o5 - 1.0 / 3.0).abs() < 1e-12, "{i:?}");

    // Without the z plane base.z is invisible: σ = 4, 2 and a named translation along z.
    let (model, data) = axis_aligned_problem(2);
    let report = report_of(&model, &data);
    assert_eq!(report.rank, 2);
    assert!((report.singular_values[0] - 4.0).abs() < 1e-12 && (report.singular_values[1] - 2.0).abs() < 1e-12);
    assert!(report.singular_values[2].abs() < 1e-12);
    assert!((report.condition_number - 2.0).abs() < 1e-12);
    let i = report.indices;
    assert!((i.o1 - (8f64).sqrt() / 20f64.sqrt()).abs() < 1e-12, "{i:?}");
    assert!((i.o5 - 1.0 / (0.25 + 0.5)).abs() < 1e-12, "{i:?}");
    let lost = lost_named(&report, "base.z");
    assert_eq!(lost.kind, LossKind::Unobservable);
    assert!(
        lost.description.starts_with("translation along (") && lost.description.contains("1.000)"),
        "{}",
        lost.description
    );
}

// ----------------------------------------------------------------------------------------------
// Bad input
// ----------------------------------------------------------------------------------------------

#[test]
fn bad_planes_and_touches_are_rejected() {
    assert!(matches!(Plane::new(Vector3::zeros(), 0.0), Err(Error::Plane { .. })));
    assert!(matches!(Plane::new(Vector3::new(1e-14, 0.0, 0.0), 0.0), Err(Error::Plane { .. })));
    assert!(matches!(Plane::new(Vector3::new(f64::NAN, 0.0, 1.0), 0.0), Err(Error::Plane { .. })));
    assert!(matches!(Plane::new(Vector3::new(0.0, f64::INFINITY, 1.0), 0.0), Err(Error::Plane { .. })));
    assert!(matches!(Plane::new(Vector3::z(), f64::NAN), Err(Error::Plane { .. })));
    let ok = Plane::new(Vector3::new(0.0, 0.0, 2.0), -1.0).unwrap();
    assert!((ok.normal() - Vector3::z()).norm() < 1e-15 && (ok.offset() + 0.5).abs() < 1e-15);

    let planes = setup_planes("I");
    let mut data = dataset(6, &planes, &[false; 3], &[]);
    let q = [0.1; 6];
    match data.add_touch(3, &q) {
        Err(Error::Data(msg)) => assert!(msg.contains("plane 3"), "{msg}"),
        other => panic!("a touch of a missing plane must fail, got {other:?}"),
    }
    assert!(matches!(data.add_touch(0, &[0.1; 5]), Err(Error::JointCount { .. })));
    assert!(matches!(data.add_touch(0, &[0.1, 0.2, f64::NAN, 0.0, 0.0, 0.0]), Err(Error::NonFinite { .. })));
    assert_eq!(data.n_touches(), 0, "rejected touches must not be stored");
    data.add_touch(2, &q).unwrap();
    assert_eq!(data.n_touches(), 1);
}

#[test]
fn fewer_touches_than_parameters_gives_an_honest_report() {
    let (nominal, full) = puma_setup_i();
    // 10 touches, spread over the three planes, for 24 unknowns.
    let picks: Vec<usize> = (0..10).map(|k| k * 12).collect();
    let data = full.subset(&picks, &[]);
    assert_eq!(data.n_touches(), 10);
    let report = report_of(nominal, &data);
    let enough = check(&report, "enough_measurements");
    assert!(!enough.passed, "{enough:?}");
    assert!(enough.message.contains("10 residual rows for 24 unknowns"), "{}", enough.message);
    assert!(report.rank <= 10, "{}", report.summary());
    assert_eq!(report.identifiable.len(), report.rank);
    assert_eq!(report.lost.len(), 24 - report.rank);
    assert!(report.condition_number_all.is_infinite());
    assert!(report.condition_number.is_finite());
    assert_no_nan(&report);
    let _ = report.summary();
}

// ----------------------------------------------------------------------------------------------
// Preference order
// ----------------------------------------------------------------------------------------------

#[test]
fn preferred_unknowns_are_kept_first() {
    let (nominal, data) = puma_setup_i();
    let default = report_of(nominal, data);
    assert_eq!(default.lost.len(), 1);
    assert_eq!(default.lost[0].parameter, "link1.theta", "{}", default.summary());
    assert!(default.identifiable_names().contains(&"link0.theta"));

    let options = ObserveOptions { prefer: vec!["link1.theta".into()], ..ObserveOptions::default() };
    let preferred = analyze_with(nominal, data, &options);
    assert!(preferred.identifiable_names().contains(&"link1.theta"), "{}", preferred.summary());
    assert!(!preferred.identifiable_names().contains(&"link0.theta"));
    assert_eq!(preferred.identifiable_names()[0], "link1.theta", "a preferred unknown is taken first");
    assert_eq!(preferred.lost.len(), 1);
    assert_eq!(preferred.lost[0].parameter, "link0.theta");
    assert_eq!(preferred.lost[0].kind, LossKind::Redundant);
    assert_eq!(preferred.rank, default.rank);
    assert!((preferred.condition_number / default.condition_number - 1.0).abs() < 0.5);

    // A preference naming no unknown is an error, not silently ignored.
    let bad = ObserveOptions { prefer: vec!["link9.theta".into()], ..ObserveOptions::default() };
    let layout = Layout::new(data, nominal.free_indices());
    let problem = Problem::new(nominal, data, &layout).unwrap();
    assert!(matches!(analyze(&problem, &Estimate::initial(nominal, data), &bad), Err(Error::UnknownParameter(_))));
}

/// With real (perturbed, noisy) data the scale direction is no longer an exact null vector —
/// its image is the residual itself — yet it must still be reported lost, and `calibrate` must
/// not call the result a calibration; a fourth plane with no common point fixes it.
#[test]
fn complete_base_scale_is_found_on_noisy_data_from_a_perturbed_robot() {
    use planecal_core::identify::{FitOptions, Termination, calibrate};
    use planecal_core::simulate::{JointNoise, NoiseShape, perturb};
    let (nominal, _) = puma_setup_i();
    let model = complete_base(nominal);
    let mut rng = stream_rng(77, &[]);
    let actual = perturb(nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let mut planes = setup_planes("I");
    planes.push(fourth_plane());
    let joints = place(&actual, &planes, 30, &Sampling::default(), 78);
    let noise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };
    let noisy: Vec<Vec<Vec<f64>>> =
        joints.iter().map(|p| p.iter().map(|q| noise.apply(q, &mut rng)).collect()).collect();

    let three = dataset(6, &planes[..3], &[false; 3], &noisy[..3]);
    let report = report_of(&model, &three);
    let scale: Vec<&LostDirection> =
        report.lost.iter().filter(|l| l.description.starts_with("uniform scale")).collect();
    assert_eq!(scale.len(), 1, "{}", report.summary());
    assert_eq!(scale[0].kind, LossKind::Scale);
    assert!(scale[0].description.contains("the point where the planes meet"), "{}", scale[0].description);
    let cal = calibrate(&model, &three, &FitOptions::default()).unwrap();
    assert!(matches!(cal.termination, Termination::RankDeficient(_)), "{:?}", cal.termination);

    let four = dataset(6, &planes, &[false; 4], &noisy);
    let report = report_of(&model, &four);
    assert!(!report.lost.iter().any(|l| l.description.contains("scale")), "{}", report.summary());
    let cal = calibrate(&model, &four, &FitOptions::default()).unwrap();
    assert!(cal.is_calibration(), "{:?}", cal.termination);
}
