//! The gauge block (issue 18): two parallel faces a known distance apart, the length reference
//! that estimated planes lack. Theory: docs/theory.md, "Gauge block"; the length-reference
//! diagnosis: docs/observability.md, "Length reference".

use crate::common::robots;

use nalgebra::Vector3;
use planecal_core::Error;
use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::io::{assemble, planes_from_toml_str, touch_log_from_str};
use planecal_core::kinematics::tool_pose;
use planecal_core::measure::{DataSet, Estimate, GaugeBlock, Layout, Plane, PlaneEntry, Problem};
use planecal_core::model::Model;
use planecal_core::observe::{FixKind, LossKind, ObservabilityReport, ObserveOptions, analyze};
use planecal_core::plan::predict_fixes;
use planecal_core::plan::{PlanOptions, TaskRegion};
use planecal_core::register::rigid_fit;
use planecal_core::simulate::stream_rng;
use proptest::prelude::*;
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
    data.add_gauge(GaugeBlock {
        name: "bar".into(),
        faces: [4, 5],
        separation: SEPARATION,
        tolerance: Some(TOLERANCE),
    })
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

// ---------------------------------------------------------------------------------------------
// The planes file.

/// A planes file (mm) with the bar of these tests, its first face given or not.
fn bar_file(pose: &str) -> String {
    format!(
        "units = {{ length = \"mm\" }}\n\n[[plane]]\nname = \"floor\"\nestimated = true\n\n[[gauge]]\nname = \"bar\"\nseparation = 300\ntolerance = 0.002\n{pose}"
    )
}

/// The file, line and key of an input error.
fn where_of(e: Error) -> (String, usize, String, String) {
    match e {
        Error::Input { path, line, field, message } => (path.display().to_string(), line, field, message),
        other => panic!("not an input error: {other}"),
    }
}

#[test]
fn planes_file_reads_a_gauge_block() {
    let f = planes_from_toml_str(&bar_file("normal = [-1, 0.05, 0.02]\noffset = -150\n"), "p.toml").unwrap();
    let names: Vec<&str> = f.planes.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["floor", "bar.a", "bar.b"]);
    let g = &f.gauges[0];
    assert_eq!((g.name.as_str(), g.faces, g.line), ("bar", [1, 2], 7));
    assert!((g.separation - 0.3).abs() < 1e-15 && (g.tolerance.unwrap() - 2e-6).abs() < 1e-18);
    let (a, b) = (f.planes[1].plane.unwrap(), f.planes[2].plane.unwrap());
    assert!((a.normal() - first_face().normal()).norm() < 1e-15 && (a.offset() - first_face().offset()).abs() < 1e-15);
    assert!((b.normal() + a.normal()).norm() < 1e-15 && (a.offset() + b.offset() + 0.3).abs() < 1e-15);
    assert!(f.planes[1].estimated && f.planes[2].estimated, "a gauge is estimated by default");
    let named = planes_from_toml_str(
        "units = { length = \"m\" }\n[[gauge]]\nname = \"g\"\nfaces = [\"top\", \"bottom\"]\nseparation = 0.05\n",
        "q.toml",
    )
    .unwrap();
    assert_eq!(named.planes.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(), ["top", "bottom"]);
    assert_eq!(named.gauges[0].tolerance, None);
}

/// Each bad gauge input is an error naming the file, the line of the offending key and the key.
#[test]
fn planes_file_gauge_errors_name_file_line_and_key() {
    let head = "units = { length = \"mm\" }\n[[plane]]\nname = \"top\"\nestimated = true\n[[gauge]]\nname = \"g\"\n";
    let bad = [
        ("separation = 0\n", 7, "gauge[g].separation"),
        ("separation = -5\n", 7, "gauge[g].separation"),
        ("separation = nan\n", 7, "gauge[g].separation"),
        ("separation = inf\n", 7, "gauge[g].separation"),
        ("separation = 5\ntolerance = -1\n", 8, "gauge[g].tolerance"),
        ("separation = 5\nfaces = [\"x\", \"x\"]\n", 8, "gauge[g].faces"),
        ("separation = 5\nfaces = [\"top\", \"x\"]\n", 8, "gauge[g].faces"),
        ("separation = 5\nestimated = false\n", 5, "gauge[g].normal"),
        ("separation = 5\nnormal = [0, 0, 0]\noffset = 1\n", 5, "gauge[g].normal"),
        ("separation = 5\nthickness = 5\n", 8, "thickness"),
        ("separation = 5\n[[gauge]]\nname = \"g\"\nseparation = 6\n", 9, "gauge[g].name"),
        (
            "separation = 5\nfaces = [\"p\", \"q\"]\n[[gauge]]\nname = \"h\"\nseparation = 6\nfaces = [\"q\", \"r\"]\n",
            12,
            "gauge[h].faces",
        ),
    ];
    for (tail, line, key) in bad {
        let text = format!("{head}{tail}");
        let (path, l, field, msg) = where_of(planes_from_toml_str(&text, "bad.toml").unwrap_err());
        assert_eq!((path.as_str(), l, field.as_str()), ("bad.toml", line, key), "{text}: {msg}");
    }
    // A missing separation is the TOML reader's error, at the gauge's table.
    let (_, l, _, msg) =
        where_of(planes_from_toml_str(&format!("{head}faces = [\"p\", \"q\"]\n"), "bad.toml").unwrap_err());
    assert!(msg.contains("separation") && l >= 5, "line {l}: {msg}");
}

/// A touch log over a data set: one row per touch, joints in rad.
fn log_text(model: &Model, data: &DataSet) -> String {
    let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    let mut s = format!("# units: angle=rad\nplane,{}\n", names.join(","));
    for i in 0..data.n_touches() {
        let (p, q) = data.touch(i);
        let q: Vec<String> = q.iter().map(|v| format!("{v:?}")).collect();
        s += &format!("{},{}\n", data.planes()[p].name, q.join(","));
    }
    s
}

/// An estimated gauge given without a pose gets its first face fitted through its touches and
/// turned to point away from the second face; a given pose pointing into the block is refused;
/// touches on a face of a block the file lacks name the log's line and the `plane` column.
#[test]
fn logs_with_a_gauge_assemble_and_bad_poses_and_faces_are_refused() {
    let model = ur5_model();
    let data = with_gauge(&model, 6, SEPARATION, 9);
    let file = "units = { length = \"mm\" }\n[[plane]]\nname = \"floor\"\nestimated = true\n[[plane]]\nname = \"wall_x\"\nestimated = true\n[[plane]]\nname = \"wall_y\"\nestimated = true\n[[plane]]\nname = \"slope\"\nestimated = true\n[[gauge]]\nname = \"bar\"\nseparation = 300\n";
    let planes = planes_from_toml_str(file, "p.toml").unwrap();
    let log = touch_log_from_str(&log_text(&model, &data), "t.csv", &model, Some(&planes)).unwrap();
    let loaded = assemble(&model, Some(&planes), std::slice::from_ref(&log), &[]).unwrap();
    let d = &loaded.data;
    assert_eq!(d.gauges().len(), 1);
    let a = d.planes()[4].plane;
    assert!(a.normal().dot(&first_face().normal()) > 1.0 - 1e-9, "{:?}", a.normal());
    // Through noisy touches (50 µrad) with the model as loaded: tens of µm off.
    assert!((a.offset() - first_face().offset()).abs() < 1e-4, "{}", a.offset());
    assert!(loaded.notes.iter().any(|n| n.contains("gauge block `bar`")), "{:?}", loaded.notes);

    let turned = format!("{file}normal = [1, 0, 0]\noffset = 150\n");
    let planes = planes_from_toml_str(&turned, "p.toml").unwrap();
    let (path, line, field, msg) = where_of(assemble(&model, Some(&planes), &[log], &[]).unwrap_err());
    assert_eq!((path.as_str(), line, field.as_str()), ("p.toml", 14, "gauge[bar].normal"), "{msg}");

    let renamed = log_text(&model, &data).replace("bar.a", "blok.a");
    let planes = planes_from_toml_str(file, "p.toml").unwrap();
    let (path, line, field, msg) = where_of(touch_log_from_str(&renamed, "t.csv", &model, Some(&planes)).unwrap_err());
    assert_eq!((path.as_str(), field.as_str()), ("t.csv", "plane"), "{msg}");
    assert!(line > 2 && msg.contains("gauge block `blok`"), "{msg}");
}

/// A data set with a gauge survives JSON and TOML (serde) round trips, gauge included, and a
/// data set written before gauges existed still reads (no `gauges` key).
#[test]
fn data_set_with_a_gauge_round_trips_through_json_and_toml() {
    let model = ur5_model();
    let data = with_gauge(&model, 3, SEPARATION, 10);
    let json = serde_json::to_string(&data).unwrap();
    assert_eq!(serde_json::from_str::<DataSet>(&json).unwrap(), data);
    let text = toml::to_string(&data).unwrap();
    assert_eq!(toml::from_str::<DataSet>(&text).unwrap(), data);
    let mut old: serde_json::Value = serde_json::from_str(&json).unwrap();
    old.as_object_mut().unwrap().remove("gauges");
    let back: DataSet = serde_json::from_value(old).unwrap();
    assert!(back.gauges().is_empty() && back.n_touches() == data.n_touches());
}

/// The data set refuses gauges it cannot honour, naming the block.
#[test]
fn data_set_refuses_bad_gauges() {
    let model = ur5_model();
    let base = with_gauge(&model, 1, SEPARATION, 11);
    let block =
        |faces: [usize; 2], separation: f64| GaugeBlock { name: "x".into(), faces, separation, tolerance: None };
    let mut known_and_estimated = four_planes(1.0, true);
    known_and_estimated[1].estimated = false;
    let mut mixed = DataSet::new(6, known_and_estimated);
    assert!(mixed.add_gauge(block([0, 1], 0.1)).unwrap_err().to_string().contains("one face is estimated"));
    for (faces, separation, says) in [
        ([0, 1], 0.0, "finite and positive"),
        ([0, 1], f64::NAN, "finite and positive"),
        ([0, 0], 0.1, "both faces"),
        ([0, 9], 0.1, "not a plane"),
        ([4, 0], 0.1, "already a face"),
    ] {
        let mut d = base.clone();
        let e = d.add_gauge(block(faces, separation)).unwrap_err().to_string();
        assert!(e.contains("gauge block `x`") && e.contains(says), "{faces:?} {separation}: {e}");
    }
}

// ---------------------------------------------------------------------------------------------
// The length-reference diagnosis.

/// Plan options of the predictions here: the study's noise, a small task region (CI time).
fn prediction_options() -> PlanOptions {
    PlanOptions { task: TaskRegion::Workspace { samples: 60 }, ..PlanOptions::default() }
}

/// Estimated planes on the all-revolute UR5: the report says the scale is lost and offers the
/// three fixes — known planes, a named length held, a gauge block — each with a finite
/// predicted effect; with the gauge the report lists it as the length reference instead.
#[test]
fn lost_scale_is_diagnosed_with_three_predicted_fixes() {
    let model = ur5_model();
    let actual = actual_of(&model, 1);
    let data = touches(&actual, four_planes(1.0, true), 30, &NOISE, 2);
    let mut report = report_of(&model, &data);
    let lr = &report.length_reference;
    assert!(lr.scale_lost && lr.references.is_empty(), "{}", lr.summary());
    let kinds: Vec<FixKind> = lr.fixes.iter().map(|f| f.kind).collect();
    assert_eq!(kinds, [FixKind::KnownPlane, FixKind::KnownLength, FixKind::GaugeBlock]);
    // The length to hold: the robot length the scale moves most.
    let scale = report.lost.iter().find(|l| l.kind == LossKind::Scale).unwrap();
    let length = scale.combination.iter().find(|(n, _)| model.param_index(n).is_ok()).unwrap().0.clone();
    assert_eq!(lr.fixes[1].parameter.as_deref(), Some(length.as_str()));
    assert!(lr.fixes[1].description.contains(&length));
    assert_eq!(lr.fixes[0].make_known, ["floor", "wall_x", "wall_y", "slope"]);
    assert!(report.summary().contains("the data lose the robot's scale"), "{}", report.summary());

    predict_fixes(&model, &data, &model.free_indices(), &mut report, &prediction_options()).unwrap();
    for f in &report.length_reference.fixes {
        let a = f.predicted.unwrap_or_else(|| panic!("{:?} not predicted", f.kind));
        assert!(a.mean.is_finite() && a.mean > 0.0 && a.mean < 1e-3 && a.p95 >= a.mean, "{:?}: {a:?}", f.kind);
    }
    eprintln!("{}", report.length_reference.summary());

    let with = with_gauge(&actual, 30, SEPARATION, 2);
    let lr = report_of(&model, &with).length_reference;
    assert!(!lr.scale_lost && lr.fixes.is_empty());
    assert_eq!(lr.gauges.len(), 1);
    assert!((lr.gauges[0].relative_scale_uncertainty.unwrap() - TOLERANCE / SEPARATION).abs() < 1e-18);
    assert!(lr.references[0].starts_with("gauge block `bar`"), "{:?}", lr.references);
}

/// Three known planes through one point with a complete base (the PUMA): the scale about the
/// point is lost, and the known-plane fix is a fourth plane that does not pass through it.
#[test]
fn three_known_planes_through_a_point_are_offered_a_fourth_plane() {
    let model = puma().with_free(&["base.*"], true).unwrap();
    let actual = actual_of(&model, 3);
    let planes: Vec<PlaneEntry> = four_planes(1.0, false).into_iter().take(3).collect();
    let data = touches(&actual, planes, 40, &NOISE, 4);
    let mut report = report_of(&model, &data);
    let lr = &report.length_reference;
    assert!(lr.scale_lost, "{}", report.summary());
    let fourth = &lr.fixes[0];
    assert_eq!(fourth.kind, FixKind::KnownPlane);
    assert!(fourth.description.starts_with("add a fourth known plane"), "{}", fourth.description);
    let meet = Vector3::new(0.45, 0.45, 0.15);
    assert!(fourth.planes[0].plane.signed_distance(&meet).abs() > 0.01, "the fourth plane must miss the point");
    predict_fixes(&model, &data, &model.free_indices(), &mut report, &prediction_options()).unwrap();
    let predicted = report.length_reference.fixes[0].predicted.expect("the fourth plane is predicted");
    assert!(predicted.mean.is_finite(), "{predicted:?}");
}

// ---------------------------------------------------------------------------------------------
// Property: a gauge never hurts, and restores the scale of an all-revolute arm.

/// The robots of the property (complete base: every rigid motion expressible), the patterns
/// freed, their reach scale and whether every joint is revolute.
fn robot(which: usize) -> (Model, Vec<&'static str>, f64, bool) {
    match which {
        0 => (puma(), vec!["link*"], 1.0, true),
        1 => (planecal_core::model::scara_rrp().unwrap(), vec!["link*"], 0.8, false),
        _ => (ur5([0.01, 0.02, 0.1]), vec!["shoulder_*", "elbow_*", "wrist_*"], 1.0, true),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Random robots, free sets (complete or each parameter with probability ½) and 3–4
    /// estimated planes: adding a gauge bar touched on both faces never lowers the rank, and on
    /// an all-revolute arm the scale is never lost with it (whenever it was without).
    #[test]
    fn a_gauge_never_lowers_the_rank_and_restores_the_scale(
        which in 0usize..3,
        complete in any::<bool>(),
        free_bits in prop::collection::vec(any::<bool>(), 64),
        planes_used in 3usize..=4,
        seed in 0u64..1000,
    ) {
        let (mut model, patterns, reach, revolute) = robot(which);
        model = model.with_free_only(&patterns).unwrap().with_free(&["base.*"], true).unwrap();
        if !complete {
            let free = model.free_indices();
            let names: Vec<String> = free.iter().zip(free_bits.iter().cycle()).filter(|(_, b)| !**b).map(|(&k, _)| model.parameters()[k].name.clone()).collect();
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            model = model.with_free(&refs, false).unwrap();
        }
        let mut planes = four_planes(reach, true);
        planes.truncate(planes_used);
        let k = planes.len();
        let first = Plane::new(Vector3::new(-1.0, 0.05, 0.02), -0.15 * reach).unwrap();
        planes.push(PlaneEntry { name: "bar.a".into(), plane: first, estimated: true });
        planes.push(PlaneEntry { name: "bar.b".into(), plane: first.opposite_face(0.3 * reach), estimated: true });
        let actual = actual_of(&model, seed);
        let mut with = touches(&actual, planes.clone(), 20, &NOISE, seed);
        with.add_gauge(GaugeBlock { name: "bar".into(), faces: [k, k + 1], separation: 0.3 * reach, tolerance: None }).unwrap();
        let mut without = DataSet::new(with.n_joints(), planes[..k].to_vec());
        for i in 0..with.n_touches() {
            let (s, q) = with.touch(i);
            if s < k {
                without.add_touch(s, q).unwrap();
            }
        }
        let (a, b) = (report_of(&model, &without), report_of(&model, &with));
        prop_assert!(b.rank >= a.rank, "rank {} with the gauge, {} without\n{}\n{}", b.rank, a.rank, b.summary(), a.summary());
        let scale = |r: &ObservabilityReport| r.lost.iter().filter(|l| l.kind == LossKind::Scale).count();
        if revolute {
            prop_assert_eq!(scale(&b), 0, "{}", b.summary());
            prop_assert!(!b.length_reference.scale_lost && b.length_reference.gauges.len() == 1);
            if complete {
                prop_assert_eq!(scale(&a), 1, "{}", a.summary());
            }
        }
    }
}

/// A plan over four estimated planes on the UR5 reports the lost scale through the
/// observability report it carries, with every fix priced.
#[test]
fn a_plan_that_loses_the_scale_offers_priced_fixes() {
    let model = ur5_model();
    let options = PlanOptions { budget: 80, pool: 40, restarts: 0, ..prediction_options() };
    let p = planecal_core::plan::plan(&model, &four_planes(1.0, true), &options, &|| {}).unwrap();
    let lr = &p.observability.length_reference;
    assert!(lr.scale_lost, "{}", p.observability.summary());
    assert_eq!(lr.fixes.len(), 3);
    assert!(lr.fixes.iter().all(|f| f.predicted.is_some_and(|a| a.mean.is_finite())), "{}", lr.summary());
}
