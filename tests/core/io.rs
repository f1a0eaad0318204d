//! File I/O: URDF import and export, the TOML/JSON model file, and their error messages.

// The MATE values (1.5708, 3.14159) are the file's own, not approximations of π to fix.
#![allow(clippy::approx_constant)]

use planecal_core::kinematics::tool_pose;
use std::f64::consts::{FRAC_PI_2, PI};
use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Rotation3, Vector3};
use planecal_core::io::{
    TOOL_LINK, assemble, export_urdf, load_data, load_model_file, load_planes_file, load_urdf, model_from_json_str,
    model_from_toml_str, model_to_json_string, model_to_toml_string, planes_from_toml_str, point_log_from_str,
    rpy_to_rotation, save_model_file, touch_log_from_str, urdf_from_str,
};
use planecal_core::model::{PumaOptions, puma560, scara_rrp};
use planecal_core::simulate::{PAPER_STUDY, Scenario};
use planecal_core::{Error, JointType, Model, ParamKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const DEG: f64 = PI / 180.0;

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(rel)
}

fn mate_path() -> PathBuf {
    data("mate/mate.urdf")
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planecal-tests-io-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The fields of an `Error::Input`, or a panic naming what came instead.
#[track_caller]
fn input(e: Error) -> (PathBuf, usize, String, String) {
    match e {
        Error::Input { path, line, field, message } => (path, line, field, message),
        other => panic!("expected an Input error, got {other:?}"),
    }
}

#[track_caller]
fn input_err<T: std::fmt::Debug>(r: planecal_core::Result<T>) -> (PathBuf, usize, String, String) {
    input(r.expect_err("expected an error"))
}

fn random_q(rng: &mut ChaCha8Rng, model: &Model) -> Vec<f64> {
    model
        .joints()
        .iter()
        .map(|j| match j.kind {
            JointType::Prismatic => rng.random_range(-0.2..0.2),
            _ => rng.random_range(-PI..PI),
        })
        .collect()
}

/// `model` with every parameter perturbed: lengths by ±`len` m, angles by ±`ang` rad.
fn perturbed(model: &Model, rng: &mut ChaCha8Rng, len: f64, ang: f64) -> Model {
    let values: Vec<f64> = model
        .parameters()
        .iter()
        .map(|p| {
            p.value
                + match p.kind {
                    ParamKind::Length => rng.random_range(-len..len),
                    ParamKind::Angle => rng.random_range(-ang..ang),
                }
        })
        .collect();
    model.with_values(&values).unwrap()
}

fn max_abs(m: &Matrix3<f64>) -> f64 {
    m.abs().max()
}

// ---------------------------------------------------------------------------------------------
// A hand-written URDF whose forward kinematics is derived by hand.

/// world --j1 (continuous, z, at z=0.5)--> l1 --j2 (revolute, roll 90°, x=0.1)--> l2
/// --j3 (prismatic along x, x=0.3)--> l3 --flange (fixed)--> flange. Plus a branch, a
/// transmission, comments and a `<limit>` without velocity.
const HAND: &str = r#"<?xml version="1.0"?>
<!-- A 3-joint test arm. <joint name="in_comment"> must be ignored. -->
<robot name="hand_arm">
  <link name="world"/>
  <link name="l1"/>
  <link name="l2"/>
  <link name="l3"/>
  <link name="flange"/>
  <link name="camera"/>
  <joint name="j1" type="continuous">
    <parent link="world"/>
    <child link="l1"/>
    <origin xyz="0 0 0.5" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="l1"/>
    <child link="l2"/>
    <origin xyz="0.1 0 0" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2" upper="2" effort="10"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="l2"/>
    <child link="l3"/>
    <origin xyz="0.3 0 0"/>
    <axis xyz="2 0 0"/>
    <limit lower="0" upper="0.2" effort="10" velocity="1"/>
  </joint>
  <joint name="flange.joint" type="fixed">
    <parent link="l3"/>
    <child link="flange"/>
    <origin xyz="0 0 0.01" rpy="0 0.5 0"/>
  </joint>
  <joint name="camera_joint" type="fixed">
    <parent link="l1"/>
    <child link="camera"/>
    <origin xyz="0 0.2 0"/>
  </joint>
  <transmission name="t1">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>
  </transmission>
</robot>
"#;

fn hand_point(q: &[f64], tool: [f64; 3]) -> Vector3<f64> {
    // Tool point in l3: (tx + q3, ty, tz) with the prismatic axis along x.
    let (s1, c1) = q[0].sin_cos();
    let (s2, c2) = q[1].sin_cos();
    let p3 = Vector3::new(0.3 + q[2] + tool[0], tool[1], tool[2]);
    // Rz(q2): in l1's rolled frame.
    let p2 = Vector3::new(c2 * p3.x - s2 * p3.y, s2 * p3.x + c2 * p3.y, p3.z);
    // Rx(90°): (x, y, z) -> (x, -z, y); then the 0.1 offset along x.
    let p1 = Vector3::new(0.1 + p2.x, -p2.z, p2.y);
    Vector3::new(c1 * p1.x - s1 * p1.y, s1 * p1.x + c1 * p1.y, 0.5 + p1.z)
}

#[test]
fn hand_written_urdf_matches_hand_derived_fk() {
    let tool = [0.02, -0.01, 0.05];
    let m = urdf_from_str(HAND, "hand.urdf", "world", "l3", tool).unwrap();
    assert_eq!(m.name(), "hand_arm");
    assert_eq!(m.n_joints(), 3);
    let names: Vec<_> = m.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["j1", "j2", "j3"]);
    let kinds: Vec<_> = m.joints().iter().map(|j| j.kind).collect();
    assert_eq!(kinds, [JointType::Revolute, JointType::Revolute, JointType::Prismatic]);
    assert_eq!(m.joints()[0].limits, (f64::NEG_INFINITY, f64::INFINITY), "continuous → unlimited");
    assert_eq!(m.joints()[1].limits, (-2.0, 2.0), "limit without velocity is accepted");
    assert_eq!(m.joints()[2].limits, (0.0, 0.2));
    let free: Vec<_> = m.free_indices().into_iter().map(|i| m.parameters()[i].name.clone()).collect();
    assert_eq!(free, ["j1.offset", "j2.offset", "j3.offset"]);
    assert_eq!(m.value("tool.y").unwrap(), -0.01);
    assert_eq!(m.value("base.z").unwrap(), 0.0);

    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..50 {
        let q = random_q(&mut rng, &m);
        let got = tool_pose(&m, m.values(), &q).unwrap().translation;
        let want = hand_point(&q, tool);
        assert!((got - want).norm() < 1e-14, "q {q:?}: {got} vs {want}");
    }

    // The fixed flange joint becomes a fixed frame link named after the sanitized joint name.
    let f = urdf_from_str(HAND, "hand.urdf", "world", "flange", [0.0; 3]).unwrap();
    assert_eq!(f.n_joints(), 3);
    assert!(f.segments().iter().any(|s| s.name == "flange_joint" && s.link.joint == JointType::Fixed));
    assert!(f.param_index("flange_joint.offset").is_err(), "fixed joints have no offset");
    let q = [0.3, -0.4, 0.1];
    let want = tool_pose(&f, f.values(), &q).unwrap();
    let flange_origin = Vector3::new(0.0, 0.0, 0.01);
    let l3 = tool_pose(&m, m.values(), &q).unwrap(); // tool point of `m` is not zero: rebuild with zero tool
    let m0 = urdf_from_str(HAND, "hand.urdf", "world", "l3", [0.0; 3]).unwrap();
    let l3_0 = tool_pose(&m0, m0.values(), &q).unwrap();
    assert!((want.translation - l3_0.transform_point(&flange_origin)).norm() < 1e-14);
    let r_flange = l3_0.rotation * Rotation3::from_axis_angle(&Vector3::y_axis(), 0.5).into_inner();
    assert!(max_abs(&(want.rotation - r_flange)) < 1e-14);
    assert!((l3.translation - hand_point(&q, tool)).norm() < 1e-14);
}

// ---------------------------------------------------------------------------------------------
// The MATE arm (FIGAROH, Apache-2.0; see tests/data/mate/NOTICE.md).

/// Independent URDF FK of the MATE chain Base → end_effector (values copied from mate.urdf).
fn mate_fk(q: [f64; 3]) -> Vector3<f64> {
    let rz = |a: f64| Rotation3::from_axis_angle(&Vector3::z_axis(), a).into_inner();
    let rx = |a: f64| Rotation3::from_axis_angle(&Vector3::x_axis(), a).into_inner();
    let steps: [(Vector3<f64>, Matrix3<f64>); 7] = [
        (Vector3::new(0.0, 0.0, 0.1065), rz(1.5708) * rz(q[0])),
        (Vector3::zeros(), rx(-1.5708)),
        (Vector3::new(0.0, 0.0, -0.0855), rz(-1.5708) * rz(q[1])),
        (Vector3::new(0.220, 0.0, 0.0), rz(1.5708) * rz(q[2])),
        (Vector3::zeros(), rx(1.5708)),
        (Vector3::new(0.0, 0.0, 0.200), Matrix3::identity()),
        (Vector3::new(0.0, 0.0, 0.0615), rz(-1.5708)),
    ];
    let (mut r, mut p) = (Matrix3::identity(), Vector3::zeros());
    for (t, rot) in steps {
        p += r * t;
        r *= rot;
    }
    p
}

#[test]
fn mate_urdf_loads_with_sensible_fk() {
    let m = load_urdf(&mate_path(), "Base", "end_effector", [0.0; 3]).unwrap();
    assert_eq!(m.name(), "robot_mate");
    let names: Vec<_> = m.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["q_1", "q_2", "q_3"]);
    assert_eq!(m.joints()[0].limits, (-3.14159, 3.14159));
    assert_eq!(m.joints()[1].limits, (-1.57, 1.57));
    assert_eq!(m.joints()[2].limits, (-1.6, 1.6));
    let links: Vec<_> = m.segments().iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        links,
        ["base", "q_1", "q_2_intermediary", "q_2", "q_3", "q_4_tool_intermediary", "q_4_tool", "q_5", "tool"]
    );
    assert_eq!(m.free_indices().len(), 3);

    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..20 {
        let q = random_q(&mut rng, &m);
        let got = tool_pose(&m, m.values(), &q).unwrap().translation;
        let want = mate_fk([q[0], q[1], q[2]]);
        assert!((got - want).norm() < 1e-14, "{got} vs {want}");
    }
    // Reach: base height 0.1065, arm 0.22 + 0.2615: the tool stays within that sphere.
    let p0 = tool_pose(&m, m.values(), &[0.0; 3]).unwrap().translation;
    assert!((p0 - mate_fk([0.0; 3])).norm() < 1e-15);
    assert!((p0 - Vector3::new(0.0, 0.0, 0.1065)).norm() <= 0.0855 + 0.22 + 0.2615 + 1e-12);

    // The measured touches on the plane z = -0.004 (data outside the project; skip if absent).
    // Only this file of the three fits the nominal model's base frame: the x and y touches
    // spread by centimetres along their normals (Pinocchio gives the same FK).
    let csv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/mate_planes/10_points_z.csv");
    if let Ok(text) = std::fs::read_to_string(&csv) {
        let zs: Vec<f64> = text
            .lines()
            .skip(1)
            .map(|l| {
                let v: Vec<f64> = l.split(',').map(|s| s.trim().parse().unwrap()).collect();
                tool_pose(&m, m.values(), &[v[1] * DEG, v[2] * DEG, v[3] * DEG]).unwrap().translation.z
            })
            .collect();
        let mean = zs.iter().sum::<f64>() / zs.len() as f64;
        let spread = zs.iter().map(|z| (z - mean).abs()).fold(0.0, f64::max);
        // Nominal model, real robot: the touches lie on a horizontal plane to a few mm, near z = -0.004.
        assert!((mean + 0.004).abs() < 0.03, "mean z {mean}");
        assert!(spread < 0.005, "spread {spread}");
    } else {
        eprintln!("skipping the MATE plane check: {} not found", csv.display());
    }
}

// ---------------------------------------------------------------------------------------------
// Export.

/// Exports a perturbed model, loads it back twice (tip + tool point, and the added tool link)
/// and compares forward kinematics at random configurations.
fn check_export(text: &str, base: &str, tip: &str, tool: [f64; 3], seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let m = urdf_from_str(text, "in.urdf", base, tip, tool).unwrap();
    let m = perturbed(&m, &mut rng, 0.01, 0.05);
    let out = export_urdf(&m, text, "in.urdf", base, tip).unwrap();
    let t = [m.value("tool.x").unwrap(), m.value("tool.y").unwrap(), m.value("tool.z").unwrap()];
    let back = urdf_from_str(&out, "out.urdf", base, tip, t).unwrap();
    let back_tool = urdf_from_str(&out, "out.urdf", base, TOOL_LINK, [0.0; 3]).unwrap();
    assert_eq!(back.n_joints(), m.n_joints());
    for p in back.parameters() {
        if p.name.ends_with(".offset") {
            assert_eq!(p.value, 0.0, "offsets are folded into the origins");
        }
    }
    for _ in 0..30 {
        let q = random_q(&mut rng, &m);
        let want = tool_pose(&m, m.values(), &q).unwrap();
        let got = tool_pose(&back, back.values(), &q).unwrap().translation;
        assert!((got - want.translation).norm() < 1e-12, "{tip}: {got} vs {}", want.translation);
        let full = tool_pose(&back_tool, back_tool.values(), &q).unwrap();
        assert!((full.translation - want.translation).norm() < 1e-12);
        assert!(max_abs(&(full.rotation - want.rotation)) < 1e-12, "tool frame orientation");
    }
    // Joint limits survive.
    for (a, b) in back.joints().iter().zip(m.joints()) {
        assert_eq!(a.limits, b.limits);
    }
    out
}

#[test]
fn export_round_trip_hand_arm() {
    let out = check_export(HAND, "world", "l3", [0.02, -0.01, 0.05], 3);
    // Everything outside the chain's origins is kept: comments, branch, transmission.
    assert!(out.contains("<joint name=\"in_comment\">"));
    assert!(out.contains("<origin xyz=\"0 0.2 0\"/>"), "the camera branch is untouched");
    assert!(out.contains("SimpleTransmission"));
    assert!(out.contains("<limit lower=\"-2\" upper=\"2\" effort=\"10\"/>"), "no velocity added to the output");
    assert_eq!(out.matches("planecal_tool_joint").count(), 1);
    // j3 has no rpy in the input: the exported origin has both.
    let j3 = &out[out.find("<joint name=\"j3\"").unwrap()..];
    let j3 = &j3[..j3.find("</joint>").unwrap()];
    assert!(j3.contains("rpy=\""), "{j3}");

    // Through the fixed flange joint, and with the tool at the origin.
    check_export(HAND, "world", "flange", [0.0; 3], 4);
}

#[test]
fn export_round_trip_mate() {
    let text = std::fs::read_to_string(mate_path()).unwrap();
    let out = check_export(&text, "Base", "end_effector", [0.0, 0.0, 0.03], 5);
    assert!(out.contains("package://mate_description/meshes/Base.stl"));
    assert!(out.contains("<!-- Definition de q2 -->"));
}

#[test]
fn export_is_exact_without_calibration_and_updates_its_tool_in_place() {
    let text = std::fs::read_to_string(mate_path()).unwrap();
    let m = urdf_from_str(&text, "mate.urdf", "Base", "end_effector", [0.01, 0.0, 0.02]).unwrap();
    let out = export_urdf(&m, &text, "mate.urdf", "Base", "end_effector").unwrap();
    // Loading the export and exporting it again updates the tool joint instead of adding one.
    let again = urdf_from_str(&out, "out.urdf", "Base", "end_effector", [0.05, 0.0, 0.0]).unwrap();
    let again = again.with_value("q_2.offset", 0.01).unwrap();
    let out2 = export_urdf(&again, &out, "out.urdf", "Base", "end_effector").unwrap();
    assert_eq!(out2.matches("<link name=\"planecal_tool\"/>").count(), 1);
    assert_eq!(out2.matches("name=\"planecal_tool_joint\"").count(), 1);
    let back = urdf_from_str(&out2, "out2.urdf", "Base", TOOL_LINK, [0.0; 3]).unwrap();
    for q in [[0.1, 0.2, 0.3], [-1.0, 0.5, 1.2]] {
        assert!(
            (tool_pose(&back, back.values(), &q).unwrap().translation
                - tool_pose(&again, again.values(), &q).unwrap().translation)
                .norm()
                < 1e-12
        );
    }
    // The unchanged joints keep their values exactly.
    let back2 = urdf_from_str(&out, "out.urdf", "Base", "end_effector", [0.01, 0.0, 0.02]).unwrap();
    assert_eq!(back2.values(), m.values());
}

/// Joints at pitch = ±90° (like the UR arms) with offsets about the same axis: the re-extracted
/// rpy sits at gimbal lock.
#[test]
fn export_near_gimbal_lock() {
    let text = r#"<robot name="gimbal">
  <link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.1 0" rpy="0 1.5707963267948966 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0.2 0 0.4" rpy="0.3 -1.5707963267948966 0.2"/><axis xyz="0 0 1"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/></joint>
  <joint name="j3" type="revolute"><parent link="c"/><child link="d"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-6.3" upper="6.3" effort="1" velocity="1"/></joint>
</robot>"#;
    // No perturbation of the angles other than the offsets: j1's product stays at pitch ±π/2 ± offset.
    let mut m = urdf_from_str(text, "g.urdf", "a", "d", [0.0, 0.0, 0.1]).unwrap();
    for (name, v) in [("j1.offset", 1e-9), ("j3.offset", FRAC_PI_2), ("base.yaw", 0.3), ("j2.offset", -0.7)] {
        m = m.with_value(name, v).unwrap();
    }
    let out = export_urdf(&m, text, "g.urdf", "a", "d").unwrap();
    let back = urdf_from_str(&out, "o.urdf", "a", "d", [0.0, 0.0, 0.1]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    for _ in 0..30 {
        let q = random_q(&mut rng, &m);
        assert!(
            (tool_pose(&back, back.values(), &q).unwrap().translation
                - tool_pose(&m, m.values(), &q).unwrap().translation)
                .norm()
                < 1e-12
        );
    }
    check_export(text, "a", "d", [0.0, 0.0, 0.1], 7);
}

#[test]
fn export_rejects_a_model_of_another_chain() {
    let text = std::fs::read_to_string(mate_path()).unwrap();
    let puma = puma560(PumaOptions::default()).unwrap();
    let (path, line, field, msg) = input_err(export_urdf(&puma, &text, "mate.urdf", "Base", "end_effector"));
    assert_eq!(path, PathBuf::from("mate.urdf"));
    assert_eq!(line, line_of(&text, "<joint name=\"q_1\""));
    assert_eq!(field, "joint `q_1`");
    assert!(msg.contains("puma560") && msg.contains("`link0`"), "{msg}");
    let (_, _, field, msg) = input_err(export_urdf(&puma, &text, "mate.urdf", "Base", "upper_arm"));
    assert_eq!(field, "model");
    assert!(msg.contains("7 links") && msg.contains("4 joints"), "{msg}");
    let hand = urdf_from_str(HAND, "hand.urdf", "world", "l3", [0.0; 3]).unwrap();
    let (_, line, field, msg) = input_err(export_urdf(&hand, &text, "mate.urdf", "Base", "lower_arm"));
    assert!(line > 0 && field.contains("q_1") && msg.contains("does not match"), "{line} {field} {msg}");
}

// ---------------------------------------------------------------------------------------------
// Bad URDF input: clear Input errors, no panics.

fn hand_with(old: &str, new: &str) -> String {
    assert!(HAND.contains(old), "{old}");
    HAND.replacen(old, new, 1)
}

fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap()].matches('\n').count() + 1
}

#[test]
fn urdf_errors_are_clear() {
    let load = |t: &str, base: &str, tip: &str| urdf_from_str(t, "arm.urdf", base, tip, [0.0; 3]);

    // xacro.
    let x = "<robot name=\"r\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">\n  <xacro:macro name=\"m\"/>\n</robot>";
    let (path, line, _, msg) = input_err(load(x, "a", "b"));
    assert_eq!(path, PathBuf::from("arm.urdf"));
    assert_eq!(line, 2);
    assert!(msg.contains("xacro is not supported: run `xacro` first"), "{msg}");
    let x = hand_with("<origin xyz=\"0.3 0 0\"/>", "<origin xyz=\"${len} 0 0\"/>");
    let (_, line, _, msg) = input_err(load(&x, "world", "l3"));
    assert_eq!(line, line_of(&x, "${len}"));
    assert!(msg.contains("xacro is not supported"), "{msg}");

    // Mimic joint in the chain (and accepted outside it).
    let mimic = hand_with(
        "<limit lower=\"0\" upper=\"0.2\"",
        "<mimic joint=\"j2\" multiplier=\"2\"/>\n    <limit lower=\"0\" upper=\"0.2\"",
    );
    let (_, line, field, msg) = input_err(load(&mimic, "world", "l3"));
    assert_eq!(line, line_of(&mimic, "<mimic"));
    assert!(field.contains("j3") && msg.contains("mimic") && msg.contains("`j2`"), "{field}: {msg}");
    assert!(load(&mimic, "world", "l2").is_ok(), "mimic outside the chain is fine");

    // Floating and planar joints in the chain.
    for kind in ["floating", "planar"] {
        let t = hand_with("name=\"j2\" type=\"revolute\"", &format!("name=\"j2\" type=\"{kind}\""));
        let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
        assert_eq!(line, line_of(&t, "name=\"j2\""));
        assert!(field.contains("j2") && msg.contains(kind), "{field}: {msg}");
        assert!(load(&t, "world", "l1").is_ok());
    }

    // Links that do not exist.
    let (_, _, field, msg) = input_err(load(HAND, "wrld", "l3"));
    assert_eq!(field, "base_link");
    assert!(msg.contains("`wrld` does not exist") && msg.contains("`world`"), "{msg}");
    let (_, _, field, msg) = input_err(load(HAND, "world", "l9"));
    assert_eq!(field, "tip_link");
    assert!(msg.contains("`l9` does not exist"), "{msg}");

    // Not a chain: siblings, and base/tip swapped.
    let (_, _, _, msg) = input_err(load(HAND, "camera", "l3"));
    assert!(msg.contains("do not form a chain") && msg.contains("not a descendant of `camera`"), "{msg}");
    let (_, line, _, msg) = input_err(load(HAND, "l3", "world"));
    assert!(msg.contains("swap them"), "{msg}");
    assert_eq!(line, line_of(HAND, "<link name=\"world\""));
    let (_, _, _, msg) = input_err(load(HAND, "l2", "l2"));
    assert!(msg.contains("same link"), "{msg}");
    let (_, _, _, msg) = input_err(load(HAND, "l3", "flange"));
    assert!(msg.contains("no moving joint"), "{msg}");

    // Bad numbers.
    let t = hand_with("<axis xyz=\"2 0 0\"/>", "<axis xyz=\"0 0 0\"/>");
    let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
    assert_eq!(line, line_of(&t, "<axis xyz=\"0 0 0\"/>"));
    assert!(field.contains("j3") && msg.contains("zero length"), "{field}: {msg}");
    let t = hand_with("lower=\"-2\" upper=\"2\"", "lower=\"2\" upper=\"-2\"");
    let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
    assert_eq!(line, line_of(&t, "lower=\"2\""));
    assert!(field.contains("j2") && msg.contains("not an interval"), "{field}: {msg}");
    let t = hand_with("<origin xyz=\"0.3 0 0\"/>", "<origin xyz=\"inf 0 0\"/>");
    let (_, _, _, msg) = input_err(load(&t, "world", "l3"));
    assert!(msg.contains("not finite"), "{msg}");
    let t = hand_with("<origin xyz=\"0.3 0 0\"/>", "<origin xyz=\"nan 0 0\"/>");
    let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
    assert_eq!((line, field.as_str()), (line_of(&t, "<origin xyz=\"nan"), "joint `j3` <origin> xyz"));
    assert!(msg.contains("`nan` is not a number") || msg.contains("which is not a number"), "{msg}");
    let (_, _, field, _) = input_err(urdf_from_str(HAND, "arm.urdf", "world", "l3", [f64::NAN, 0.0, 0.0]));
    assert_eq!(field, "tool_point");

    // Malformed XML and other roots.
    let t = hand_with("</joint>", "</jiont>");
    let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
    assert_eq!((line, field.as_str()), (line_of(&t, "</jiont>"), "xml"));
    assert!(msg.contains("does not match"), "{msg}");
    let (_, _, _, msg) = input_err(load("<sdf version=\"1.6\"><model/></sdf>", "a", "b"));
    assert!(msg.contains("<robot>"), "{msg}");
    let (_, _, _, msg) = input_err(load("", "a", "b"));
    assert!(msg.contains("not a URDF"), "{msg}");
    // A joint without a child, at its line.
    let t = hand_with("<child link=\"l2\"/>", "");
    let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
    assert_eq!((line, field.as_str()), (line_of(&t, "<joint name=\"j2\""), "joint `j2`"));
    assert!(msg.contains("no <child"), "{msg}");
    // A bad number anywhere is refused at its element, naming the joint and the attribute.
    let t = hand_with("lower=\"-2\"", "lower=\"-2\" velocity=\"fast\"");
    let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
    assert_eq!((line, field.as_str()), (line_of(&t, "velocity=\"fast\""), "joint `j2` <limit> velocity"));
    assert!(msg.contains("`fast` is not a number"), "{msg}");
    let t = hand_with("<robot name=\"hand_arm\">", "<robot name=\"hand_arm\" version=\"1.2\">").replacen(
        "lower=\"-2\"",
        "lower=\"x\"",
        1,
    );
    let (_, line, field, msg) = input_err(load(&t, "world", "l3"));
    assert_eq!((line, field.as_str()), (line_of(&t, "lower=\"x\""), "joint `j2` <limit> lower"), "{msg}");
    // A link that is the child of two joints.
    let t = hand_with("<child link=\"camera\"/>", "<child link=\"l2\"/>");
    let (_, _, _, msg) = input_err(load(&t, "world", "l3"));
    assert!(msg.contains("not a tree"), "{msg}");

    // The Display form names file and line.
    let e = load(&mimic, "world", "l3").unwrap_err().to_string();
    assert!(e.starts_with(&format!("arm.urdf:{}: joint `j3`", line_of(&mimic, "<mimic"))), "{e}");

    // Files: a missing file is an Io error naming it.
    match load_urdf(Path::new("/nonexistent/robot.urdf"), "a", "b", [0.0; 3]) {
        Err(Error::Io { path, .. }) => assert_eq!(path, PathBuf::from("/nonexistent/robot.urdf")),
        other => panic!("{other:?}"),
    }
}

/// The tool position of `m` at a few configurations, for comparing two loads of one chain.
fn tool_positions(m: &planecal_core::model::Model) -> Vec<Vector3<f64>> {
    (0..4)
        .map(|k| {
            let q: Vec<f64> = (0..m.n_joints()).map(|j| 0.3 * (k as f64 + 1.0) - 0.2 * j as f64).collect();
            planecal_core::kinematics::tool_pose(m, m.values(), &q).unwrap().translation
        })
        .collect()
}

/// Loads `text` (the hand arm with additions) to `tip` and checks it gives the hand arm's FK.
fn loads_like_hand(text: &str, tip: &str) {
    let got = urdf_from_str(text, "arm.urdf", "world", tip, [0.0; 3]).unwrap_or_else(|e| panic!("{e}"));
    let want = urdf_from_str(HAND, "arm.urdf", "world", tip, [0.0; 3]).unwrap();
    assert_eq!(tool_positions(&got), tool_positions(&want));
}

/// Files produced by xacro keep an `xmlns:xacro` declaration and comments that quote xacro
/// (`${…}`, `<xacro:…>`): they are plain URDF and load.
#[test]
fn urdf_generated_by_xacro_loads() {
    let t = hand_with(
        "<robot name=\"hand_arm\">",
        "<!-- =================================================================== -->\n<!-- |    This document was autogenerated by xacro from arm.urdf.xacro | -->\n<!-- ${prefix}arm with <xacro:include filename=\"$(find arm)/m.xacro\"/> -->\n<robot name=\"hand_arm\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
    );
    loads_like_hand(&t, "l3");
    // A ROS substitution left in a mesh file name is no xacro element: urdfdom reads it as a name.
    let t = hand_with(
        "<link name=\"camera\"/>",
        "<link name=\"camera\"><visual><geometry><mesh filename=\"$(find arm)/camera.stl\"/></geometry></visual></link>",
    );
    loads_like_hand(&t, "l3");
}

/// Actual xacro (an element in xacro's namespace under any prefix, an undeclared `xacro:`
/// prefix, a `${…}` expression in a value) means the file needs xacro first.
#[test]
fn urdf_with_xacro_elements_is_refused() {
    let load = |t: &str| urdf_from_str(t, "arm.urdf", "world", "l3", [0.0; 3]);
    let cases = [
        hand_with(
            "<robot name=\"hand_arm\">",
            "<robot name=\"hand_arm\" xmlns:x=\"http://www.ros.org/wiki/xacro\">\n  <x:property name=\"len\" value=\"0.3\"/>",
        ),
        hand_with("<link name=\"camera\"/>", "<xacro:include filename=\"camera.xacro\"/>"),
        hand_with("<origin xyz=\"0.3 0 0\"/>", "<origin xyz=\"${len} 0 0\"/>"),
    ];
    for (k, t) in cases.iter().enumerate() {
        let (path, line, _, msg) = input_err(load(t));
        assert_eq!(path, PathBuf::from("arm.urdf"));
        assert!(msg.contains("xacro is not supported: run `xacro` first"), "case {k}: {msg}");
        let needle = ["<x:property", "<xacro:include", "${len}"][k];
        assert_eq!(line, line_of(t, needle), "case {k}: {msg}");
    }
}

/// What planecal does not use cannot stop it: a `<texture>` without `filename` (urdfdom and
/// Pinocchio accept one), unknown tags and namespaced gazebo extensions.
#[test]
fn urdf_parts_planecal_does_not_use_do_not_stop_it() {
    let t = hand_with(
        "<link name=\"l2\"/>",
        "<link name=\"l2\"><visual><geometry><sphere radius=\"0.1\"/></geometry><material name=\"skin\"><texture/></material></visual></link>",
    )
    .replacen("</robot>", "  <material name=\"plain\"><texture/></material>\n  <gazebo reference=\"l2\"><sensor type=\"camera\"/></gazebo>\n</robot>", 1);
    loads_like_hand(&t, "l3");
}

/// A mimic joint is refused inside the chain, with the reason, and a chain that ends before it
/// loads, also when the mimic joint lies straight after the chain's tip.
#[test]
fn urdf_mimic_joints_are_refused_only_in_the_chain() {
    let t = hand_with(
        "</robot>",
        "  <link name=\"finger\"/>\n  <joint name=\"finger_joint\" type=\"prismatic\">\n    <parent link=\"flange\"/>\n    <child link=\"finger\"/>\n    <axis xyz=\"0 1 0\"/>\n    <limit lower=\"0\" upper=\"0.04\" effort=\"20\" velocity=\"0.2\"/>\n    <mimic joint=\"j3\" multiplier=\"1\" offset=\"0\"/>\n  </joint>\n</robot>",
    );
    loads_like_hand(&t, "flange");
    loads_like_hand(&t, "l3");
    let (_, line, field, msg) = input_err(urdf_from_str(&t, "arm.urdf", "world", "finger", [0.0; 3]));
    assert_eq!(line, line_of(&t, "<mimic joint=\"j3\""));
    assert!(field.contains("finger_joint") && msg.contains("mimic") && msg.contains("`j3`"), "{field}: {msg}");
}

#[test]
fn joint_names_are_sanitized() {
    let t = HAND.replace("\"j2\"", "\"arm.joint 2*\"").replace("\"j3\"", "\"tool\"");
    let m = urdf_from_str(&t, "t.urdf", "world", "l3", [0.0; 3]).unwrap();
    let names: Vec<_> = m.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, ["j1", "arm_joint_2_", "tool_joint"]);
    // Export maps the sanitized names back to the URDF joints.
    let m2 = m.with_value("tool_joint.x", 0.35).unwrap();
    let out = export_urdf(&m2, &t, "t.urdf", "world", "l3").unwrap();
    assert!(out.contains("<joint name=\"tool\" type=\"prismatic\">"));
    let back = urdf_from_str(&out, "o.urdf", "world", "l3", [0.0; 3]).unwrap();
    assert!((back.value("tool_joint.x").unwrap() - 0.35).abs() < 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Real robots from example-robot-data, kept in tests/data/urdf (see its NOTICE.md), so this test
// runs everywhere.

#[test]
fn example_robot_data_ur5_and_panda() {
    let ur5 = data("urdf/ur5_robot.urdf");
    let panda = data("urdf/panda.urdf");
    for (path, base, tip, n) in [(&ur5, "base_link", "tool0", 6), (&panda, "panda_link0", "panda_link8", 7)] {
        let m = load_urdf(path, base, tip, [0.0, 0.0, 0.1]).unwrap();
        assert_eq!(m.n_joints(), n, "{}", path.display());
        let text = std::fs::read_to_string(path).unwrap();
        check_export(&text, base, tip, [0.0, 0.0, 0.1], 8);
    }
    // UR5 at zero: the standard tool0 position (x = -(0.425 + 0.39225), y = -(0.10915 + 0.0823), z = 0.089159 - 0.09465).
    let m = load_urdf(&ur5, "base_link", "tool0", [0.0; 3]).unwrap();
    let p = tool_pose(&m, m.values(), &[0.0; 6]).unwrap().translation;
    // ur5_robot.urdf's shoulder_lift has pitch 1.5707963 (arm along +x at zero).
    let want = Vector3::new(0.81725, 0.19145, -0.005491);
    assert!((p - want).norm() < 1e-5, "{p}");
    // Panda's fingers: a chain through the mimic finger joint is rejected.
    let (_, _, field, msg) = input_err(load_urdf(&panda, "panda_link0", "panda_rightfinger", [0.0; 3]));
    assert!(field.contains("panda_finger_joint2") && msg.contains("mimic"), "{field}: {msg}");

    // Optional oracle: FK from Pinocchio written by a script (see the io module tests notes).
    if let Ok(oracle) = std::env::var("PLANECAL_PIN_ORACLE") {
        let text = std::fs::read_to_string(&oracle).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        for (key, path, base, tip) in
            [("ur5", &ur5, "base_link", "tool0"), ("panda", &panda, "panda_link0", "panda_link8")]
        {
            let m = load_urdf(path, base, tip, [0.0; 3]).unwrap();
            for case in v[key].as_array().unwrap() {
                let q: Vec<f64> = case["q"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                let p: Vec<f64> = case["p"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
                let got = tool_pose(&m, m.values(), &q).unwrap().translation;
                let err = (got - Vector3::new(p[0], p[1], p[2])).norm();
                assert!(err < 1e-12, "{key} q {q:?}: {got} vs {p:?} ({err:e})");
            }
        }
        eprintln!("Pinocchio oracle matched");
    }
}

// ---------------------------------------------------------------------------------------------
// Model files.

const PUMA_TOML: &str = r#"
name = "puma560"
units = { length = "mm", angle = "deg" }
free = ["link0.d", "link0.a", "link0.theta", "link1.a", "link1.alpha", "link1.theta", "link2.*",
        "link3.d", "link3.a", "link3.alpha", "link3.theta", "link4.d", "link4.a", "link4.alpha", "link4.theta",
        "link5.d", "link5.a", "link5.alpha", "link5.theta", "link6.d", "link6.a"]

[[link]]
name = "link0"
convention = "dh"
joint = "fixed"
theta = 90
d = 740
a = 0
alpha = 0

[[link]]
name = "link1"
convention = "dh"
joint = "revolute"
theta = 0
d = 0
a = 0
alpha = -90
limits = [-160, 160]

[[link]]
name = "link2"
convention = "hayati"
joint = "revolute"
theta = 0
a = 431.8
alpha = 0
beta = 0
limits = [-225, 45]

[[link]]
name = "link3"
convention = "dh"
joint = "revolute"
theta = 0
d = 149.09
a = -20.32
alpha = 90
limits = [-45, 225]

[[link]]
name = "link4"
convention = "dh"
joint = "revolute"
theta = 0
d = 433.07
a = 0
alpha = -90
limits = [-110, 170]

[[link]]
name = "link5"
convention = "dh"
joint = "revolute"
theta = 0
d = 0
a = 0
alpha = 90
limits = [-100, 100]

[[link]]
name = "link6"
convention = "dh"
joint = "revolute"
theta = 0
d = 100
a = 50
alpha = 0
limits = [-266, 266]
"#;

fn assert_same_model(a: &Model, b: &Model, tol: f64) {
    assert_eq!(a.name(), b.name());
    assert_eq!(a.n_params(), b.n_params());
    for (p, q) in a.parameters().iter().zip(b.parameters()) {
        assert_eq!((&p.name, p.kind, p.free), (&q.name, q.kind, q.free));
        assert!((p.value - q.value).abs() <= tol, "{}: {} vs {}", p.name, p.value, q.value);
    }
    assert_eq!(a.joints().len(), b.joints().len());
    for (j, k) in a.joints().iter().zip(b.joints()) {
        assert_eq!((&j.name, j.kind), (&k.name, k.kind));
        assert!((j.limits.0 - k.limits.0).abs() <= tol || j.limits.0 == k.limits.0);
        assert!((j.limits.1 - k.limits.1).abs() <= tol || j.limits.1 == k.limits.1);
    }
}

#[test]
fn toml_puma_in_mm_and_deg_equals_the_builtin() {
    let file = model_from_toml_str(PUMA_TOML, "puma.toml").unwrap();
    let builtin = puma560(PumaOptions::default()).unwrap();
    assert_same_model(&file, &builtin, 1e-15);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..10 {
        let q = random_q(&mut rng, &builtin);
        assert!(
            (tool_pose(&file, file.values(), &q).unwrap().translation
                - tool_pose(&builtin, builtin.values(), &q).unwrap().translation)
                .norm()
                < 1e-14
        );
    }
    // The same in JSON.
    let json = r#"{
      "name": "puma560",
      "units": {"length": "m", "angle": "rad"},
      "link": [
        {"name": "link0", "convention": "dh", "joint": "fixed", "theta": 1.5707963267948966, "d": 0.74, "a": 0, "alpha": 0},
        {"name": "link1", "convention": "dh", "joint": "revolute", "theta": 0, "d": 0, "a": 0, "alpha": -1.5707963267948966}
      ]
    }"#;
    let m = model_from_json_str(json, "puma.json").unwrap();
    assert_eq!(m.n_joints(), 1);
    assert!(m.free_indices().is_empty(), "no `free` key: everything fixed");
    assert_eq!(m.value("link0.d").unwrap(), 0.74);
}

fn round_trip(model: &Model, dir: &Path, stem: &str) {
    for ext in ["toml", "json"] {
        let path = dir.join(format!("{stem}.{ext}"));
        save_model_file(model, &path).unwrap();
        let back = load_model_file(&path).unwrap();
        assert_same_model(model, &back, 0.0);
        assert_eq!(back.values(), model.values(), "exact values ({ext})");
        assert_eq!(back.joints(), model.joints());
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        for _ in 0..5 {
            let q = random_q(&mut rng, model);
            assert_eq!(tool_pose(&back, back.values(), &q).unwrap(), tool_pose(model, model.values(), &q).unwrap());
        }
        // Saving again gives the same bytes.
        let text = std::fs::read_to_string(&path).unwrap();
        save_model_file(&back, &path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), text);
    }
}

#[test]
fn model_files_round_trip_exactly() {
    let dir = temp_dir("roundtrip");
    let mut rng = ChaCha8Rng::seed_from_u64(11);

    let puma = perturbed(&puma560(PumaOptions::default()).unwrap(), &mut rng, 1e-3, 1e-3);
    let puma = puma.with_free(&["tool.*", "base.yaw"], true).unwrap();
    round_trip(&puma, &dir, "puma");

    let scara = perturbed(&scara_rrp().unwrap(), &mut rng, 1e-3, 1e-3);
    round_trip(&scara, &dir, "scara");

    // URDF-derived frame links with offsets, a continuous (unlimited) joint and fixed links.
    let mate = load_urdf(&mate_path(), "Base", "end_effector", [0.0, 0.0, 0.05]).unwrap();
    let mate = perturbed(&mate, &mut rng, 1e-3, 1e-3);
    round_trip(&mate, &dir, "mate");
    let hand = urdf_from_str(HAND, "hand.urdf", "world", "flange", [0.0; 3]).unwrap();
    round_trip(&hand, &dir, "hand");

    // A model from a file is still exportable to its URDF.
    let path = dir.join("mate.toml");
    let loaded = load_model_file(&path).unwrap();
    let text = std::fs::read_to_string(mate_path()).unwrap();
    let out = export_urdf(&loaded, &text, mate_path(), "Base", "end_effector").unwrap();
    let back = urdf_from_str(&out, "o.urdf", "Base", TOOL_LINK, [0.0; 3]).unwrap();
    assert!(
        (tool_pose(&back, back.values(), &[0.1, 0.2, 0.3]).unwrap().translation
            - tool_pose(&mate, mate.values(), &[0.1, 0.2, 0.3]).unwrap().translation)
            .norm()
            < 1e-12
    );

    // Half-open limits: inf in TOML, null in JSON.
    let toml = "name = \"p\"\nunits = { length = \"m\", angle = \"rad\" }\n[[link]]\nname = \"s\"\nconvention = \"frame\"\njoint = \"prismatic\"\nxyz = [0, 0, 0]\nrpy = [0, 0, 0]\naxis = [0, 0, 1]\nlimits = [0, inf]\n";
    let m = model_from_toml_str(toml, "p.toml").unwrap();
    assert_eq!(m.joints()[0].limits, (0.0, f64::INFINITY));
    let json = model_to_json_string(&m).unwrap();
    assert!(json.contains("null"), "{json}");
    assert_eq!(model_from_json_str(&json, "p.json").unwrap().joints()[0].limits, (0.0, f64::INFINITY));
    let toml = model_to_toml_string(&m).unwrap();
    assert!(toml.contains("limits = [0.0, inf]"), "{toml}");
    round_trip(&m, &dir, "halfopen");

    // Unknown extensions are refused before anything is written.
    let (_, _, field, msg) = input_err(save_model_file(&m, &dir.join("m.yaml")));
    assert_eq!(field, "extension");
    assert!(msg.contains(".yaml"));
    assert!(!dir.join("m.yaml").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn model_file_errors_name_file_line_and_key() {
    let toml = |t: &str| model_from_toml_str(t, "arm.toml");
    let head = "name = \"arm\"\nunits = { length = \"mm\", angle = \"deg\" }\n";
    let dh = "[[link]]\nname = \"link1\"\nconvention = \"dh\"\njoint = \"revolute\"\ntheta = 0\nd = 740\na = 0\nalpha = -90\n";

    // Missing field of the convention: names the link and the field, at the link's line.
    let t = format!("{head}{}", dh.replace("d = 740\n", ""));
    let e = toml(&t).unwrap_err();
    let s = e.to_string();
    let (path, line, field, msg) = input(e);
    assert_eq!((path, line, field.as_str()), (PathBuf::from("arm.toml"), 3, "link[link1].d"));
    assert!(msg.contains("link1") && msg.contains("missing `d`"), "{msg}");
    assert!(s.starts_with("arm.toml:3: link[link1].d:"), "{s}");

    // A field of another convention, at its own line.
    let t = format!("{head}{dh}beta = 1\n");
    let (_, line, field, msg) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (11, "link[link1].beta"));
    assert!(msg.contains("not a field of a dh link"), "{msg}");

    // Unknown key (deny_unknown_fields), with the link it is in.
    let t = format!("{head}{dh}lenght = 3\n");
    let (_, line, field, msg) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (11, "link[link1].lenght"), "{msg}");
    assert!(msg.contains("unknown field `lenght`"), "{msg}");
    let t = format!("{head}colour = 3\n{dh}");
    let (_, line, field, _) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (3, "colour"));

    // Wrong type and unknown unit.
    let t = format!("{head}{}", dh.replace("d = 740", "d = \"740\""));
    let (_, line, field, _) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (6 + 2, "link[link1].d"));
    let t = format!("{}{dh}", head.replace("\"mm\"", "\"cm\""));
    let (_, line, field, msg) = input_err(toml(&t));
    assert_eq!(line, 2);
    assert!(field.contains("units") && msg.contains("cm"), "{field}: {msg}");
    let t = format!("{}{dh}", head.replace("name = \"arm\"\n", ""));
    let (_, _, field, msg) = input_err(toml(&t));
    assert!(field == "name" && msg.contains("missing field `name`"), "{field}: {msg}");

    // TOML syntax error.
    let t = format!("{head}{dh}theta = = 3\n");
    let (_, line, _, _) = input_err(toml(&t));
    assert_eq!(line, 11);

    // Bad free pattern, bad joint for Hayati, duplicate names, limits on a fixed link.
    let t = format!("{head}free = [\"link1.thta\"]\n{dh}");
    let (_, line, field, msg) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (3, "free"));
    assert!(msg.contains("link1.thta") && msg.contains("link1.theta"), "{msg}");
    let t = format!(
        "{head}[[link]]\nname = \"h\"\nconvention = \"hayati\"\njoint = \"prismatic\"\ntheta = 0\na = 1\nalpha = 0\nbeta = 0\n"
    );
    let (_, line, field, msg) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (6, "link[h].joint"));
    assert!(msg.contains("revolute"), "{msg}");
    let t = format!("{head}{dh}{dh}");
    let (_, line, field, msg) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (12, "link[link1].name"));
    assert!(msg.contains("two links"), "{msg}");
    let t = format!("{head}{}", dh.replace("revolute", "fixed") + "limits = [0, 1]\n");
    let (_, line, field, _) = input_err(toml(&t));
    assert_eq!((line, field.as_str()), (11, "link[link1].limits"));
    let t = format!("{head}{}", dh.replace("\"link1\"", "\"tool\""));
    let (_, _, _, msg) = input_err(toml(&t));
    assert!(msg.contains("reserved"), "{msg}");
    let t = format!("{head}{}limits = [10, -10]\n", dh);
    let (_, _, _, msg) = input_err(toml(&t));
    assert!(msg.contains("not an interval"), "{msg}");
    // Frame links: axis required for a moving joint, zero axis refused.
    let frame =
        "[[link]]\nname = \"f\"\nconvention = \"frame\"\njoint = \"revolute\"\nxyz = [0, 0, 1]\nrpy = [0, 0, 0]\n";
    let (_, line, field, _) = input_err(toml(&format!("{head}{frame}")));
    assert_eq!((line, field.as_str()), (3, "link[f].axis"));
    let (_, line, field, _) = input_err(toml(&format!("{head}{frame}axis = [0, 0, 0]\n")));
    assert_eq!((line, field.as_str()), (9, "link[f].axis"));

    // JSON: syntax errors and type errors with their lines, semantic errors at the link's line.
    let json = |t: &str| model_from_json_str(t, "arm.json");
    let good = "{\n  \"name\": \"arm\",\n  \"units\": {\"length\": \"m\", \"angle\": \"rad\"},\n  \"link\": [\n    {\n      \"name\": \"l1\",\n      \"convention\": \"dh\",\n      \"joint\": \"revolute\",\n      \"theta\": 0,\n      \"d\": 0.5,\n      \"a\": 0,\n      \"alpha\": 0\n    }\n  ]\n}\n";
    assert!(json(good).is_ok());
    let (_, line, field, msg) = input_err(json(&good.replace("\"d\": 0.5", "\"d\": \"x\"")));
    assert_eq!((line, field.as_str()), (10, "d"), "{msg}");
    assert!(!msg.contains("at line"), "location is not repeated: {msg}");
    let (_, line, field, _) = input_err(json(&good.replace("\"d\": 0.5,", "\"d\": 0.5,,")));
    assert_eq!(line, 10, "{field}");
    let (_, line, field, msg) = input_err(json(&good.replace("      \"d\": 0.5,\n", "")));
    assert_eq!((line, field.as_str()), (6, "link[l1].d"), "{msg}");
    let (_, line, field, msg) = input_err(json(&good.replace("\"theta\": 0", "\"thet\": 0")));
    assert!(line == 9 && field == "thet" && msg.contains("unknown field"), "{line} {field} {msg}");
    let e = json(&good.replace("\"theta\": 0", "\"thet\": 0")).unwrap_err().to_string();
    assert!(e.starts_with("arm.json:9: thet:"), "{e}");

    // Files: extension and missing files.
    let (_, _, field, _) = input_err(load_model_file(Path::new("model.txt")));
    assert_eq!(field, "extension");
    match load_model_file(Path::new("/nonexistent/model.toml")) {
        Err(Error::Io { path, .. }) => assert_eq!(path, PathBuf::from("/nonexistent/model.toml")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn rpy_convention_is_urdf() {
    // R = Rz(yaw) · Ry(pitch) · Rx(roll).
    let (r, p, y) = (0.1, -0.2, 0.3);
    let want = Rotation3::from_axis_angle(&Vector3::z_axis(), y).into_inner()
        * Rotation3::from_axis_angle(&Vector3::y_axis(), p).into_inner()
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r).into_inner();
    assert!(max_abs(&(rpy_to_rotation([r, p, y]) - want)) < 1e-16);
}

#[test]
fn export_adds_a_missing_origin() {
    let t = hand_with("    <origin xyz=\"0 0 0.5\" rpy=\"0 0 0\"/>\n", "");
    let out = check_export(&t, "world", "l3", [0.0, 0.0, 0.05], 12);
    let j1 = &out[out.find("<joint name=\"j1\"").unwrap()..];
    assert!(j1[..j1.find("</joint>").unwrap()].contains("\n    <origin xyz="), "{out}");
}

/// Damaged files give errors, never panics.
#[test]
fn mutated_inputs_do_not_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(13);
    let toml = model_to_toml_string(&puma560(PumaOptions::default()).unwrap()).unwrap();
    let json = model_to_json_string(&scara_rrp().unwrap()).unwrap();
    let junk = ["<", ">", "/", "\"", "'", "=", "${", "<!--", "]]", "[[", "{", "}", ",", "é", "\n", "1e999", "nan", "-"];
    for round in 0..600 {
        let base = match round % 3 {
            0 => HAND,
            1 => toml.as_str(),
            _ => json.as_str(),
        };
        let mut t = base.to_string();
        for _ in 0..rng.random_range(1..4) {
            let mut a = rng.random_range(0..t.len());
            while !t.is_char_boundary(a) {
                a -= 1;
            }
            let mut b = (a + rng.random_range(0..6)).min(t.len());
            while !t.is_char_boundary(b) {
                b -= 1;
            }
            let ins = if rng.random_bool(0.5) { junk[rng.random_range(0..junk.len())] } else { "" };
            t.replace_range(a..b, ins);
        }
        match round % 3 {
            0 => {
                if let Ok(m) = urdf_from_str(&t, "m.urdf", "world", "l3", [0.0; 3]) {
                    let _ = export_urdf(&m, &t, "m.urdf", "world", "l3");
                }
            }
            1 => {
                let _ = model_from_toml_str(&t, "m.toml");
            }
            _ => {
                let _ = model_from_json_str(&t, "m.json");
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Hostile input (issue 16): wrong lengths, repeated keys and names, impossible values, long echoes.

const SCARA_PLANES: &str = "units = { length = \"mm\" }\n[[plane]]\nname = \"a\"\nnormal = [1, 0, 0]\noffset = -450\n";

fn planes_err(text: &str) -> (usize, String, String) {
    let (_, line, field, msg) = input_err(planes_from_toml_str(text, "p.toml"));
    (line, field, msg)
}

#[test]
fn arrays_of_the_wrong_length_are_refused_in_every_reader() {
    // Planes file: normal, point, points (outer and inner).
    for (bad, line) in [
        ("normal = [1, 0, 0, 7]\noffset = -450", 4),
        ("normal = [1, 0]\noffset = -450", 4),
        ("normal = [1, 0, 0]\npoint = [0, 0, 0, 0]", 5),
        ("points = [[0, 0, 1], [1, 0, 1], [0, 1, 1], [1, 1, 1], [2, 2, 1]]", 4),
        ("points = [[0, 0, 1], [1, 0, 1, 9], [0, 1, 1]]", 4),
    ] {
        let text = format!("units = {{ length = \"mm\" }}\n[[plane]]\nname = \"a\"\n{bad}\n");
        let (l, _, msg) = planes_err(&text);
        assert_eq!(l, line, "{bad}: {msg}");
        assert!(msg.contains("exactly"), "{bad}: {msg}");
    }
    // Model file, TOML and JSON: base, tool, xyz, rpy, axis, limits.
    let model = scara_rrp().unwrap();
    let toml = model_to_toml_string(&model).unwrap();
    let json = model_to_json_string(&model).unwrap();
    let toml_cases =
        [("base = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]", "base = [0, 0, 0, 0, 0, 0, 5]"), ("tool = [", "tool = [1, ")];
    for (from, to) in toml_cases {
        assert!(toml.contains(from), "{toml}");
        let t = toml.replacen(from, to, 1);
        let (_, line, _, msg) = input_err(model_from_toml_str(&t, "m.toml"));
        assert!(line > 0 && msg.contains("exactly"), "{to}: {msg}");
    }
    let frame = "name = \"arm\"\nunits = { length = \"m\", angle = \"rad\" }\n[[link]]\nname = \"j1\"\nconvention = \"frame\"\njoint = \"revolute\"\n";
    for (bad, key) in [
        ("xyz = [0, 0, 0, 1]\nrpy = [0, 0, 0]\naxis = [0, 0, 1]", "xyz"),
        ("xyz = [0, 0, 0]\nrpy = [0, 0]\naxis = [0, 0, 1]", "rpy"),
        ("xyz = [0, 0, 0]\nrpy = [0, 0, 0]\naxis = [0, 0, 1, 0]", "axis"),
        ("xyz = [0, 0, 0]\nrpy = [0, 0, 0]\naxis = [0, 0, 1]\nlimits = [-1, 0, 1]", "limits"),
    ] {
        let t = format!("{frame}{bad}\n");
        let (_, line, field, msg) = input_err(model_from_toml_str(&t, "m.toml"));
        assert_eq!(line, line_of(&t, &format!("{key} =")), "{bad}: {field}: {msg}");
        assert!(field.contains(key) && msg.contains("exactly"), "{bad}: {field}: {msg}");
    }
    let j = json.replacen("\"base\": [", "\"base\": [9, ", 1);
    assert!(model_from_json_str(&j, "m.json").is_err());
    // Scenario: patch_mm, condition_number.
    for (from, to) in [("patch_mm = [", "patch_mm = [1, "), ("condition_number = [", "condition_number = [1, ")] {
        assert!(PAPER_STUDY.contains(from), "{from}");
        let t = PAPER_STUDY.replacen(from, to, 1);
        let (_, line, _, msg) = input_err(Scenario::from_toml(&t, Path::new("s.toml")));
        assert_eq!(line, line_of(&t, to), "{to}: {msg}");
        assert!(msg.contains("exactly"), "{msg}");
    }
}

#[test]
fn a_units_key_given_twice_is_refused() {
    let m = scara_rrp().unwrap();
    let planes = planes_from_toml_str(SCARA_PLANES, "p.toml").unwrap();
    for units in ["angle=deg, angle=rad", "length=mm angle=deg length=m", "angle=rad, length=m, angle=rad"] {
        let text = format!("# units: {units}\nplane,link1,link2,link3\na,1,2,3\n");
        let (_, line, field, msg) = input_err(touch_log_from_str(&text, "t.csv", &m, Some(&planes)));
        assert_eq!((line, field.as_str()), (1, "units"), "{units}: {msg}");
        assert!(msg.contains("twice"), "{msg}");
    }
}

#[test]
fn scenario_names_must_be_unique_and_verification_touched() {
    let dup_plane = PAPER_STUDY.replacen("{ name = \"II\"", "{ name = \"I\"", 1);
    let (_, line, field, msg) = input_err(Scenario::from_toml(&dup_plane, Path::new("s.toml")));
    assert!(
        line > 0 && field.starts_with("setups[0].planes") && msg.contains("two planes named `I`"),
        "{line} {field}: {msg}"
    );

    let dup_setup = PAPER_STUDY.replacen("[[setups]]\nname = \"II\"", "[[setups]]\nname = \"I\"", 1);
    assert_ne!(dup_setup, PAPER_STUDY);
    let (_, line, field, msg) = input_err(Scenario::from_toml(&dup_setup, Path::new("s.toml")));
    assert_eq!(
        line,
        PAPER_STUDY.match_indices("[[setups]]").nth(1).map(|(at, _)| PAPER_STUDY[..at].lines().count() + 1).unwrap()
    );
    assert!(field.contains("setups[1]") && msg.contains("two set-ups"), "{field}: {msg}");

    let noise_at = PAPER_STUDY.find("[[noise]]").unwrap();
    let second = PAPER_STUDY[noise_at..].find("name = \"II\"").unwrap() + noise_at;
    let dup_noise = format!("{}name = \"I\"{}", &PAPER_STUDY[..second], &PAPER_STUDY[second + "name = \"II\"".len()..]);
    let (_, _, field, msg) = input_err(Scenario::from_toml(&dup_noise, Path::new("s.toml")));
    assert!(field.contains("noise[1]") && msg.contains("two noise types"), "{field}: {msg}");

    let ver = PAPER_STUDY.find("[verification]").unwrap();
    let at = PAPER_STUDY[ver..].find("touches = 20").unwrap() + ver;
    let zero = format!("{}touches = 0{}", &PAPER_STUDY[..at], &PAPER_STUDY[at + "touches = 20".len()..]);
    let (_, line, field, msg) = input_err(Scenario::from_toml(&zero, Path::new("s.toml")));
    assert_eq!(field, "touches", "{msg}");
    assert!(line > 0 && msg.contains("at least one touch"), "{msg}");
}

#[test]
fn readings_no_joint_can_take_are_located_errors() {
    let m = scara_rrp().unwrap();
    let planes = planes_from_toml_str(SCARA_PLANES, "p.toml").unwrap();
    // link1, link2 revolute; link3 prismatic.
    for (units, row, col) in [
        ("angle=rad, length=m", "a,1001,0,0.1", "link1"),
        ("angle=deg, length=m", "a,0,-57300,0.1", "link2"),
        ("angle=rad, length=mm", "a,0,0,1000001", "link3"),
        ("angle=rad, length=m", "a,0,0,-1e4", "link3"),
        ("angle=rad, length=m", "a,0,inf,0.1", "link2"),
        ("angle=rad, length=m", "a,1e400,0,0.1", "link1"),
    ] {
        let text = format!("# units: {units}\nplane,link1,link2,link3\na,0,0,0.1\n{row}\n");
        let (_, line, field, msg) = input_err(touch_log_from_str(&text, "t.csv", &m, Some(&planes)));
        assert_eq!((line, field.as_str()), (4, col), "{row}: {msg}");
    }
    // The largest possible readings still load.
    let text = "# units: angle=rad, length=m\nplane,link1,link2,link3\na,1000,-1000,1000\n";
    assert_eq!(touch_log_from_str(text, "t.csv", &m, Some(&planes)).unwrap().touches.len(), 1);
    // Point logs: the measured point too.
    let text = "# units: angle=rad, length=mm\nlink1,link2,link3,x,y,z\n0,0,100,1,2,3e9\n";
    let (_, line, field, _) = input_err(point_log_from_str(text, "p.csv", &m));
    assert_eq!((line, field.as_str()), (3, "z"));
    // A plane no robot can reach.
    for bad in [
        "normal = [1, 0, 0]\noffset = 1e300",
        "normal = [1e-11, 0, 0]\noffset = -450",
        "normal = [1, 0, 0]\npoint = [1e300, 0, 0]",
    ] {
        let (line, field, msg) =
            planes_err(&format!("units = {{ length = \"mm\" }}\n[[plane]]\nname = \"a\"\n{bad}\n"));
        assert_eq!((line, field.as_str()), (2, "plane[a].offset"), "{bad}: {msg}");
        assert!(msg.len() < 200, "{msg}");
    }
}

#[test]
fn echoed_input_is_cut() {
    let m = scara_rrp().unwrap();
    let planes = planes_from_toml_str(SCARA_PLANES, "p.toml").unwrap();
    let huge = "1".repeat(1_000_000);
    let name = "n".repeat(100_000);
    for text in [
        format!("# units: angle=rad, length=m\nplane,link1,link2,link3\na,{huge},0,0.1\n"),
        format!("# units: angle=rad, length=m\nplane,link1,link2,link3\na,{huge}x,0,0.1\n"),
        format!("# units: angle=rad, length=m\nplane,link1,link2,link3\n{name},0,0,0.1\n"),
        format!("# units: angle=rad, length=m\nplane,link1,link2,{name}\n"),
        format!("# units: angle={name}, length=m\nplane,link1,link2,link3\n"),
    ] {
        let e = touch_log_from_str(&text, "t.csv", &m, Some(&planes)).unwrap_err().to_string();
        assert!(e.len() < 600, "{} bytes: {}…", e.len(), &e[..300]);
    }
    let long = format!("\"{name}\"");
    for text in [
        format!("units = {{ length = \"mm\" }}\n[[plane]]\nname = \"a\"\nnormal = [1, 0, 0]\noffset = {huge}\n"),
        format!("units = {{ length = \"mm\" }}\n[[plane]]\nname = \"a\"\nnormal = [1, 0, 0]\noffset = {long}\n"),
        format!("units = {{ length = \"mm\" }}\n[[plane]]\nname = \"a\"\n{name} = 1\n"),
    ] {
        let e = planes_from_toml_str(&text, "p.toml").unwrap_err().to_string();
        assert!(e.len() < 600, "{} bytes: {}…", e.len(), &e[..300]);
    }
    let model =
        model_to_toml_string(&scara_rrp().unwrap()).unwrap().replacen("theta = 0.0", &format!("theta = {long}"), 1);
    let e = model_from_toml_str(&model, "m.toml").unwrap_err().to_string();
    assert!(e.len() < 600, "{} bytes: {}…", e.len(), &e[..300]);
    let scenario = PAPER_STUDY.replacen("seed = 1999", &format!("seed = {long}"), 1);
    let e = Scenario::from_toml(&scenario, Path::new("s.toml")).unwrap_err().to_string();
    assert!(e.len() < 600, "{} bytes: {}…", e.len(), &e[..300]);
}

#[test]
fn invalid_utf8_names_its_line() {
    let d = temp_dir("utf8");
    let m = scara_rrp().unwrap();
    let planes_path = d.join("p.toml");
    std::fs::write(&planes_path, SCARA_PLANES).unwrap();
    let planes = planes_from_toml_str(SCARA_PLANES, &planes_path).unwrap();
    let log = d.join("t.csv");
    std::fs::write(&log, b"# units: angle=rad, length=m\nplane,link1,link2,link3\na,0,0,0.1\na,0,\xff,0.1\n").unwrap();
    let (_, line, _, msg) = input_err(planecal_core::io::read_touch_log(&log, &m, Some(&planes)));
    assert_eq!(line, 4, "{msg}");
    let (_, line, _, msg) = input_err(load_data(&m, Some(&planes_path), std::slice::from_ref(&log), &[]));
    assert_eq!(line, 4, "{msg}");
    for (name, bytes) in
        [("m.toml", &b"name = \"x\"\n# \xfe\n"[..]), ("p2.toml", &b"units = { length = \"mm\" }\n\n\xc3("[..])]
    {
        let p = d.join(name);
        std::fs::write(&p, bytes).unwrap();
        let r = if name.starts_with('m') { load_model_file(&p).map(|_| ()) } else { load_planes_file(&p).map(|_| ()) };
        let (_, line, _, msg) = input_err(r);
        assert_eq!(
            line,
            bytes.iter().filter(|&&b| b == b'\n').count() + 1 - usize::from(name.starts_with('m')),
            "{name}: {msg}"
        );
    }
    let u = d.join("r.urdf");
    std::fs::write(&u, b"<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"\xe9\"/>\n</robot>\n").unwrap();
    let (_, line, _, msg) = input_err(load_urdf(&u, "a", "b", [0.0; 3]));
    assert_eq!(line, 3, "{msg}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn load_data_streams_the_same_data_set_as_assemble() {
    let m = scara_rrp().unwrap();
    let dir = data("cli");
    let planes_path = dir.join("planes_estimated.toml");
    let touches = dir.join("touches.csv");
    let points = dir.join("points.csv");
    let planes = load_planes_file(&planes_path).unwrap();
    let t = planecal_core::io::read_touch_log(&touches, &m, Some(&planes)).unwrap();
    let p = planecal_core::io::read_point_log(&points, &m).unwrap();
    let a = assemble(&m, Some(&planes), &[t], &[p]).unwrap();
    let b = load_data(&m, Some(&planes_path), &[touches], &[points]).unwrap();
    assert_eq!(a, b);
    assert!(b.notes.iter().any(|n| n.contains("ignored column(s) comment")), "{:?}", b.notes);
    assert_eq!(b.touch_source(0), format!("{}:4", dir.join("touches.csv").display()));
}

#[test]
fn malformed_urdf_elements_name_their_line() {
    for (old, new, needle) in [
        (
            "<link name=\"l2\"/>",
            "<link name=\"l2\"><inertial><mass value=\"heavy\"/></inertial></link>",
            "<link name=\"l2\">",
        ),
        ("<origin xyz=\"0.3 0 0\"/>", "<origin xyz=\"0.3 zero 0\"/>", "<origin xyz=\"0.3 zero 0\"/>"),
        (
            "<limit lower=\"-2\" upper=\"2\" effort=\"10\"/>",
            "<limit lower=\"-2\" upper=\"two\" effort=\"10\"/>",
            "upper=\"two\"",
        ),
        (
            "<link name=\"camera\"/>",
            "<link name=\"camera\"><visual><geometry><box size=\"1 1\"/></geometry></visual></link>",
            "<link name=\"camera\">",
        ),
    ] {
        let text = hand_with(old, new);
        let (_, line, field, msg) = input_err(urdf_from_str(&text, "h.urdf", "world", "l3", [0.0; 3]));
        let want = line_of(&text, needle);
        // An element's line is the line of its start tag (or of its joint's).
        let joint_line =
            text[..text.find(needle).unwrap()].rfind("<joint").map(|at| text[..at].matches('\n').count() + 1);
        assert!(line == want || Some(line) == joint_line, "{new}: line {line}, want {want}: {field}: {msg}");
        assert!(line > 0 && msg.len() < 400, "{field}: {msg}");
    }
}

/// Every kind of malformed URDF that urdf-rs refused (and two it let through: a vector with a
/// token that is not a number, NaN) is refused at the offending element's line, naming the joint
/// or link, the element and the attribute. Each row: (text replaced, replacement, text of the
/// line the error must point at, part of the field, part of the message).
#[test]
fn malformed_urdf_is_refused_at_the_offending_element() {
    let v12 = |s: String| s.replacen("<robot name=\"hand_arm\">", "<robot name=\"hand_arm\" version=\"1.2\">", 1);
    let v11 = |s: String| s.replacen("<robot name=\"hand_arm\">", "<robot name=\"hand_arm\" version=\"1.1\">", 1);
    let cases: Vec<(String, &str, &str, &str)> = vec![
        // Missing attributes.
        (hand_with("<link name=\"camera\"/>", "<link/>"), "<link/>", "<link> name", "no `name` attribute"),
        (
            hand_with("<joint name=\"j2\" type=\"revolute\">", "<joint type=\"revolute\">"),
            "<joint type=\"revolute\">",
            "<joint> name",
            "no `name`",
        ),
        (
            hand_with("<joint name=\"j2\" type=\"revolute\">", "<joint name=\"j2\">"),
            "<joint name=\"j2\">",
            "joint `j2` type",
            "no `type`",
        ),
        (
            hand_with("<axis xyz=\"0 0 1\"/>\n    <limit", "<axis/>\n    <limit"),
            "<axis/>",
            "joint `j2` <axis> xyz",
            "no `xyz`",
        ),
        (
            hand_with("<parent link=\"l1\"/>\n    <child link=\"l2\"/>", "<parent/>\n    <child link=\"l2\"/>"),
            "<parent/>",
            "joint `j2` <parent> link",
            "no `link`",
        ),
        (
            hand_with(
                "<link name=\"l2\"/>",
                "<link name=\"l2\"><inertial><mass/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>",
            ),
            "<link name=\"l2\">",
            "link `l2` <mass> value",
            "no `value`",
        ),
        (
            hand_with("<link name=\"l2\"/>", "<link name=\"l2\"><visual><geometry><mesh/></geometry></visual></link>"),
            "<link name=\"l2\">",
            "link `l2` <mesh> filename",
            "no `filename`",
        ),
        (
            hand_with(
                "<limit lower=\"-2\" upper=\"2\" effort=\"10\"/>",
                "<limit lower=\"-2\" upper=\"2\" effort=\"10\"/>\n    <safety_controller soft_lower_limit=\"-1\"/>",
            ),
            "<safety_controller",
            "joint `j2` <safety_controller> k_velocity",
            "no `k_velocity`",
        ),
        (
            hand_with(
                "<limit lower=\"0\" upper=\"0.2\"",
                "<mimic multiplier=\"2\"/>\n    <limit lower=\"0\" upper=\"0.2\"",
            ),
            "<mimic",
            "joint `j3` <mimic> joint",
            "no `joint`",
        ),
        // Missing elements.
        (
            hand_with("<link name=\"l2\"/>", "<link name=\"l2\"><inertial><mass value=\"1\"/></inertial></link>"),
            "<link name=\"l2\">",
            "link `l2` <inertial>",
            "no <inertia>",
        ),
        (
            hand_with("<link name=\"l2\"/>", "<link name=\"l2\"><collision><origin/></collision></link>"),
            "<link name=\"l2\">",
            "link `l2` <collision>",
            "no <geometry>",
        ),
        (
            hand_with("<link name=\"l2\"/>", "<link name=\"l2\"><visual><geometry/></visual></link>"),
            "<link name=\"l2\">",
            "link `l2` <geometry>",
            "exactly one of",
        ),
        (
            hand_with(
                "<link name=\"l2\"/>",
                "<link name=\"l2\"><visual><geometry><cone radius=\"1\"/></geometry></visual></link>",
            ),
            "<link name=\"l2\">",
            "link `l2` <cone>",
            "unknown geometry",
        ),
        // Bad numbers and vectors of the wrong length.
        (
            hand_with(
                "<link name=\"l2\"/>",
                "<link name=\"l2\"><inertial><mass value=\"1\"/><inertia ixx=\"abc\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>",
            ),
            "<link name=\"l2\">",
            "link `l2` <inertia> ixx",
            "`abc` is not a number",
        ),
        (
            hand_with("rpy=\"1.5707963267948966 0 0\"", "rpy=\"1.5707963267948966 0\""),
            "rpy=\"1.5707963267948966 0\"",
            "joint `j2` <origin> rpy",
            "has 2 values, not 3",
        ),
        (
            hand_with("<origin xyz=\"0 0.2 0\"/>", "<origin xyz=\"0 zero 0.2 0\"/>"),
            "<origin xyz=\"0 zero",
            "joint `camera_joint` <origin> xyz",
            "`zero`, which is not a number",
        ),
        (
            hand_with(
                "<link name=\"l2\"/>",
                "<link name=\"l2\"><visual><geometry><sphere radius=\"1\"/></geometry><material name=\"m\"><color rgba=\"1 0 0\"/></material></visual></link>",
            ),
            "<link name=\"l2\">",
            "link `l2` <color> rgba",
            "not 4",
        ),
        (
            hand_with("</robot>", "  <material name=\"red\"><color rgba=\"1 0 0 x\"/></material>\n</robot>"),
            "<material name=\"red\">",
            "<color> rgba",
            "not a number",
        ),
        // Unknown joint types, anywhere in the file (also off the chain).
        (
            hand_with("<joint name=\"camera_joint\" type=\"fixed\">", "<joint name=\"camera_joint\" type=\"hinge\">"),
            "<joint name=\"camera_joint\"",
            "joint `camera_joint`",
            "unknown joint type `hinge`",
        ),
        // An element given twice.
        (
            hand_with(
                "<axis xyz=\"0 0 1\"/>\n    <limit",
                "<axis xyz=\"0 0 1\"/>\n    <axis xyz=\"1 0 0\"/>\n    <limit",
            ),
            "<axis xyz=\"1 0 0\"/>",
            "joint `j2` <joint> <axis>",
            "a second <axis>",
        ),
        // Bad nesting.
        (
            hand_with("<link name=\"l2\"/>", "<link name=\"l2\"><visual></link>"),
            "<link name=\"l2\">",
            "xml",
            "does not match",
        ),
        // URDF 1.2 constraints.
        (
            v12(hand_with("effort=\"10\" velocity=\"1\"", "effort=\"-10\" velocity=\"1\"")),
            "effort=\"-10\"",
            "joint `j3` <limit> effort",
            "is negative",
        ),
        (
            v12(hand_with(
                "<link name=\"l2\"/>",
                "<link name=\"l2\"><visual><geometry><box size=\"1 0 1\"/></geometry></visual></link>",
            )),
            "<link name=\"l2\">",
            "link `l2` <box> size",
            "positive",
        ),
        (
            v12(hand_with(
                "<origin xyz=\"0 0.2 0\"/>",
                "<origin xyz=\"0 0.2 0\"/>\n    <limit lower=\"1\" upper=\"-1\"/>",
            )),
            "<limit lower=\"1\" upper=\"-1\"/>",
            "joint `camera_joint` <limit> upper",
            "below lower",
        ),
        // URDF 1.1 quaternions.
        (
            v11(hand_with(
                "<origin xyz=\"0 0.2 0\"/>",
                "<origin xyz=\"0 0.2 0\" rpy=\"0 0 0\" quat_xyzw=\"0 0 0 1\"/>",
            )),
            "quat_xyzw",
            "joint `camera_joint` <origin> quat_xyzw",
            "use one or the other",
        ),
        (
            v11(hand_with("<origin xyz=\"0 0.2 0\"/>", "<origin xyz=\"0 0.2 0\" quat_xyzw=\"0 0 1\"/>")),
            "quat_xyzw",
            "joint `camera_joint` <origin> quat_xyzw",
            "not 4",
        ),
    ];
    for (text, needle, field_part, msg_part) in cases {
        let loaded = urdf_from_str(&text, "h.urdf", "world", "l3", [0.0; 3]);
        assert!(loaded.is_err(), "{needle} ({msg_part}): loaded");
        let (path, line, field, msg) = input_err(loaded);
        assert_eq!(path, PathBuf::from("h.urdf"));
        assert_eq!(line, line_of(&text, needle), "{needle}: {field}: {msg}");
        assert!(field.contains(field_part) && msg.contains(msg_part), "{needle}: field `{field}`, message `{msg}`");
    }
}

/// URDF 1.1 `quat_xyzw` origins give the rotation of the quaternion; before 1.1 the attribute is
/// not URDF's and is ignored (as urdf-rs did).
#[test]
fn urdf_quaternion_origins_follow_the_version() {
    let h = std::f64::consts::FRAC_1_SQRT_2;
    let quat = format!("<origin xyz=\"0.1 0 0\" quat_xyzw=\"{h} 0 0 {h}\"/>");
    let text = hand_with("<origin xyz=\"0.1 0 0\" rpy=\"1.5707963267948966 0 0\"/>", &quat);
    let v11 = text.replacen("<robot name=\"hand_arm\">", "<robot name=\"hand_arm\" version=\"1.1\">", 1);
    let rpy = urdf_from_str(HAND, "h.urdf", "world", "l3", [0.0; 3]).unwrap();
    let q = urdf_from_str(&v11, "h.urdf", "world", "l3", [0.0; 3]).unwrap();
    let joints = [0.3, -0.4, 0.05];
    assert!(
        (planecal_core::kinematics::tool_pose(&rpy, rpy.values(), &joints).unwrap().translation
            - planecal_core::kinematics::tool_pose(&q, q.values(), &joints).unwrap().translation)
            .norm()
            < 1e-15
    );
    let old = urdf_from_str(&text, "h.urdf", "world", "l3", [0.0; 3]).unwrap();
    assert_eq!(old.value("j2.roll").unwrap(), 0.0);
}

/// A model file of many links: a repeated name is reported with both link numbers and the line of
/// the second, and a long chain of distinct names loads (the duplicate check is a map lookup per
/// link, not a scan of the earlier links).
#[test]
fn model_file_duplicate_link_names_name_both_links() {
    let link = |name: &str| {
        format!(
            "[[link]]\nname = \"{name}\"\nconvention = \"frame\"\njoint = \"revolute\"\nxyz = [0, 0, 0.1]\nrpy = [0, 0, 0]\naxis = [0, 0, 1]\n"
        )
    };
    let head = "name = \"chain\"\nunits = { length = \"m\", angle = \"rad\" }\n";
    let mut text = head.to_string();
    for k in 0..5000 {
        text.push_str(&link(&format!("l{k}")));
    }
    assert_eq!(model_from_toml_str(&text, "chain.toml").unwrap().n_joints(), 5000);
    text.push_str(&link("l17"));
    let (path, line, field, message) = input_err(model_from_toml_str(&text, "chain.toml"));
    assert_eq!(path, PathBuf::from("chain.toml"));
    assert_eq!(field, "link[l17].name");
    assert!(message.contains("links 18 and 5001"), "{message}");
    assert_eq!(line, 3 + 5000 * 7 + 1, "{message}");
}
