//! Integration tests of planecal-core's kinematics (`Model` FK, parameter and joint
//! Jacobians, built-in models, input validation).
//!
//! Every expected value here is computed independently of the crate: forward kinematics by
//! explicit 4 × 4 homogeneous matrices written out below, Jacobians by central finite differences
//! of `tool_point` / `tool_pose`, and one PUMA pose by hand.
// Rotation matrices and Jacobian blocks are indexed as in the formulas they check.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::{FRAC_PI_2, PI};

use nalgebra::{DMatrix, Vector3};
use planecal_core::kinematics::{Workspace, batch, joint_jacobian, point_jacobian, projected_jacobian, tool_pose};
use planecal_core::model::{PUMA_STUDY_PARAMETERS, PumaOptions, PumaRow0, puma560, scara_rrp};
use planecal_core::{Error, JointType, Link, LinkGeometry, Model, ParamKind, Pose};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use crate::common::random_models;
use random_models::*;

const DEG: f64 = PI / 180.0;
/// Finite-difference step (m or rad).
const H: f64 = 1e-6;
/// Relative tolerance of analytic vs finite-difference Jacobian columns.
const FD_TOL: f64 = 1e-6;
/// Tolerance of FK against the closed form (m, and for rotation entries).
const FK_TOL: f64 = 1e-12;

fn config(cases: u32) -> ProptestConfig {
    // No persistence files: this suite must not write anything next to the sources.
    ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() }
}

// ----------------------------------------------------------------------------------------------
// Independent homogeneous-matrix kinematics (row-major 4 × 4), no nalgebra, no crate code.
// ----------------------------------------------------------------------------------------------

type M4 = [[f64; 4]; 4];

fn ident() -> M4 {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    m
}

fn mul(a: &M4, b: &M4) -> M4 {
    let mut m = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            m[i][j] = (0..4).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn chain(ms: &[M4]) -> M4 {
    ms.iter().fold(ident(), |acc, m| mul(&acc, m))
}

fn rx(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [[1.0, 0.0, 0.0, 0.0], [0.0, c, -s, 0.0], [0.0, s, c, 0.0], [0.0, 0.0, 0.0, 1.0]]
}

fn ry(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]]
}

fn rz(t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    [[c, -s, 0.0, 0.0], [s, c, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]
}

fn trans(v: [f64; 3]) -> M4 {
    let mut m = ident();
    m[0][3] = v[0];
    m[1][3] = v[1];
    m[2][3] = v[2];
    m
}

fn tx(v: f64) -> M4 {
    trans([v, 0.0, 0.0])
}

fn tz(v: f64) -> M4 {
    trans([0.0, 0.0, v])
}

/// Rotation by `t` about the unit vector `u` (Rodrigues).
fn rot_axis(u: [f64; 3], t: f64) -> M4 {
    let (s, c) = t.sin_cos();
    let k = 1.0 - c;
    let [x, y, z] = u;
    [
        [c + x * x * k, x * y * k - z * s, x * z * k + y * s, 0.0],
        [y * x * k + z * s, c + y * y * k, y * z * k - x * s, 0.0],
        [z * x * k - y * s, z * y * k + x * s, c + z * z * k, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
}

fn unit(a: [f64; 3]) -> [f64; 3] {
    let n = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
    [a[0] / n, a[1] / n, a[2] / n]
}

/// `[x, y, z, roll, pitch, yaw]` → `T(x,y,z) · Rz(yaw) · Ry(pitch) · Rx(roll)` (URDF convention).
fn xyzrpy(p: [f64; 6]) -> M4 {
    chain(&[trans([p[0], p[1], p[2]]), rz(p[5]), ry(p[4]), rx(p[3])])
}

/// Inverse of a rigid transform.
fn rigid_inv(m: &M4) -> M4 {
    let mut r = ident();
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = m[j][i];
        }
    }
    for i in 0..3 {
        r[i][3] = -(0..3).map(|k| m[k][i] * m[k][3]).sum::<f64>();
    }
    r
}

/// The crate's pose as a 4 × 4 matrix (written here, not via `Pose::to_homogeneous`).
fn m4_of(p: &Pose) -> M4 {
    let mut m = ident();
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = p.rotation[(i, j)];
        }
        m[i][3] = p.translation[i];
    }
    m
}

fn max_abs_diff(a: &M4, b: &M4) -> f64 {
    let mut d: f64 = 0.0;
    for i in 0..4 {
        for j in 0..4 {
            d = d.max((a[i][j] - b[i][j]).abs());
        }
    }
    d
}

fn origin(m: &M4) -> Vector3<f64> {
    Vector3::new(m[0][3], m[1][3], m[2][3])
}

/// Closed form of one link at joint reading `q` (ignored for a fixed link), following the
/// conventions documented on `LinkGeometry`.
fn link_m4(link: &Link, q: f64) -> M4 {
    let (qr, qp) = match link.joint {
        JointType::Revolute => (q, 0.0),
        JointType::Prismatic => (0.0, q),
        JointType::Fixed => (0.0, 0.0),
    };
    match link.geometry {
        LinkGeometry::Dh { theta, d, a, alpha } => chain(&[rz(theta + qr), tz(d + qp), tx(a), rx(alpha)]),
        LinkGeometry::Hayati { theta, a, alpha, beta } => chain(&[rz(theta + qr), tx(a), rx(alpha), ry(beta)]),
        LinkGeometry::Frame { xyz, rpy, axis, offset } => {
            let origin = xyzrpy([xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]]);
            let u = unit(axis);
            match link.joint {
                JointType::Revolute => mul(&origin, &rot_axis(u, offset + q)),
                JointType::Prismatic => {
                    let s = offset + q;
                    mul(&origin, &trans([u[0] * s, u[1] * s, u[2] * s]))
                }
                JointType::Fixed => origin,
            }
        }
    }
}

/// Closed form of a whole chain `base · links(q) · tool`.
fn chain_m4(base: [f64; 6], links: &[Link], tool: [f64; 6], q: &[f64]) -> M4 {
    let mut m = xyzrpy(base);
    let mut j = 0;
    for link in links {
        let qj = if link.joint == JointType::Fixed {
            0.0
        } else {
            j += 1;
            q[j - 1]
        };
        m = mul(&m, &link_m4(link, qj));
    }
    assert_eq!(j, q.len(), "test bug: joint count");
    mul(&m, &xyzrpy(tool))
}

// ----------------------------------------------------------------------------------------------
// Small deterministic RNG for the non-proptest tests (splitmix64).
// ----------------------------------------------------------------------------------------------

struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[lo, hi)`.
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

// ----------------------------------------------------------------------------------------------
// Random models.
// ----------------------------------------------------------------------------------------------

// Strategies: tests/common/random_models.rs.

// ----------------------------------------------------------------------------------------------
// Jacobian checks against finite differences.
// ----------------------------------------------------------------------------------------------

fn fail(e: Error) -> TestCaseError {
    TestCaseError::fail(format!("unexpected error: {e}"))
}

/// Tool point and the 3 × n_params point Jacobian at `q` with the model's own values (joints
/// checked), from a fresh workspace.
fn point_jacobian_matrix(model: &Model, q: &[f64]) -> Result<(Vector3<f64>, DMatrix<f64>), Error> {
    model.check_joints(0, q)?;
    let mut ws = Workspace::new(model);
    let tip = point_jacobian(model, model.values(), &mut ws, q);
    Ok((tip, DMatrix::from_fn(3, model.n_params(), |a, k| ws.row(a)[k])))
}

/// `point_jacobian` at `q`, and the projection `projected_jacobian` along an oblique
/// direction, equal central finite differences of `tool_point` in every parameter.
fn check_param_jacobian(model: &Model, q: &[f64]) -> Result<(), TestCaseError> {
    let n = model.n_params();
    let (tip, jac) = point_jacobian_matrix(model, q).map_err(fail)?;
    let direction = Vector3::new(0.3, -0.5, 0.8).normalize();
    let mut ws = Workspace::new(model);
    let ptip = projected_jacobian(model, model.values(), &mut ws, q, &direction);
    let projected = ws.row(0);
    prop_assert!((ptip - tip).norm() <= 1e-13, "projected_jacobian tip {ptip:?} != {tip:?}");
    let r = tool_pose(model, model.values(), q).map(|p| p.translation).map_err(fail)?;
    prop_assert!((tip - r).norm() <= 1e-13, "point_jacobian tip {tip:?} != tool_point {r:?}");
    prop_assert_eq!(jac.shape(), (3, n));

    let v0 = model.values();
    for i in 0..n {
        let mut v = v0.to_vec();
        v[i] = v0[i] + H;
        let up = v[i];
        let m = model.with_values(&v).map_err(fail)?;
        let rp = tool_pose(&m, m.values(), q).map(|p| p.translation).map_err(fail)?;
        v[i] = v0[i] - H;
        let down = v[i];
        let m = model.with_values(&v).map_err(fail)?;
        let rm = tool_pose(&m, m.values(), q).map(|p| p.translation).map_err(fail)?;
        let fd = (rp - rm) / (up - down);
        let an = Vector3::new(jac[(0, i)], jac[(1, i)], jac[(2, i)]);
        let err = (an - fd).norm();
        prop_assert!(
            err <= FD_TOL * fd.norm().max(1.0),
            "parameter `{}` (#{i}) at q = {q:?}: analytic {an:?} vs finite difference {fd:?} (error {err:e})",
            model.parameters()[i].name
        );
        let perr = (projected[i] - direction.dot(&fd)).abs();
        prop_assert!(
            perr <= FD_TOL * fd.norm().max(1.0),
            "projected column of `{}` at q = {q:?}: {} vs finite difference {} (error {perr:e})",
            model.parameters()[i].name,
            projected[i],
            direction.dot(&fd)
        );
    }
    Ok(())
}

/// `joint_jacobian` at `q`: rows 0..3 equal finite differences of the tool point, rows 3..6 the
/// angular velocity from `skew((R(q+h) R(q−h)ᵀ − I) / 2h)`.
fn check_joint_jacobian(model: &Model, q: &[f64]) -> Result<(), TestCaseError> {
    let nj = model.n_joints();
    let (pose, jac) = joint_jacobian(model, model.values(), q).map_err(fail)?;
    let p = tool_pose(model, model.values(), q).map_err(fail)?;
    prop_assert!(max_abs_diff(&m4_of(&pose), &m4_of(&p)) <= 1e-13, "joint_jacobian pose != tool_pose");
    prop_assert_eq!(jac.shape(), (6, nj));
    for j in 0..nj {
        let mut qp = q.to_vec();
        qp[j] += H;
        let mut qm = q.to_vec();
        qm[j] -= H;
        let step = qp[j] - qm[j];
        let pp = tool_pose(model, model.values(), &qp).map_err(fail)?;
        let pm = tool_pose(model, model.values(), &qm).map_err(fail)?;
        let lin = (pp.translation - pm.translation) / step;
        let w = pp.rotation * pm.rotation.transpose();
        // Skew part of (W − I) / step; the identity drops out of W − Wᵀ.
        let s = (w - w.transpose()) / (2.0 * step);
        let ang = Vector3::new(s[(2, 1)], s[(0, 2)], s[(1, 0)]);
        let an_lin = Vector3::new(jac[(0, j)], jac[(1, j)], jac[(2, j)]);
        let an_ang = Vector3::new(jac[(3, j)], jac[(4, j)], jac[(5, j)]);
        let scale = (lin.norm_squared() + ang.norm_squared()).sqrt().max(1.0);
        let (el, ea) = ((an_lin - lin).norm(), (an_ang - ang).norm());
        prop_assert!(
            el <= FD_TOL * scale && ea <= FD_TOL * scale,
            "joint {j} at q = {q:?}: linear {an_lin:?} vs {lin:?} (error {el:e}), angular {an_ang:?} vs {ang:?} (error {ea:e})"
        );
    }
    Ok(())
}

/// The hot path with explicit values and a reused workspace equals the checked path on a model
/// that holds those values.
fn check_hot_path(model: &Model, values: &[f64], q: &[f64], ws: &mut Workspace) -> Result<(), TestCaseError> {
    let tip = point_jacobian(model, values, ws, q);
    let jac: Vec<f64> = (0..model.n_params()).flat_map(|k| [ws.row(0)[k], ws.row(1)[k], ws.row(2)[k]]).collect();
    let m = model.with_values(values).map_err(fail)?;
    let (tip2, jac2) = point_jacobian_matrix(&m, q).map_err(fail)?;
    prop_assert!((tip - tip2).norm() <= 1e-14);
    let d = jac.iter().zip(jac2.as_slice()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    prop_assert!(d <= 1e-14, "the hot path differs from the checked one by {d:e}");
    // The batched form serves a column subset, row-major 3 × subset.len().
    let subset: Vec<usize> = (0..model.n_params()).rev().step_by(3).collect();
    let sub = batch::point_jacobians(model, values, q, 1, &subset).map_err(fail)?;
    for (c, &k) in subset.iter().enumerate() {
        prop_assert!(
            (0..3).all(|a| sub[a * subset.len() + c] == jac[3 * k + a]),
            "column subset differs at parameter {k}"
        );
    }
    // The same workspace, compiled for `values`, serves the projection.
    let direction = Vector3::new(-0.6, 0.0, 0.8);
    let ptip = projected_jacobian(model, values, ws, q, &direction);
    let row = ws.row(0);
    prop_assert!((ptip - tip).norm() <= 1e-14);
    for k in 0..model.n_params() {
        let expect = direction.dot(&Vector3::new(jac[3 * k], jac[3 * k + 1], jac[3 * k + 2]));
        prop_assert!((row[k] - expect).abs() <= 1e-14, "projected column {k}: {} vs {expect}", row[k]);
    }
    Ok(())
}

proptest! {
    #![proptest_config(config(128))]

    /// Analytic parameter and joint Jacobians vs finite differences on random DH / Hayati / Frame
    /// chains with revolute, prismatic and fixed joints, plus FK against the closed form.
    #[test]
    fn random_models_jacobians_match_finite_differences(case in case_s(3), dv in prop::collection::vec(-0.05..0.05f64, 64)) {
        let model = case.model();
        let mut ws = Workspace::new(&model);
        let perturbed: Vec<f64> = model.values().iter().zip(dv.iter().cycle()).map(|(v, d)| v + d).collect();
        for q in &case.qs {
            let closed = chain_m4(case.base, &case.links, case.tool, q);
            let pose = tool_pose(&model, model.values(), q).map_err(fail)?;
            let d = max_abs_diff(&m4_of(&pose), &closed);
            prop_assert!(d <= FK_TOL, "FK differs from closed form by {d:e} at q = {q:?}");
            check_param_jacobian(&model, q)?;
            check_joint_jacobian(&model, q)?;
            check_hot_path(&model, &perturbed, q, &mut ws)?;
        }
    }
}

/// A fixed chain holding every parameterisation and joint type, so every parameter kind is
/// exercised deterministically (the random test covers them only with high probability).
fn every_kind_chain() -> ([f64; 6], Vec<Link>, [f64; 6]) {
    let frame = |name: &str, joint, xyz, rpy, axis, offset| Link {
        name: name.into(),
        joint,
        geometry: LinkGeometry::Frame { xyz, rpy, axis, offset },
        limits: None,
    };
    let links = vec![
        Link::dh("dhr", JointType::Revolute, 0.3, 0.12, 0.25, 0.7),
        Link::dh("dhp", JointType::Prismatic, -0.4, 0.05, -0.2, -1.1),
        Link::hayati("hay", 0.5, 0.3, 0.05, -0.2),
        frame("frr", JointType::Revolute, [0.1, -0.2, 0.15], [0.3, -0.4, 0.8], [0.3, 0.5, 0.8], 0.2),
        Link::dh("dhf", JointType::Fixed, 0.2, 0.1, 0.1, 0.3),
        frame("frp", JointType::Prismatic, [-0.05, 0.1, 0.2], [-0.6, 0.2, -1.3], [1.0, -0.5, 0.2], 0.05),
        frame("frf", JointType::Fixed, [0.2, 0.0, -0.1], [0.1, 0.9, 0.4], [0.0, 0.0, 1.0], 0.0),
        Link::hayati("hay2", -0.3, 0.2, 0.4, 0.6),
    ];
    ([0.1, -0.2, 0.3, 0.4, -0.5, 0.6], links, [0.05, 0.02, 0.1, -0.3, 0.2, 1.0])
}

fn every_kind_model() -> Model {
    let (base, links, tool) = every_kind_chain();
    Model::new("every-kind", base, links, tool).unwrap()
}

#[test]
fn every_parameter_kind_matches_finite_differences() {
    let model = every_kind_model();
    let names: Vec<&str> = model.parameters().iter().map(|p| p.name.as_str()).collect();
    let frame6 = |p: &str| ["x", "y", "z", "yaw", "pitch", "roll"].map(|f| format!("{p}.{f}"));
    let mut expected: Vec<String> = frame6("base").to_vec();
    for l in ["dhr", "dhp"] {
        expected.extend(["theta", "d", "a", "alpha"].map(|f| format!("{l}.{f}")));
    }
    expected.extend(["theta", "a", "alpha", "beta"].map(|f| format!("hay.{f}")));
    expected.extend(frame6("frr"));
    expected.push("frr.offset".into());
    expected.extend(["theta", "d", "a", "alpha"].map(|f| format!("dhf.{f}")));
    expected.extend(frame6("frp"));
    expected.push("frp.offset".into());
    expected.extend(frame6("frf"));
    expected.extend(["theta", "a", "alpha", "beta"].map(|f| format!("hay2.{f}")));
    expected.extend(frame6("tool"));
    let mut sorted_names = names.clone();
    sorted_names.sort_unstable();
    let mut sorted_expected: Vec<&str> = expected.iter().map(String::as_str).collect();
    sorted_expected.sort_unstable();
    assert_eq!(sorted_names, sorted_expected, "parameter names");
    assert!(matches!(model.param_index("frf.offset"), Err(Error::UnknownParameter(_))), "a fixed frame has no offset");
    assert_eq!(model.n_joints(), 6);

    // Kinds: angles are rad, lengths m; a revolute offset is an angle, a prismatic one a length.
    let kind = |n: &str| model.parameters()[model.param_index(n).unwrap()].kind;
    for n in ["base.yaw", "dhr.theta", "dhr.alpha", "hay.beta", "frr.roll", "frr.offset", "tool.pitch"] {
        assert_eq!(kind(n), ParamKind::Angle, "{n}");
    }
    for n in ["base.x", "dhr.d", "dhp.a", "hay.a", "frr.z", "frp.offset", "tool.y"] {
        assert_eq!(kind(n), ParamKind::Length, "{n}");
    }

    let mut rng = Rng(7);
    let mut ws = Workspace::new(&model);
    for _ in 0..32 {
        let q: Vec<f64> = model
            .joints()
            .iter()
            .map(|j| if j.kind == JointType::Revolute { rng.uniform(-PI, PI) } else { rng.uniform(-0.5, 0.5) })
            .collect();
        let values: Vec<f64> = model.values().iter().map(|v| v + rng.uniform(-0.1, 0.1)).collect();
        let m = model.with_values(&values).unwrap();
        check_param_jacobian(&m, &q).unwrap();
        check_joint_jacobian(&m, &q).unwrap();
        check_hot_path(&model, &values, &q, &mut ws).unwrap();
        let (base, links, tool) = every_kind_chain();
        let d =
            max_abs_diff(&m4_of(&tool_pose(&model, model.values(), &q).unwrap()), &chain_m4(base, &links, tool, &q));
        assert!(d <= FK_TOL, "FK differs from closed form by {d:e}");
    }
}

/// The finite-difference check itself can fail: a deliberately wrong "Jacobian" (one column
/// scaled) is rejected by the same error measure.
#[test]
fn finite_difference_measure_detects_a_wrong_column() {
    let model = puma560(PumaOptions::default()).unwrap();
    let q = [0.3, -0.7, 1.1, 0.4, -0.9, 0.2];
    let (_, mut jac) = point_jacobian_matrix(&model, &q).unwrap();
    let i = model.param_index("link4.d").unwrap();
    let v0 = model.values();
    let (mut vp, mut vm) = (v0.to_vec(), v0.to_vec());
    vp[i] += H;
    vm[i] -= H;
    let m = model.with_values(&vp).unwrap();
    let rp = tool_pose(&m, m.values(), &q).unwrap().translation;
    let m = model.with_values(&vm).unwrap();
    let rm = tool_pose(&m, m.values(), &q).unwrap().translation;
    let fd = (rp - rm) / (vp[i] - vm[i]);
    let good = Vector3::new(jac[(0, i)], jac[(1, i)], jac[(2, i)]);
    assert!((good - fd).norm() <= FD_TOL * fd.norm().max(1.0));
    for r in 0..3 {
        jac[(r, i)] *= 1.0 + 1e-5;
    }
    let bad = Vector3::new(jac[(0, i)], jac[(1, i)], jac[(2, i)]);
    assert!((bad - fd).norm() > FD_TOL * fd.norm().max(1.0), "a 1e-5 relative error must be detected");
}

// ----------------------------------------------------------------------------------------------
// PUMA 560 of the study.
// ----------------------------------------------------------------------------------------------

/// Standard DH link `Rz(θ) Tz(d) Tx(a) Rx(α)`.
fn dh(theta: f64, d: f64, a: f64, alpha: f64) -> M4 {
    chain(&[rz(theta), tz(d), tx(a), rx(alpha)])
}

/// Hayati link `Rz(θ) Tx(a) Rx(α) Ry(β)`.
fn hayati(theta: f64, a: f64, alpha: f64, beta: f64) -> M4 {
    chain(&[rz(theta), tx(a), rx(alpha), ry(beta)])
}

/// The study's PUMA table (docs/theory.md#the-reference-study) in SI: `T = A0 · A1(q1) · … · A6(q6)`.
fn puma_closed(q: &[f64; 6], row0: PumaRow0, d6: f64, a6: f64) -> M4 {
    let (d0, a0) = match row0 {
        PumaRow0::D740 => (0.740, 0.0),
        PumaRow0::A740 => (0.0, 0.740),
    };
    chain(&[
        dh(90.0 * DEG, d0, a0, 0.0),
        dh(q[0], 0.0, 0.0, -90.0 * DEG),
        hayati(q[1], 0.4318, 0.0, 0.0),
        dh(q[2], 0.14909, -0.02032, 90.0 * DEG),
        dh(q[3], 0.43307, 0.0, -90.0 * DEG),
        dh(q[4], 0.0, 0.0, 90.0 * DEG),
        dh(q[5], d6, a6, 0.0),
    ])
}

fn puma_configs() -> Vec<[f64; 6]> {
    let mut qs = vec![
        [0.0; 6],
        [FRAC_PI_2, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, -FRAC_PI_2, FRAC_PI_2, 0.0, 0.0, 0.0],
        [0.1, -0.4, 0.9, -1.2, 0.7, 2.5],
        [-2.0, 0.6, 3.0, 1.9, -1.5, -4.0],
        [2.7, -3.5, -0.5, 2.9, 1.6, 4.4],
    ];
    let mut rng = Rng(560);
    for _ in 0..20 {
        qs.push(std::array::from_fn(|_| rng.uniform(-PI, PI)));
    }
    qs
}

#[test]
fn puma560_matches_closed_form() {
    for (row0, tool_d, tool_a) in [(PumaRow0::D740, 0.1, 0.05), (PumaRow0::A740, 0.1, 0.05), (PumaRow0::D740, 0.2, 0.0)]
    {
        let opts = PumaOptions { row0, tool_d, tool_a };
        let model = puma560(opts).unwrap();
        assert_eq!(model.n_joints(), 6);
        for q in puma_configs() {
            let expect = puma_closed(&q, row0, tool_d, tool_a);
            let pose = tool_pose(&model, model.values(), &q).unwrap();
            let d = max_abs_diff(&m4_of(&pose), &expect);
            assert!(d <= FK_TOL, "{opts:?}, q = {q:?}: pose differs from closed form by {d:e}");
            let r = tool_pose(&model, model.values(), &q).unwrap().translation;
            assert!(
                (r - origin(&expect)).norm() <= FK_TOL,
                "{opts:?}, q = {q:?}: point {r:?} vs {:?}",
                origin(&expect)
            );
        }
    }
}

#[test]
fn puma560_default_is_the_study_robot() {
    let model = puma560(PumaOptions::default()).unwrap();
    assert_eq!(PumaOptions::default(), PumaOptions { row0: PumaRow0::D740, tool_d: 0.100, tool_a: 0.050 });
    let expect = [
        ("link0.theta", 90.0 * DEG),
        ("link0.d", 0.740),
        ("link0.a", 0.0),
        ("link1.alpha", -90.0 * DEG),
        ("link2.a", 0.4318),
        ("link2.beta", 0.0),
        ("link3.d", 0.14909),
        ("link3.a", -0.02032),
        ("link3.alpha", 90.0 * DEG),
        ("link4.d", 0.43307),
        ("link4.alpha", -90.0 * DEG),
        ("link5.alpha", 90.0 * DEG),
        ("link6.d", 0.100),
        ("link6.a", 0.050),
    ];
    for (name, v) in expect {
        assert!((model.value(name).unwrap() - v).abs() < 1e-15, "{name}");
    }
    assert!(matches!(model.param_index("link2.d"), Err(Error::UnknownParameter(_))), "Hayati link has no d");
    let mut free: Vec<&str> = model.free_indices().iter().map(|&i| model.parameters()[i].name.as_str()).collect();
    free.sort_unstable();
    let mut study = PUMA_STUDY_PARAMETERS.to_vec();
    study.sort_unstable();
    assert_eq!(free, study, "the study's 24 parameters are the free ones");
    assert_eq!(free.len(), 24);
}

/// Worked by hand at q = 0 (frames as columns of the reference frame {-1}):
/// A0 = Rz(90°)Tz(0.74): x0 = (0,1,0), y0 = (−1,0,0), z0 = (0,0,1), origin (0, 0, 0.74).
/// A1 = Rx(−90°): x1 = x0 = (0,1,0), y1 = −z0 = (0,0,−1), z1 = y0 = (−1,0,0); origin unchanged.
/// A2 = Tx(0.4318) along x1: origin (0, 0.4318, 0.74); axes unchanged.
/// A3 = Tz(0.14909) along z2 = (−1,0,0) → (−0.14909, 0.4318, 0.74); Tx(−0.02032) along x2 = (0,1,0)
///      → (−0.14909, 0.41148, 0.74); Rx(90°): y3 = z2 = (−1,0,0), z3 = −y2 = (0,0,1), x3 = (0,1,0).
/// A4 = Tz(0.43307) along z3 → (−0.14909, 0.41148, 1.17307); Rx(−90°): y4 = (0,0,−1), z4 = (−1,0,0).
/// A5 = Rx(90°): y5 = z4 = (−1,0,0), z5 = −y4 = (0,0,1), x5 = (0,1,0).
/// A6 = Tz(0.1) along z5 → (−0.14909, 0.41148, 1.27307); Tx(0.05) along x5 = (0,1,0)
///      → r = (−0.14909, 0.46148, 1.27307), R6 = [x5 y5 z5] = Rz(90°).
/// Row-0 reading A740 (A0 = Rz(90°)Tx(0.74)) only moves the origin of frame 0 from (0,0,0.74) to
/// (0,0.74,0), so r = (−0.14909, 1.20148, 0.53307) with the same rotation.
#[test]
fn puma560_hand_checked_zero_pose() {
    let rz90 = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    for (row0, r) in [(PumaRow0::D740, [-0.14909, 0.46148, 1.27307]), (PumaRow0::A740, [-0.14909, 1.20148, 0.53307])] {
        let model = puma560(PumaOptions { row0, ..PumaOptions::default() }).unwrap();
        let pose = tool_pose(&model, model.values(), &[0.0; 6]).unwrap();
        for i in 0..3 {
            assert!((pose.translation[i] - r[i]).abs() < 1e-12, "{row0:?}: r = {:?}, expected {r:?}", pose.translation);
            for j in 0..3 {
                assert!((pose.rotation[(i, j)] - rz90[i][j]).abs() < 1e-12, "{row0:?}: R = {}", pose.rotation);
            }
        }
    }
}

#[test]
fn puma560_row0_a740_reading() {
    let d = puma560(PumaOptions::default()).unwrap();
    let a = puma560(PumaOptions { row0: PumaRow0::A740, ..PumaOptions::default() }).unwrap();
    assert_eq!(a.value("link0.d").unwrap(), 0.0);
    assert_eq!(a.value("link0.a").unwrap(), 0.740);
    assert_eq!(a.value("link0.theta").unwrap(), 90.0 * DEG);
    assert_eq!(a.n_params(), d.n_params());
    // Frame 0 keeps its rotation, its origin moves from (0,0,0.74) to (0,0.74,0): every pose
    // translates by (0, 0.74, −0.74) with the rotation unchanged.
    let shift = Vector3::new(0.0, 0.740, -0.740);
    for q in puma_configs() {
        let (pd, pa) = (tool_pose(&d, d.values(), &q).unwrap(), tool_pose(&a, a.values(), &q).unwrap());
        assert!((pa.translation - pd.translation - shift).norm() < 1e-12, "q = {q:?}");
        assert!((pa.rotation - pd.rotation).abs().max() < 1e-12, "q = {q:?}");
    }
    // And it is a real change of the parameter Jacobian: ∂r/∂a0 now acts along x0 = (0,1,0).
    let (_, ja) = point_jacobian_matrix(&a, &[0.2, -0.3, 0.4, 0.5, -0.6, 0.7]).unwrap();
    let i = a.param_index("link0.a").unwrap();
    assert!((ja[(0, i)]).abs() < 1e-15 && (ja[(1, i)] - 1.0).abs() < 1e-15 && ja[(2, i)].abs() < 1e-15);
    check_param_jacobian(&a, &[0.2, -0.3, 0.4, 0.5, -0.6, 0.7]).unwrap();
}

#[test]
fn puma560_jacobians_match_finite_differences() {
    let model = puma560(PumaOptions::default()).unwrap();
    for q in puma_configs() {
        check_param_jacobian(&model, &q).unwrap();
        check_joint_jacobian(&model, &q).unwrap();
    }
}

// ----------------------------------------------------------------------------------------------
// Frame invariance.
// ----------------------------------------------------------------------------------------------

fn with_frame(model: &Model, frame: &str, p: [f64; 6]) -> Model {
    let mut m = model.clone();
    for (field, v) in ["x", "y", "z", "roll", "pitch", "yaw"].iter().zip(p) {
        m = m.with_value(&format!("{frame}.{field}"), v).unwrap();
    }
    m
}

proptest! {
    #![proptest_config(config(96))]

    /// Setting `base.*` to a pose B maps every tool pose P₀ (base at identity) to B · P₀, and
    /// changing the base from B₁ to B₂ maps P₁ to B₂ · B₁⁻¹ · P₁.
    #[test]
    fn base_pose_moves_every_tool_pose_rigidly(case in case_s(4), b1 in pose6_s(), b2 in pose6_s()) {
        let mut model = Model::new("random", [0.0; 6], case.links.clone(), case.tool).unwrap();
        let p0: Vec<Pose> = case.qs.iter().map(|q| tool_pose(&model, model.values(), q).unwrap()).collect();
        model = with_frame(&model, "base", b1);
        let p1: Vec<Pose> = case.qs.iter().map(|q| tool_pose(&model, model.values(), q).unwrap()).collect();
        let built = Model::new("random", b1, case.links.clone(), case.tool).unwrap();
        model = with_frame(&model, "base", b2);
        let (m1, m2) = (xyzrpy(b1), xyzrpy(b2));
        let m21 = mul(&m2, &rigid_inv(&m1));
        for (k, q) in case.qs.iter().enumerate() {
            let e1 = mul(&m1, &m4_of(&p0[k]));
            let d1 = max_abs_diff(&m4_of(&p1[k]), &e1);
            prop_assert!(d1 <= FK_TOL, "base B1: pose off B1·P0 by {d1:e}");
            let pb = tool_pose(&built, built.values(), q).unwrap();
            prop_assert!(max_abs_diff(&m4_of(&pb), &m4_of(&p1[k])) <= FK_TOL, "with_value vs new() base");
            let p2 = tool_pose(&model, model.values(), q).unwrap();
            let d2 = max_abs_diff(&m4_of(&p2), &mul(&m21, &m4_of(&p1[k])));
            prop_assert!(d2 <= FK_TOL, "base B1 → B2: pose off B2·B1⁻¹·P1 by {d2:e}");
            let r2 = tool_pose(&model, model.values(), q).unwrap().translation;
            let e2 = origin(&mul(&m2, &m4_of(&p0[k])));
            prop_assert!((r2 - e2).norm() <= FK_TOL, "tool point {r2:?} vs {e2:?}");
        }
    }

    /// Likewise the tool frame: P = P_flange · T_tool.
    #[test]
    fn tool_pose_right_multiplies(case in case_s(3), t in pose6_s()) {
        let model = Model::new("random", case.base, case.links.clone(), [0.0; 6]).unwrap();
        let flange: Vec<Pose> = case.qs.iter().map(|q| tool_pose(&model, model.values(), q).unwrap()).collect();
        let model = with_frame(&model, "tool", t);
        for (q, f) in case.qs.iter().zip(&flange) {
            let p = tool_pose(&model, model.values(), q).unwrap();
            let d = max_abs_diff(&m4_of(&p), &mul(&m4_of(f), &xyzrpy(t)));
            prop_assert!(d <= FK_TOL, "tool frame: off by {d:e}");
        }
    }

    /// A Hayati link with β = 0 is the DH link with d = 0 and the same θ, a, α, anywhere in a
    /// chain: same poses, same Jacobian columns for every shared parameter, same joint Jacobian.
    #[test]
    fn hayati_beta_zero_equals_dh_d_zero(
        theta in ang_s(), a in len_s(), alpha in ang_s(),
        before in prop::collection::vec(geometry_s(), 0..3),
        after in prop::collection::vec(geometry_s(), 0..3),
        base in pose6_s(), tool in pose6_s(),
        raws in prop::collection::vec(prop::array::uniform7(-1.0..1.0f64), 1..4),
    ) {
        let named = |v: Vec<(JointType, LinkGeometry)>, p: &str| -> Vec<Link> {
            v.into_iter().enumerate().map(|(i, (joint, geometry))| Link { name: format!("{p}{i}"), joint, geometry, limits: None }).collect()
        };
        let (before, after) = (named(before, "b"), named(after, "c"));
        let build = |mid: Link| {
            let mut links = before.clone();
            links.push(mid);
            links.extend(after.iter().cloned());
            links
        };
        let lh = build(Link::hayati("mid", theta, a, alpha, 0.0));
        let ld = build(Link::dh("mid", JointType::Revolute, theta, 0.0, a, alpha));
        let mh = Model::new("h", base, lh.clone(), tool).unwrap();
        let md = Model::new("d", base, ld, tool).unwrap();
        prop_assert_eq!(mh.n_joints(), md.n_joints());
        for raw in &raws {
            let q = joints_from_raw(&lh, raw);
            let (ph, jh) = point_jacobian_matrix(&mh, &q).unwrap();
            let (pd, jd) = point_jacobian_matrix(&md, &q).unwrap();
            prop_assert!((ph - pd).norm() <= 1e-12);
            let (posh, jjh) = joint_jacobian(&mh, mh.values(), &q).unwrap();
            let (posd, jjd) = joint_jacobian(&md, md.values(), &q).unwrap();
            prop_assert!(max_abs_diff(&m4_of(&posh), &m4_of(&posd)) <= 1e-12);
            prop_assert!((jjh - jjd).abs().max() <= 1e-12);
            let mut shared = 0;
            for (i, p) in mh.parameters().iter().enumerate() {
                if p.name == "mid.beta" {
                    continue;
                }
                let k = md.param_index(&p.name).unwrap();
                shared += 1;
                for r in 0..3 {
                    prop_assert!((jh[(r, i)] - jd[(r, k)]).abs() <= 1e-12, "column `{}`", p.name);
                }
            }
            prop_assert_eq!(shared, md.n_params() - 1, "all but mid.d / mid.beta are shared");
        }
    }

    /// Batch FK equals one configuration at a time.
    #[test]
    fn batch_equals_single(case in case_s(16)) {
        let model = case.model();
        let flat: Vec<f64> = case.qs.concat();
        let poses = batch::tool_poses(&model, model.values(), &flat, case.qs.len()).map_err(fail)?;
        prop_assert_eq!(poses.len(), case.qs.len());
        let all: Vec<usize> = (0..model.n_params()).collect();
        let jacobians = batch::point_jacobians(&model, model.values(), &flat, case.qs.len(), &all).map_err(fail)?;
        let normals: Vec<Vector3<f64>> = (0..case.qs.len()).map(|k| Vector3::new(1.0, k as f64, -0.5).normalize()).collect();
        let rows = batch::projected_jacobians(&model, model.values(), &flat, case.qs.len(), &normals, &all).map_err(fail)?;
        let n = model.n_params();
        for (k, q) in case.qs.iter().enumerate() {
            let p = tool_pose(&model, model.values(), q).map_err(fail)?;
            prop_assert!(max_abs_diff(&m4_of(&poses[k]), &m4_of(&p)) <= 1e-14, "pose {k}");
            let (_, jac) = point_jacobian_matrix(&model, q).map_err(fail)?;
            for (i, &v) in jacobians[3 * n * k..3 * n * (k + 1)].iter().enumerate() {
                prop_assert_eq!(v, jac[(i / n, i % n)], "point Jacobian {}", k);
            }
            for i in 0..n {
                let expect = normals[k].dot(&jac.column(i));
                prop_assert!((rows[n * k + i] - expect).abs() <= 1e-14, "projected row {k}, column {i}");
            }
        }
    }
}

/// A batch large enough for rayon to split it (more than 1024 rows per chunk).
#[test]
fn large_batch_equals_single() {
    let model = puma560(PumaOptions::default()).unwrap();
    let mut rng = Rng(42);
    let n = 5000;
    let flat: Vec<f64> = (0..6 * n).map(|_| rng.uniform(-PI, PI)).collect();
    let poses = batch::tool_poses(&model, model.values(), &flat, n).unwrap();
    assert_eq!(poses.len(), n);
    for (k, q) in flat.chunks(6).enumerate() {
        let p = tool_pose(&model, model.values(), q).unwrap();
        assert!(max_abs_diff(&m4_of(&poses[k]), &m4_of(&p)) <= 1e-14, "pose {k}");
    }
    assert!(batch::tool_poses(&model, model.values(), &[], 0).unwrap().is_empty());
}

// ----------------------------------------------------------------------------------------------
// Bad input: typed errors, no panic.
// ----------------------------------------------------------------------------------------------

#[test]
fn zero_length_or_non_finite_joint_axis_is_a_model_error() {
    for joint in [JointType::Revolute, JointType::Prismatic] {
        for axis in [[0.0, 0.0, 0.0], [1e-12, 0.0, 0.0], [f64::NAN, 0.0, 1.0], [f64::INFINITY, 0.0, 0.0]] {
            let link = Link::frame("j", joint, [0.1, 0.0, 0.0], [0.0; 3], axis);
            let r = Model::new("bad", [0.0; 6], vec![link], [0.0; 6]);
            match r {
                Err(Error::Model(msg)) => assert!(msg.contains('j'), "message names the link: {msg}"),
                other => panic!("{joint:?} axis {axis:?}: expected Error::Model, got {other:?}"),
            }
        }
    }
}

#[test]
fn non_finite_parameters_are_rejected() {
    // In the link description.
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let r = Model::new("bad", [0.0; 6], vec![Link::dh("l1", JointType::Revolute, 0.0, bad, 0.1, 0.0)], [0.0; 6]);
        match r {
            Err(Error::NonFinite { what, .. }) => assert!(what.contains("l1.d"), "{what}"),
            other => panic!("expected Error::NonFinite, got {other:?}"),
        }
        let r =
            Model::new("bad", [0.0, 0.0, bad, 0.0, 0.0, 0.0], vec![Link::hayati("l1", 0.0, 0.1, 0.0, 0.0)], [0.0; 6]);
        assert!(matches!(r, Err(Error::NonFinite { .. })), "{r:?}");
        let r = Model::new("bad", [0.0; 6], vec![Link::hayati("l1", 0.0, 0.1, 0.0, bad)], [0.0; 6]);
        assert!(matches!(r, Err(Error::NonFinite { .. })), "{r:?}");
    }
    // Through the derived models.
    let model = puma560(PumaOptions::default()).unwrap();
    assert!(matches!(model.with_value("link3.d", f64::NAN), Err(Error::NonFinite { .. })));
    assert!(matches!(model.with_value("tool.yaw", f64::INFINITY), Err(Error::NonFinite { .. })));
    let mut v = model.values().to_vec();
    v[0] = 0.5;
    v[7] = f64::NAN;
    match model.with_values(&v) {
        Err(Error::NonFinite { what, value }) => {
            assert!(value.is_nan());
            assert!(what.contains(&model.parameters()[7].name), "{what}");
        }
        other => panic!("expected Error::NonFinite, got {other:?}"),
    }
    assert!(matches!(model.with_values(&v[..5]), Err(Error::Data(_))), "wrong number of values");
}

#[test]
fn unknown_parameter_names_are_rejected() {
    let model = puma560(PumaOptions::default()).unwrap();
    for name in ["link7.d", "link2.d", "base.q", "", "link1.theta "] {
        assert!(
            matches!(model.with_value(name, 0.1), Err(Error::UnknownParameter(n)) if n == name),
            "with_value `{name}`"
        );
        assert!(matches!(model.value(name), Err(Error::UnknownParameter(_))), "value `{name}`");
        assert!(matches!(model.param_index(name), Err(Error::UnknownParameter(_))), "param_index `{name}`");
    }
    for pats in [&["nope*"][..], &["link1.*", "linkx.*"], &["base.roll", "tool.rol"]] {
        match model.select(pats) {
            Err(Error::UnknownParameter(p)) => assert!(pats.contains(&p.as_str()), "{p}"),
            other => panic!("select {pats:?}: expected UnknownParameter, got {other:?}"),
        }
        assert!(matches!(model.with_free(pats, true), Err(Error::UnknownParameter(_))));
        assert!(matches!(model.with_free_only(pats), Err(Error::UnknownParameter(_))));
    }
    // The valid forms work.
    assert_eq!(model.select(&["base.*"]).unwrap().len(), 6);
    assert_eq!(model.select(&["link*.theta", "link1.theta"]).unwrap().len(), 7);
    assert_eq!(model.select(&["*"]).unwrap().len(), model.n_params());
}

#[test]
fn bad_joint_vectors_are_rejected() {
    let model = puma560(PumaOptions::default()).unwrap();
    for q in [&[0.0; 5][..], &[0.0; 7], &[]] {
        let got = q.len();
        let jc =
            |r: Result<(), Error>| matches!(r, Err(Error::JointCount { index: 0, expected: 6, got: g }) if g == got);
        assert!(jc(tool_pose(&model, model.values(), q).map(drop)), "tool_pose, {got} values");
        assert!(jc(tool_pose(&model, model.values(), q).map(|p| p.translation).map(drop)), "tool_point, {got} values");
        assert!(jc(point_jacobian_matrix(&model, q).map(drop)), "point_jacobian, {got} values");
        assert!(jc(joint_jacobian(&model, model.values(), q).map(drop)), "joint_jacobian, {got} values");
        assert!(jc(model.check_joints(0, q)));
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let q = [0.1, 0.2, bad, 0.3, 0.4, 0.5];
        let nf = |r: Result<(), Error>| match r {
            Err(Error::NonFinite { what, .. }) => what.contains("link3"),
            _ => false,
        };
        assert!(nf(tool_pose(&model, model.values(), &q).map(drop)), "tool_pose");
        assert!(nf(tool_pose(&model, model.values(), &q).map(|p| p.translation).map(drop)), "tool_point");
        assert!(nf(point_jacobian_matrix(&model, &q).map(drop)), "point_jacobian");
        assert!(nf(joint_jacobian(&model, model.values(), &q).map(drop)), "joint_jacobian");
        // Batches: a bad row is reported with its index; ragged input is a data error.
        let mut flat = vec![0.0; 6 * 4];
        flat[3 * 6 + 2] = bad;
        match batch::tool_poses(&model, model.values(), &flat, 4) {
            Err(Error::NonFinite { what, .. }) => assert!(what.contains("link3") && what.contains('3'), "{what}"),
            other => panic!("expected NonFinite, got {other:?}"),
        }
        assert!(matches!(batch::point_jacobians(&model, model.values(), &flat, 4, &[0]), Err(Error::NonFinite { .. })));
        assert!(matches!(
            batch::projected_jacobians(&model, model.values(), &flat, 4, &[Vector3::z()], &[0]),
            Err(Error::NonFinite { .. })
        ));
    }
    assert!(matches!(batch::tool_poses(&model, model.values(), &[0.0; 13], 2), Err(Error::Data(_))));
    assert!(matches!(batch::tool_poses(&model, model.values(), &[0.0; 5], 1), Err(Error::Data(_))));
    assert!(
        matches!(
            batch::point_jacobians(&model, model.values(), &[0.0; 6], 1, &[model.n_params()]),
            Err(Error::Data(_))
        ),
        "column beyond the parameters"
    );
    let two = [Vector3::z(); 2];
    assert!(
        matches!(batch::projected_jacobians(&model, model.values(), &[0.0; 18], 3, &two, &[0]), Err(Error::Data(_))),
        "two directions for three rows"
    );
    let nan = [Vector3::new(0.0, f64::NAN, 1.0)];
    assert!(
        matches!(batch::projected_jacobians(&model, model.values(), &[0.0; 6], 1, &nan, &[0]), Err(Error::Data(_))),
        "non-finite direction"
    );
}

#[test]
fn other_malformed_models_are_rejected() {
    let r = |links: Vec<Link>| Model::new("bad", [0.0; 6], links, [0.0; 6]);
    // Hayati is revolute only.
    let mut h = Link::hayati("h", 0.0, 0.1, 0.0, 0.0);
    h.joint = JointType::Prismatic;
    assert!(matches!(r(vec![h]), Err(Error::Model(_))));
    // Duplicate and reserved names, bad characters.
    let l = |n: &str| Link::dh(n, JointType::Revolute, 0.0, 0.0, 0.1, 0.0);
    assert!(matches!(r(vec![l("a"), l("a")]), Err(Error::Model(_))));
    assert!(matches!(r(vec![l("base")]), Err(Error::Model(_))));
    assert!(matches!(r(vec![l("tool")]), Err(Error::Model(_))));
    for n in ["", "a.b", "a*", "a b"] {
        assert!(matches!(r(vec![l(n)]), Err(Error::Model(_))), "name `{n}`");
    }
    // Limits that are not an interval.
    assert!(matches!(r(vec![l("a").with_limits(1.0, -1.0)]), Err(Error::Model(_))));
    assert!(matches!(r(vec![l("a").with_limits(f64::NAN, 1.0)]), Err(Error::Model(_))));
}

// ----------------------------------------------------------------------------------------------
// SCARA (RRP).
// ----------------------------------------------------------------------------------------------

/// DH table of `scara_rrp()`: link1 (θ=q1, d=0.40, a=0.35, α=0), link2 (θ=q2, d=0, a=0.30,
/// α=180°), link3 (prismatic, d=0.10+q3, a=0, α=0). Written out:
/// x = 0.35 cos q1 + 0.30 cos(q1+q2), y = 0.35 sin q1 + 0.30 sin(q1+q2), z = 0.40 − (0.10 + q3)
/// (the α = 180° flips z down), R = Rz(q1+q2) Rx(180°) = [[c, s, 0], [s, −c, 0], [0, 0, −1]].
#[test]
fn scara_matches_closed_form() {
    let model = scara_rrp().unwrap();
    assert_eq!(model.n_joints(), 3);
    assert_eq!(model.joints()[2].kind, JointType::Prismatic);
    let mut free: Vec<&str> = model.free_indices().iter().map(|&i| model.parameters()[i].name.as_str()).collect();
    free.sort_unstable();
    assert_eq!(free, ["link1.theta", "link2.theta", "link3.d"]);
    let configs = [[0.0, 0.0, 0.0], [FRAC_PI_2, 0.0, 0.1], [0.3, -1.2, 0.25], [-2.5, 2.0, 0.05], [1.0, 1.0, 0.35]];
    // Hand value at q = 0: (0.35 + 0.30, 0, 0.40 − 0.10) = (0.65, 0, 0.30).
    let r0 = tool_pose(&model, model.values(), &configs[0]).unwrap().translation;
    assert!((r0 - Vector3::new(0.65, 0.0, 0.30)).norm() < 1e-12, "{r0:?}");
    for q in configs {
        let (c1, s1) = (q[0].cos(), q[0].sin());
        let (c12, s12) = ((q[0] + q[1]).cos(), (q[0] + q[1]).sin());
        let expect = Vector3::new(0.35 * c1 + 0.30 * c12, 0.35 * s1 + 0.30 * s12, 0.30 - q[2]);
        let pose = tool_pose(&model, model.values(), &q).unwrap();
        assert!((pose.translation - expect).norm() < 1e-12, "q = {q:?}: {:?} vs {expect:?}", pose.translation);
        let rot = [[c12, s12, 0.0], [s12, -c12, 0.0], [0.0, 0.0, -1.0]];
        for i in 0..3 {
            for j in 0..3 {
                assert!((pose.rotation[(i, j)] - rot[i][j]).abs() < 1e-12, "q = {q:?}: R = {}", pose.rotation);
            }
        }
        // Joint Jacobian by hand: ∂/∂q1, ∂/∂q2 in the x-y plane about +z, ∂/∂q3 = −z.
        let (_, jj) = joint_jacobian(&model, model.values(), &q).unwrap();
        let expect_j = [
            [-0.35 * s1 - 0.30 * s12, -0.30 * s12, 0.0],
            [0.35 * c1 + 0.30 * c12, 0.30 * c12, 0.0],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        for i in 0..6 {
            for j in 0..3 {
                assert!((jj[(i, j)] - expect_j[i][j]).abs() < 1e-12, "q = {q:?}: joint Jacobian\n{jj}");
            }
        }
        check_param_jacobian(&model, &q).unwrap();
    }
}

/// The batched column selection equals the full Jacobian's chosen columns, in the given order.
#[test]
fn selected_columns_equal_the_full_jacobians_columns() {
    let model = planecal_core::model::puma560(planecal_core::model::PumaOptions::default()).unwrap();
    let values = model.values();
    let mut ws = Workspace::new(&model);
    let cols = [30usize, 2, 17, 5, 39];
    for q in [[0.1, -0.4, 0.9, 0.2, 0.7, -1.1], [1.2, -2.9, 0.3, -0.5, 0.4, 2.0]] {
        point_jacobian(&model, values, &mut ws, &q);
        let some = batch::point_jacobians(&model, values, &q, 1, &cols).unwrap();
        for (j, &c) in cols.iter().enumerate() {
            for a in 0..3 {
                assert_eq!(some[a * cols.len() + j], ws.row(a)[c]);
            }
        }
    }
}

/// A `Workspace` carries a model compiled for one parameter vector; handing it to another model
/// with the same parameter count and values (here: one joint axis reversed, as in a sign
/// diagnostic) must recompile, not reuse the first model's axes.
#[test]
fn a_workspace_reused_across_models_follows_the_model() {
    let (base, mut links, tool) = every_kind_chain();
    let first = Model::new("first", base, links.clone(), tool).unwrap();
    if let LinkGeometry::Frame { axis, .. } = &mut links[3].geometry {
        *axis = [-axis[0], -axis[1], -axis[2]];
    }
    let second = Model::new("second", base, links, tool).unwrap();
    assert_eq!(first.n_params(), second.n_params());
    let (values, q) = (first.values(), [0.3, 0.05, -0.4, 0.7, 0.02, -0.2]);
    assert_eq!(values, second.values());
    let mut ws = Workspace::new(&first);
    let tip_first = point_jacobian(&first, values, &mut ws, &q);
    let tip = point_jacobian(&second, values, &mut ws, &q);
    let jac: Vec<f64> = (0..second.n_params()).flat_map(|k| [ws.row(0)[k], ws.row(1)[k], ws.row(2)[k]]).collect();
    let (tip_fresh, jac_fresh) = point_jacobian_matrix(&second, &q).unwrap();
    assert!((tip_first - tip).norm() > 1e-3, "the reversed axis must move the tool for this test to bite");
    assert!((tip - tip_fresh).norm() < 1e-14);
    assert!(
        jac.iter().zip(jac_fresh.as_slice()).all(|(a, b)| (a - b).abs() < 1e-14),
        "stale Jacobian from the other model"
    );
    // Clones share the structure: equal models, and the scratch stays valid for both.
    assert_eq!(second.clone(), second);
}
