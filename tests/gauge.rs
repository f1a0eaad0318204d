//! The gauge block (issue 18): two parallel faces a known distance apart, the length reference
//! that estimated planes lack. Theory: docs/theory.md, "Gauge block"; the length-reference
//! diagnosis: docs/observability.md, "Length reference".

#[path = "common/robots.rs"]
mod robots;

use nalgebra::Vector3;
use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::kinematics::tool_pose;
use planecal_core::measure::{DataSet, Estimate, GaugeBlock, Layout, Plane, PlaneEntry, Problem};
use planecal_core::model::Model;
use planecal_core::observe::{LossKind, ObservabilityReport, ObserveOptions, analyze};
use planecal_core::register::rigid_fit;
use planecal_core::simulate::stream_rng;
use rand::Rng;
use robots::*;

/// Separation of the simulated gauge (m): a 300 mm length bar, the size a 2 µm tolerance
/// is quoted for (a 50 mm block known to 2 µm would carry 4·10⁻⁵ of scale, 20 µm at the reach).
const SEPARATION: f64 = 0.3;
/// Tolerance of the separation (m): the actual bar differs from the nominal by a draw within ±.
const TOLERANCE: f64 = 2e-6;

/// The UR5 of the observability tests, every joint frame free.
fn ur5_model() -> Model {
    ur5([0.1, 0.0, 0.05]).with_free_only(&["shoulder_*", "elbow_*", "wrist_*"]).unwrap()
}

/// The first face of the gauge (normal out of the block, −x): the block spans x ∈ [−0.15, 0.15] m
/// of the UR5's base frame, beside the four planes of the other tests.
fn first_face() -> Plane {
    Plane::new(Vector3::new(-1.0, 0.05, 0.02), -0.15).unwrap()
}

fn report_of(model: &Model, data: &DataSet) -> ObservabilityReport {
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout).unwrap();
    analyze(&problem, &Estimate::initial(model, data), &ObserveOptions::default()).unwrap()
}

/// `per_plane` touches on each of the four estimated planes and on both faces of a gauge whose
/// actual separation is `actual_separation`; the data set carries the nominal [`SEPARATION`].
fn with_gauge(actual: &Model, per_plane: usize, actual_separation: f64, seed: u64) -> DataSet {
    let a = first_face();
    let mut planes = four_planes(1.0, true);
    planes.push(PlaneEntry { name: "bar.a".into(), plane: a, estimated: true });
    planes.push(PlaneEntry { name: "bar.b".into(), plane: a.opposite_face(actual_separation), estimated: true });
    let mut data = touches(actual, planes, per_plane, &NOISE, seed);
    data.add_gauge(GaugeBlock { name: "bar".into(), faces: [4, 5], separation: SEPARATION, tolerance: Some(TOLERANCE) })
        .unwrap();
    data
}

/// `data`'s touches over `planes` (no gauge: with every face known the block is two planes).
fn rebuilt(data: &DataSet, planes: Vec<PlaneEntry>) -> DataSet {
    let mut out = DataSet::new(data.n_joints(), planes);
    for i in 0..data.n_touches() {
        let (s, q) = data.touch(i);
        out.add_touch(s, q).unwrap();
    }
    out
}

/// RMS tool-point error of `fitted` against `actual` over `n` random configurations, after the
/// best rigid registration of the fitted points onto the actual ones when `register` (with
/// every plane estimated the base frame is a choice, not a result).
fn tool_error(actual: &Model, fitted: &Model, register: bool, n: usize, seed: u64) -> f64 {
    let mut rng = stream_rng(seed, &[4]);
    let qs: Vec<Vec<f64>> = (0..n).map(|_| draw_q(actual, &mut rng)).collect();
    let tip = |m: &Model, q: &[f64]| tool_pose(m, m.values(), q).unwrap().translation;
    let a: Vec<Vector3<f64>> = qs.iter().map(|q| tip(actual, q)).collect();
    let mut b: Vec<Vector3<f64>> = qs.iter().map(|q| tip(fitted, q)).collect();
    if register {
        let t = rigid_fit(&b, &a).unwrap();
        b.iter_mut().for_each(|p| *p = t.rotation * *p + t.translation);
    }
    (a.iter().zip(&b).map(|(x, y)| (x - y).norm_squared()).sum::<f64>() / n as f64).sqrt()
}

/// The rows of the second face go through the first face's chart: the analytic Jacobian of a
/// data set with an estimated gauge (every model parameter a column) matches central finite
/// differences of the residuals along [`Estimate::step`], and the step keeps the faces parallel
/// at the separation.
#[test]
fn gauge_rows_match_finite_differences() {
    let model = ur5_model();
    let actual = actual_of(&model, 3);
    let data = with_gauge(&actual, 4, SEPARATION, 4);
    let layout = Layout::new(&data, (0..model.n_params()).collect());
    // Four planes × 3 + one gauge × 3: the second face adds no columns.
    assert_eq!(layout.n_cols(), model.n_params() + 15);
    assert_eq!(layout.plane_columns[5], None);
    let problem = Problem::new(&model, &data, &layout).unwrap();
    let mut est = Estimate::initial(&model, &data);
    // Away from the touches' planes, so the chart's rows are not at a special point.
    let mut rng = stream_rng(5, &[]);
    let nudge: Vec<f64> = (0..layout.n_cols()).map(|_| rng.random_range(-1e-3..1e-3)).collect();
    est = est.step(&layout, &nudge);
    let (m, l) = (problem.n_rows(), problem.n_cols());
    let mut r = vec![0.0; m];
    let mut jac = vec![0.0; m * l];
    problem.linearize(&est, &mut r, &mut jac);
    let h = 1e-6;
    let (mut rp, mut rm) = (vec![0.0; m], vec![0.0; m]);
    let mut worst: f64 = 0.0;
    for c in 0..l {
        let mut e = vec![0.0; l];
        e[c] = h;
        problem.residuals(&est.step(&layout, &e), &mut rp);
        e[c] = -h;
        problem.residuals(&est.step(&layout, &e), &mut rm);
        for i in 0..m {
            let fd = (rp[i] - rm[i]) / (2.0 * h);
            worst = worst.max((fd - jac[i * l + c]).abs());
        }
    }
    assert!(worst < 1e-7, "analytic vs finite-difference Jacobian differ by {worst:e}");
    let (a, b) = (est.planes[4], est.planes[5]);
    assert!((a.normal() + b.normal()).norm() < 1e-15);
    assert!((a.offset() + b.offset() + SEPARATION).abs() < 1e-15);
}

/// The UR5 must-show: with four estimated planes the report names the lost scale; with a gauge
/// bar added (nominal separation, the actual one drawn within ±2 µm) the scale is identified
/// and the tool-point error after the best rigid registration is within 1.5× of the same
/// touches on the same planes known (registered too: like for like, the stricter comparison).
/// `seeds` random actual robots; returns the RMS errors (m) of the gauge and known cases.
fn ur5_gauge_against_known_planes(seeds: u64, per_plane: usize) -> (f64, f64) {
    let model = ur5_model();
    let (mut gauge_sq, mut known_sq, mut known_reg_sq) = (0.0, 0.0, 0.0);
    for seed in 0..seeds {
        let actual = actual_of(&model, 100 + seed);
        let separation = SEPARATION + stream_rng(seed, &[7]).random_range(-TOLERANCE..TOLERANCE);

        let data = with_gauge(&actual, per_plane, separation, 200 + seed);
        let cal = calibrate(&model, &data, &FitOptions::default()).unwrap();
        assert!(cal.is_calibration(), "seed {seed}: {:?}\n{}", cal.termination, cal.observability.summary());
        assert_eq!(cal.observability.lost.iter().filter(|l| l.kind == LossKind::Scale).count(), 0);
        gauge_sq += tool_error(&actual, cal.calibrated_model(), true, 200, seed).powi(2);

        // The same touches on the same six planes, every one known (its actual pose given).
        let mut known = data.clone();
        let mut planes = known.planes().to_vec();
        planes.iter_mut().for_each(|p| p.estimated = false);
        planes[5].plane = planes[4].plane.opposite_face(separation);
        known = rebuilt(&known, planes);
        let cal = calibrate(&model, &known, &FitOptions::default()).unwrap();
        assert!(cal.is_calibration(), "seed {seed}: {:?}", cal.termination);
        known_sq += tool_error(&actual, cal.calibrated_model(), false, 200, seed).powi(2);
        known_reg_sq += tool_error(&actual, cal.calibrated_model(), true, 200, seed).powi(2);
    }
    let rms = |sq: f64| (sq / seeds as f64).sqrt();
    let (gauge, known) = (rms(gauge_sq), rms(known_sq));
    eprintln!(
        "UR5, {} touches, {seeds} seeds: gauge bar + 4 estimated planes {:.2} µm RMS (registered), the same 6 planes known {:.2} µm RMS ({:.2} µm registered): ratio to registered {:.2}",
        per_plane * 6,
        gauge * 1e6,
        known * 1e6,
        rms(known_reg_sq) * 1e6,
        gauge / rms(known_reg_sq)
    );
    (gauge, rms(known_reg_sq))
}

#[test]
fn ur5_four_estimated_planes_lose_the_scale_and_a_gauge_restores_it() {
    let model = ur5_model();
    let actual = actual_of(&model, 1);
    let planes_only = touches(&actual, four_planes(1.0, true), 40, &NOISE, 2);
    let report = report_of(&model, &planes_only);
    assert_eq!(report.lost.iter().filter(|l| l.kind == LossKind::Scale).count(), 1, "{}", report.summary());
    let with = with_gauge(&actual, 40, SEPARATION, 2);
    let report_with = report_of(&model, &with);
    assert_eq!(report_with.lost.iter().filter(|l| l.kind == LossKind::Scale).count(), 0, "{}", report_with.summary());
    assert!(!report_with.has_unobservable(), "{}", report_with.summary());
    // The scale is a weak but finite singular value at noisy data (observe/scale.rs), so the rank
    // grows by the gauge's three unknowns and the scale leaves the lost list.
    assert_eq!(report_with.rank, report.rank + 3, "{}", report_with.summary());
    assert_eq!(report_with.lost.len() + 1, report.lost.len(), "{}", report_with.summary());
}

#[test]
fn ur5_gauge_error_is_within_1_5x_of_known_planes() {
    let (gauge, known) = ur5_gauge_against_known_planes(20, 40);
    assert!(gauge <= 1.5 * known, "gauge {gauge:e} m vs known planes {known:e} m");
}

/// The full-size figure of docs/theory.md ("Gauge block"): 100 seeds.
#[test]
#[ignore = "full-size figure (100 seeds), run in release: cargo test --release --test gauge -- --ignored"]
fn ur5_gauge_error_full_size() {
    let (gauge, known) = ur5_gauge_against_known_planes(100, 40);
    assert!(gauge <= 1.5 * known, "gauge {gauge:e} m vs known planes {known:e} m");
}
