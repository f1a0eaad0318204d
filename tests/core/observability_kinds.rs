//! Every reported loss is real and every real loss is reported (issue 14): lost directions are
//! checked against the stacked tool-point Jacobian `J_tool` at the data's configurations,
//! computed here independently (`kinematics::point_jacobian`), and the exact symmetries the
//! tests build on purpose (gauge of base + estimated planes, uniform scale) are reported with
//! the right kind. Theory: docs/observability.md.
// Rotation matrices and Jacobian blocks are indexed as in the formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common::random_models;
use crate::common::robots;

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use planecal_core::Error;
use planecal_core::JointType;
use planecal_core::identify::{FitOptions, Termination, calibrate};
use planecal_core::kinematics::{Workspace, joint_axes, point_jacobian, tool_pose};
use planecal_core::measure::{DataSet, Estimate, Layout, Plane, PlaneEntry, Problem};
use planecal_core::model::{Model, scara_rrp};
use planecal_core::observe::{
    DEFAULT_RANK_TOLERANCE, LossKind, LostDirection, MOTION_TOLERANCE, ObservabilityReport, ObserveOptions, analyze,
};
use planecal_core::simulate::{Sampling, patch_centre, place_touches, stream_rng};
use proptest::prelude::*;
use rand::Rng;
use random_models::{geometry_of, joints_from_raw, links_of, moving_joint_s, pose6_s};
use robots::*;

fn report_of(model: &Model, data: &DataSet) -> ObservabilityReport {
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout).unwrap();
    analyze(&problem, &Estimate::initial(model, data), &ObserveOptions::default()).unwrap()
}

/// Joint readings of every touch and point of `data`.
fn readings(data: &DataSet) -> Vec<Vec<f64>> {
    let mut out: Vec<Vec<f64>> = (0..data.n_touches()).map(|i| data.touch(i).1.to_vec()).collect();
    out.extend((0..data.n_points()).map(|i| data.point(i).0.to_vec()));
    out
}

/// `J_tool` (3·readings × free parameters, SI) and the tool points, from the model directly.
fn tool_jacobian(model: &Model, data: &DataSet) -> (DMatrix<f64>, Vec<Vector3<f64>>, Vec<String>) {
    let free = model.free_indices();
    let qs = readings(data);
    let mut j = DMatrix::zeros(3 * qs.len(), free.len());
    let mut tips = vec![];
    let mut ws = Workspace::new(model);
    for (r, q) in qs.iter().enumerate() {
        let tip = point_jacobian(model, model.values(), &mut ws, q);
        for (c, &k) in free.iter().enumerate() {
            for a in 0..3 {
                j[(3 * r + a, c)] = ws.row(a)[k];
            }
        }
        tips.push(tip);
    }
    (j, tips, free.iter().map(|&k| model.parameters()[k].name.clone()).collect())
}

/// The robot part of a reported combination (free-parameter order) and its full norm.
fn robot_part(l: &LostDirection, names: &[String]) -> (DVector<f64>, f64) {
    let v = DVector::from_fn(names.len(), |c, _| l.combination.iter().find(|x| x.0 == names[c]).map_or(0.0, |x| x.1));
    let full = l.combination.iter().map(|x| x.1 * x.1).sum::<f64>().sqrt();
    (v, full)
}

/// `‖J_tool v‖ / (‖J_tool‖₂·‖v‖)` of a reported direction, recomputed.
fn motion(j: &DMatrix<f64>, names: &[String], l: &LostDirection) -> f64 {
    let (v, full) = robot_part(l, names);
    (j * v).norm() / (j.singular_values().max() * full)
}

/// Relative misfit of the best rigid field `ω × r + t` to a tool field.
fn non_rigid_part(field: &DVector<f64>, tips: &[Vector3<f64>]) -> f64 {
    let g = DMatrix::from_fn(3 * tips.len(), 6, |row, col| {
        let (i, a) = (row / 3, row % 3);
        if col < 3 { Vector3::ith(col, 1.0).cross(&tips[i])[a] } else { f64::from(u8::from(col - 3 == a)) }
    });
    // The residual of the projection onto the rigid fields' span (left singular vectors above a
    // relative cut-off), not of a solve: with degenerate tips (all on a line, or a few points,
    // as random models give) a near-zero singular value would amplify rounding.
    let svd = g.svd(true, false);
    let u = svd.u.unwrap();
    let cut = 1e-8 * svd.singular_values.max();
    let mut rest = field.clone();
    for (k, &s) in svd.singular_values.iter().enumerate() {
        if s > cut {
            let c = u.column(k);
            rest -= c * c.dot(field);
        }
    }
    rest.norm() / field.norm().max(f64::MIN_POSITIVE)
}

/// The checks every report must pass, whatever the model and the data.
fn assert_checked(
    model: &Model,
    data: &DataSet,
    report: &ObservabilityReport,
) -> std::result::Result<(), TestCaseError> {
    let (j, tips, names) = tool_jacobian(model, data);
    // The rank equals an independent SVD rank of the identification Jacobian.
    let layout = Layout::new(data, model.free_indices());
    let problem = Problem::new(model, data, &layout).unwrap();
    let (m, n) = (problem.n_rows(), problem.n_cols());
    let mut r = vec![0.0; m];
    let mut rows = vec![0.0; m * n];
    problem.linearize(&Estimate::initial(model, data), &mut r, &mut rows);
    let sv = DMatrix::from_row_slice(m, n, &rows).singular_values();
    let independent = sv.iter().filter(|&&s| s > DEFAULT_RANK_TOLERANCE * sv.max()).count();
    prop_assert_eq!(report.rank, independent, "{}", report.summary());
    for l in &report.lost {
        let moved = motion(&j, &names, l);
        // Coefficients below 1e-9 of the largest are left out of the combination: slack 1e-7.
        prop_assert!(
            (moved - l.tool_motion).abs() <= 1e-6 * moved + 1e-7,
            "reported {} vs recomputed {moved}: {l:?}",
            l.tool_motion
        );
        match l.kind {
            LossKind::Redundant => {
                prop_assert!(moved <= MOTION_TOLERANCE * (1.0 + 1e-9), "redundant moves the tool by {moved:e}: {l:?}")
            }
            LossKind::Gauge => {
                let (v, _) = robot_part(l, &names);
                let field = &j * &v;
                prop_assert!(non_rigid_part(&field, &tips) < 1e-6, "gauge is not a rigid motion: {l:?}");
            }
            LossKind::Scale | LossKind::MissingReference => {
                prop_assert!(moved > MOTION_TOLERANCE, "{:?} does not move the tool ({moved:e}): {l:?}", l.kind)
            }
            LossKind::Unobservable => {
                if !l.description.contains("do not fix the estimated plane coordinates") {
                    prop_assert!(moved > MOTION_TOLERANCE, "unobservable does not move the tool ({moved:e}): {l:?}");
                }
            }
        }
    }
    Ok(())
}

fn count(report: &ObservabilityReport, kind: LossKind) -> usize {
    report.lost.iter().filter(|l| l.kind == kind).count()
}

/// Rigid motions `(ω, t)` that keep every known plane in place (and none with a point
/// measurement): the gauge that base + estimated planes must show.
fn expected_gauge(data: &DataSet) -> usize {
    if data.n_points() > 0 || !data.planes().iter().any(|p| p.estimated) {
        return 0;
    }
    let touched = data.touches_per_plane();
    let mut rows: Vec<[f64; 6]> = vec![];
    for (_, p) in data.planes().iter().enumerate().filter(|(s, p)| !p.estimated && touched[*s] > 0) {
        let n = p.plane.normal();
        let cross = Matrix3::new(0.0, -n.z, n.y, n.z, 0.0, -n.x, -n.y, n.x, 0.0);
        for a in 0..3 {
            rows.push([cross[(a, 0)], cross[(a, 1)], cross[(a, 2)], 0.0, 0.0, 0.0]);
        }
        rows.push([0.0, 0.0, 0.0, n.x, n.y, n.z]);
    }
    if rows.is_empty() {
        return 6;
    }
    let a = DMatrix::from_fn(rows.len().max(6), 6, |i, j| if i < rows.len() { rows[i][j] } else { 0.0 });
    a.singular_values().iter().filter(|&&s| s <= 1e-9).count()
}

/// The robots of the property test with a complete base (`base.*` free, so every rigid motion
/// of the frame is expressible) and the parameters that may be freed.
fn robot(which: usize) -> (Model, Vec<&'static str>, f64) {
    match which {
        0 => (puma(), vec!["link*"], 1.0),
        1 => (scara_rrp().unwrap(), vec!["link*"], 0.8),
        2 => (ur5([0.01, 0.02, 0.1]), vec!["shoulder_*", "elbow_*", "wrist_*"], 1.0),
        _ => (panda([0.05, 0.0, 0.1034]), vec!["panda_joint*"], 1.0),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Random models (DH + Hayati, DH with a prismatic joint, URDF frame links), random free
    /// sets (complete, or each parameter with probability ½), random measurement mixes (each of
    /// four planes known or estimated, optionally point measurements): every reported loss
    /// is checked against `J_tool`, and the gauge and the scale are reported where they exist.
    #[test]
    fn every_reported_loss_is_checked_against_the_tool_jacobian(
        which in 0usize..4,
        complete in any::<bool>(),
        free_bits in prop::collection::vec(any::<bool>(), 64),
        estimated in prop::collection::vec(any::<bool>(), 4),
        planes_used in 3usize..=4,
        points in any::<bool>(),
        seed in 0u64..1000,
    ) {
        let (mut model, patterns, reach) = robot(which);
        model = model.with_free_only(&patterns).unwrap();
        model = model.with_free(&["base.*"], true).unwrap();
        if !complete {
            let free = model.free_indices();
            let names: Vec<String> = free.iter().zip(free_bits.iter().cycle()).filter(|(_, b)| !**b).map(|(&k, _)| model.parameters()[k].name.clone()).collect();
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            model = model.with_free(&refs, false).unwrap();
        }
        let mut planes = four_planes(reach, false);
        planes.truncate(planes_used);
        for (p, e) in planes.iter_mut().zip(&estimated) {
            p.estimated = *e;
        }
        let actual = actual_of(&model, seed);
        let mut data = touches(&actual, planes, 25, &NOISE, seed);
        if points {
            let mut rng = stream_rng(seed, &[7]);
            for _ in 0..10 {
                let q = draw_q(&actual, &mut rng);
                data.add_point(&q, tool_pose(&actual, actual.values(), &q).unwrap().translation).unwrap();
            }
        }
        let report = report_of(&model, &data);
        assert_checked(&model, &data, &report)?;
        if complete {
            prop_assert_eq!(count(&report, LossKind::Gauge), expected_gauge(&data), "{}", report.summary());
        }
        // A point measurement or a prismatic joint (the SCARA) breaks the scale; otherwise
        // with every length free and the known planes sharing a point it is lost exactly.
        let known: Vec<Plane> = data.planes().iter().filter(|p| !p.estimated).map(|p| p.plane).collect();
        let known_meet = known.len() < 4;
        if points || which == 1 {
            prop_assert_eq!(count(&report, LossKind::Scale), 0, "{}", report.summary());
        } else if complete && known_meet {
            prop_assert_eq!(count(&report, LossKind::Scale), 1, "{}", report.summary());
        }
    }
}

/// Whether the tool points of `data` spread in all three directions (smallest principal extent
/// above 1 % of the largest and 1 mm): a chain whose tool moves on a line or in a plane makes
/// extra rigid motions invisible, which is not what these tests are about.
/// Whether the known planes meet in one well-defined point: their normals' matrix has its
/// smallest singular value above [`MEET_SIGMA_MIN`]. Near-parallel normals put the point
/// kilometres away, where the scale about it is a translation along the planes' common
/// direction, lost as unobservable rather than as a scale.
fn meet_well_defined(data: &DataSet) -> bool {
    let normals: Vec<Vector3<f64>> = data.planes().iter().filter(|p| !p.estimated).map(|p| p.plane.normal()).collect();
    if normals.len() < 3 {
        return false;
    }
    let n = DMatrix::from_fn(normals.len(), 3, |i, j| normals[i][j]);
    n.singular_values().min() > MEET_SIGMA_MIN
}

/// σ_min of the normal matrix below which the planes' meeting point is too far to name a scale.
const MEET_SIGMA_MIN: f64 = 1e-2;

fn spreads_in_3d(model: &Model, data: &DataSet) -> bool {
    let tips: Vec<Vector3<f64>> =
        readings(data).iter().map(|q| tool_pose(model, model.values(), q).unwrap().translation).collect();
    let mean = tips.iter().sum::<Vector3<f64>>() / tips.len() as f64;
    let m = DMatrix::from_fn(tips.len(), 3, |i, a| tips[i][a] - mean[a]);
    let sv = m.singular_values();
    let scale = (tips.len() as f64).sqrt();
    sv.min() > 0.01 * sv.max() && sv.min() / scale > 1e-3
}

/// A random unit normal.
fn random_normal(rng: &mut impl Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if v.norm() > 0.3 {
            return v.normalize();
        }
    }
}

/// Touches of `model` itself on `n_planes` planes, each plane built through the tool point at a
/// random configuration (its first touch) and the others placed on it exactly by a Newton
/// solve in the joints (`onto_plane`): noise-free, every touch lies on its plane by
/// construction. Optionally point measurements at random configurations.
fn random_model_data(
    model: &Model,
    links: &[planecal_core::Link],
    n_planes: usize,
    estimated: &[bool],
    points: bool,
    seed: u64,
) -> DataSet {
    random_model_data_sized(model, links, n_planes, estimated, points, seed, 15)
}

/// [`random_model_data`] with up to `per_plane` touches on each plane.
fn random_model_data_sized(
    model: &Model,
    links: &[planecal_core::Link],
    n_planes: usize,
    estimated: &[bool],
    points: bool,
    seed: u64,
    per_plane: usize,
) -> DataSet {
    let mut rng = stream_rng(seed, &[3]);
    let draw = |rng: &mut rand_chacha::ChaCha8Rng| {
        let raw: Vec<f64> = (0..links.len()).map(|_| rng.random_range(-1.0..1.0)).collect();
        joints_from_raw(links, &raw)
    };
    let mut planes = vec![];
    let mut on_plane: Vec<Vec<Vec<f64>>> = vec![];
    for s in 0..n_planes {
        let q_ref = draw(&mut rng);
        let n = random_normal(&mut rng);
        let plane = Plane::new(n, -n.dot(&tool_pose(model, model.values(), &q_ref).unwrap().translation)).unwrap();
        let mut qs = vec![q_ref];
        for _ in 0..200 * per_plane.div_ceil(15) {
            if qs.len() == per_plane {
                break;
            }
            if let Some(q) = onto_plane(model, &plane, &draw(&mut rng)) {
                qs.push(q);
            }
        }
        planes.push(PlaneEntry { name: format!("p{s}"), plane, estimated: estimated[s] });
        on_plane.push(qs);
    }
    let mut data = DataSet::new(model.n_joints(), planes);
    for (s, qs) in on_plane.iter().enumerate() {
        for q in qs {
            data.add_touch(s, q).unwrap();
        }
    }
    if points {
        for _ in 0..8 {
            let q = draw(&mut rng);
            data.add_point(&q, tool_pose(model, model.values(), &q).unwrap().translation).unwrap();
        }
    }
    data
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Random chains of 2–6 links mixing DH, Hayati and frame links with revolute and
    /// prismatic joints, a random base and tool point; 3–4 planes (each known or estimated)
    /// through exact, noise-free touches of the model; optional point measurements; a random
    /// free set (everything, or each parameter with probability ½): every reported loss is
    /// checked against `J_tool`, and with everything free the gauge of base + estimated planes
    /// and the uniform scale (all-revolute, no points, known planes sharing a point) are
    /// reported with their kinds.
    #[test]
    fn random_models_every_reported_loss_is_checked_against_the_tool_jacobian(
        base in pose6_s(),
        geoms in prop::collection::vec(geometry_of(moving_joint_s()), 2..=6),
        tool in prop::array::uniform3(-0.2..0.2f64),
        complete in any::<bool>(),
        free_bits in prop::collection::vec(any::<bool>(), 64),
        estimated in prop::collection::vec(any::<bool>(), 4),
        planes_used in 3usize..=4,
        points in any::<bool>(),
        seed in 0u64..1000,
    ) {
        let links = links_of(geoms);
        let mut model = Model::new("random", base, links.clone(), [tool[0], tool[1], tool[2], 0.0, 0.0, 0.0]).unwrap();
        model = model.with_free(&["*"], true).unwrap();
        if !complete {
            let names: Vec<String> = model.parameters().iter().zip(free_bits.iter().cycle()).filter(|(_, b)| !**b).map(|(p, _)| p.name.clone()).collect();
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            model = model.with_free(&refs, false).unwrap();
        }
        let data = random_model_data(&model, &links, planes_used, &estimated, points, seed);
        prop_assume!(spreads_in_3d(&model, &data));
        let report = report_of(&model, &data);
        assert_checked(&model, &data, &report)?;
        if complete {
            prop_assert_eq!(count(&report, LossKind::Gauge), expected_gauge(&data), "{}", report.summary());
            let prismatic = model.joints().iter().any(|j| j.kind == JointType::Prismatic);
            let known = data.planes().iter().filter(|p| !p.estimated).count();
            if points || prismatic {
                prop_assert_eq!(count(&report, LossKind::Scale), 0, "{}", report.summary());
            } else if known < 4 && meet_well_defined(&data) {
                prop_assert_eq!(count(&report, LossKind::Scale), 1, "{}", report.summary());
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, ..ProptestConfig::default() })]

    /// A calibration runs on the calling thread, and on rayon's threads only the row blocks of
    /// large data sets: over random chains, free sets, known and estimated planes, points, both
    /// column scalings, and data sets small or large enough for parallel row blocks, the
    /// calibration is the same, to the last bit, from outside any pool and inside pools of one,
    /// two and three threads.
    #[test]
    fn the_calibration_does_not_depend_on_the_threads(
        large in any::<bool>(),
        base in pose6_s(),
        geoms in prop::collection::vec(geometry_of(moving_joint_s()), 2..=6),
        tool in prop::array::uniform3(-0.2..0.2f64),
        free_bits in prop::collection::vec(any::<bool>(), 64),
        estimated in prop::collection::vec(any::<bool>(), 4),
        planes_used in 3usize..=4,
        points in any::<bool>(),
        unit_columns in any::<bool>(),
        seed in 0u64..1000,
    ) {
        let links = links_of(geoms);
        let model = Model::new("random", base, links.clone(), [tool[0], tool[1], tool[2], 0.0, 0.0, 0.0]).unwrap();
        let names: Vec<String> = model.parameters().iter().zip(free_bits.iter().cycle()).filter(|(_, b)| **b).map(|(p, _)| p.name.clone()).collect();
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        let model = model.with_free(&["*"], true).unwrap().with_free(&refs, false).unwrap();
        // 400 touches per plane: above the rows of one parallel block (1024 readings).
        let per_plane = if large { 400 } else { 15 };
        let data = random_model_data_sized(&model, &links, planes_used, &estimated, points, seed, per_plane);
        let mut options = FitOptions::default();
        if unit_columns {
            options.observe.scaling = planecal_core::observe::Scaling::UnitColumns;
        }
        // Debug prints every f64 to its last bit (and errors, which have no equality).
        let outside = format!("{:?}", calibrate(&model, &data, &options));
        for threads in 1..=3 {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let inside = format!("{:?}", pool.install(|| calibrate(&model, &data, &options)));
            prop_assert!(inside == outside, "{threads} threads differ");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// The symmetries built on purpose, on random models with every parameter free and no
    /// point measurements: all-revolute chains (DH, Hayati, frame links) lose the uniform scale
    /// exactly when the known planes share a point, and report it as the scale; one prismatic
    /// joint breaks it; the rigid motions of base + estimated planes are the gauge.
    #[test]
    fn random_models_report_the_scale_and_the_gauge_they_are_built_with(
        base in pose6_s(),
        geoms in prop::collection::vec(geometry_of(Just(JointType::Revolute)), 2..=6),
        prismatic in proptest::option::of((0usize..6, geometry_of(Just(JointType::Prismatic)))),
        tool in prop::array::uniform3(-0.2..0.2f64),
        estimated in prop::collection::vec(any::<bool>(), 4),
        planes_used in 3usize..=4,
        seed in 0u64..1000,
    ) {
        let mut geoms = geoms;
        if let Some((at, g)) = prismatic.clone() {
            // Hayati is revolute only: a prismatic draw may come back revolute.
            geoms.insert(at.min(geoms.len()), g);
        }
        let links = links_of(geoms);
        let mut model = Model::new("random", base, links.clone(), [tool[0], tool[1], tool[2], 0.0, 0.0, 0.0]).unwrap();
        model = model.with_free(&["*"], true).unwrap();
        let data = random_model_data(&model, &links, planes_used, &estimated, false, seed);
        prop_assume!(spreads_in_3d(&model, &data));
        let report = report_of(&model, &data);
        assert_checked(&model, &data, &report)?;
        prop_assert_eq!(count(&report, LossKind::Gauge), expected_gauge(&data), "{}", report.summary());
        let known = data.planes().iter().filter(|p| !p.estimated).count();
        let any_prismatic = model.joints().iter().any(|j| j.kind == JointType::Prismatic);
        let expected_scale = usize::from(!any_prismatic && known < 4);
        prop_assert_eq!(count(&report, LossKind::Scale), expected_scale, "{}", report.summary());
    }
}

/// Case 2: UR5, only `wrist_3_joint.*` and the fixed tool joint free, 100 random
/// configurations measured as points: the rank is right and no combination called redundant
/// moves the tool.
#[test]
fn ur5_wrist_and_tool_joint_with_points_lists_only_checked_redundancies() {
    let mut model = ur5([0.01, 0.02, 0.1]);
    model = model.with_free_only(&["wrist_3_joint.*", "wrist_3_link-tool0_fixed_joint.*"]).unwrap();
    let mut rng = stream_rng(2, &[]);
    let mut data = DataSet::new(model.n_joints(), vec![]);
    for _ in 0..100 {
        let q = draw_q(&model, &mut rng);
        data.add_point(&q, tool_pose(&model, model.values(), &q).unwrap().translation).unwrap();
    }
    let report = report_of(&model, &data);
    assert!(!report.lost.is_empty(), "{}", report.summary());
    assert!(report.lost.iter().all(|l| l.kind == LossKind::Redundant), "{}", report.summary());
    assert_checked(&model, &data, &report).unwrap();
}

/// Case 3: UR5, four estimated planes: the scale is named before the fit with what restores
/// it, and the fit does not run along it (no divergence, not a calibration).
#[test]
fn ur5_with_four_estimated_planes_names_the_scale_and_does_not_diverge() {
    let mut model = ur5([0.01, 0.02, 0.1]);
    model = model.with_free_only(&["shoulder_*", "elbow_*", "wrist_*"]).unwrap();
    let actual = actual_of(&model, 5);
    for per_plane in [50, 200] {
        let data = touches(&actual, four_planes(1.0, true), per_plane, &NOISE, 6);
        let report = report_of(&model, &data);
        let scale: Vec<&LostDirection> = report.lost.iter().filter(|l| l.kind == LossKind::Scale).collect();
        assert_eq!(scale.len(), 1, "{per_plane} touches/plane:\n{}", report.summary());
        assert!(scale[0].description.contains("fix one length, or add a known plane"), "{}", scale[0].description);
        assert_eq!(count(&report, LossKind::Gauge), 6, "{}", report.summary());
        assert!(report.has_unobservable());
        let cal = calibrate(&model, &data, &FitOptions::default()).unwrap();
        assert!(
            matches!(cal.termination, Termination::RankDeficient(_)),
            "{per_plane} touches/plane: {:?}",
            cal.termination
        );
        let length_change = cal
            .values
            .iter()
            .zip(model.parameters())
            .filter(|(_, p)| p.kind == planecal_core::ParamKind::Length)
            .map(|((_, v), p)| (v - p.value).abs())
            .fold(0.0, f64::max);
        assert!(length_change < 0.01, "the arm changed size: a length moved by {:.1} mm", length_change * 1e3);
    }
}

/// Case 4: the SCARA with the horizontal `table` estimated (its guess 20 mm off): `link3.d` and
/// the table offset move the tool identically — a missing reference, never a gauge, and
/// `calibrate` does not call the result a calibration.
#[test]
fn scara_with_an_estimated_table_reports_a_missing_reference() {
    let model = scara_rrp().unwrap();
    let truth = model.with_value("link3.d", 0.103).unwrap();
    let plane = |n: [f64; 3], d: f64, estimated: bool, name: &str| PlaneEntry {
        name: name.into(),
        plane: Plane::new(Vector3::from(n), d).unwrap(),
        estimated,
    };
    let planes = vec![
        plane([1.0, 0.0, 0.0], -0.45, false, "x_wall"),
        plane([0.0, 1.0, 0.0], -0.25, false, "y_wall"),
        plane([0.0, 0.0, 1.0], -0.12, true, "table"),
    ];
    let mut data = touches(&truth, planes.clone(), 20, &NOISE, 8);
    let mut guessed = planes;
    guessed[2].plane = Plane::new(Vector3::z(), -0.14).unwrap();
    data.set_planes(guessed).unwrap();
    let report = report_of(&model, &data);
    let missing: Vec<&LostDirection> = report.lost.iter().filter(|l| l.kind == LossKind::MissingReference).collect();
    assert_eq!(missing.len(), 1, "{}", report.summary());
    let names: Vec<&str> = missing[0].combination.iter().map(|c| c.0.as_str()).collect();
    assert!(names.contains(&"link3.d") && names.contains(&"table.d"), "{:?}", missing[0]);
    assert_eq!(count(&report, LossKind::Gauge), 0, "{}", report.summary());
    assert!(report.has_unobservable());
    let cal = calibrate(&model, &data, &FitOptions::default()).unwrap();
    assert!(!cal.is_calibration(), "{:?}", cal.termination);
}

/// Case 5: a wall tilted by 0.01 rad meets the first axis 45 m away; the patch must sit on the
/// reachable part of the wall, and the study's centre (where the axis meets a plane within
/// reach) must not move.
#[test]
fn place_touches_on_a_slightly_tilted_wall_places_every_touch() {
    let model = puma();
    let tilt: f64 = 0.01;
    let n = Vector3::new(tilt.cos(), 0.0, tilt.sin());
    let wall = Plane::new(n, -n.dot(&Vector3::new(0.6, 0.0, 0.5))).unwrap();
    let sampling = Sampling { constrain_axis: false, patch: [0.4, 0.4], ..Sampling::default() };
    let placed =
        place_touches(&model, &wall, 20, &sampling, &mut stream_rng(5, &[])).expect("the tilted wall is reachable");
    assert_eq!(placed.joints.len(), 20);
    assert!(placed.points.iter().all(|p| p.norm() < 2.0), "touches far from the robot");
    for (q, p) in placed.joints.iter().zip(&placed.points) {
        assert!((tool_pose(&model, model.values(), q).unwrap().translation - p).norm() < 1e-6);
    }
    // The study's planes: the old centre, where the first axis meets the plane.
    let axes = joint_axes(&model, model.values(), &[0.0; 6]).unwrap();
    let (w, o) = axes[0];
    for plane in [Plane::from_height_and_tilts(0.1, 0.3, -0.2), Plane::new(Vector3::z(), -0.2).unwrap()] {
        let foot = o - w * (plane.signed_distance(&o) / plane.normal().dot(&w));
        assert!((patch_centre(&model, &plane).unwrap() - foot).norm() < 1e-12);
    }
}

/// Bad input: an estimated plane's guess 90° off, or one with every touch far behind it, is
/// refused with a message that names the plane — never a silent fit.
#[test]
fn contradicted_plane_guesses_are_refused_naming_the_plane() {
    let model = puma();
    let actual = actual_of(&model, 12);
    let mut planes = four_planes(1.0, true);
    planes.truncate(3);
    let data = touches(&actual, planes.clone(), 15, &NOISE, 13);
    for (guess, words) in
        [(Plane::new(Vector3::x(), -0.15).unwrap(), "°"), (Plane::new(Vector3::z(), -1.5).unwrap(), "one side")]
    {
        let mut wrong = planes.clone();
        wrong[0].plane = guess;
        let mut bad = data.clone();
        bad.set_planes(wrong).unwrap();
        let layout = Layout::new(&bad, model.free_indices());
        let problem = Problem::new(&model, &bad, &layout).unwrap();
        let err = analyze(&problem, &Estimate::initial(&model, &bad), &ObserveOptions::default()).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, Error::Plane { .. }) && text.contains("`floor`") && text.contains(words), "{text}");
        assert!(calibrate(&model, &bad, &FitOptions::default()).is_err());
    }
}
