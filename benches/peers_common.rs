//! Shared by `benches/peers_rust.rs` and `benches/calib_scale.rs`: the three arms (PUMA 560,
//! UR5 and Panda from inline URDF joint origins), plane set-ups, and data generators.
//!
//! The UR5 and Panda joint origins, axes and limits are the numbers of example-robot-data's
//! `ur_description/urdf/ur5_robot.urdf` and `panda_description/urdf/panda.urdf` (only the
//! kinematic chain is kept: no inertials, meshes or transmissions).
//!
//! Touches are generated without the sampler's IK: a random joint vector within the limits is
//! pulled onto the plane by Newton steps on the scalar constraint `nᵀr(q) + d = 0` (minimum-norm
//! step along `∂(nᵀr)/∂q`), which converges in a few FK evaluations; that keeps 10⁶ touches
//! cheap to make. Every reading then gets 50 µrad of uniform joint noise (σ = 50 µrad).

#![allow(dead_code)]

use nalgebra::Vector3;
use planecal_core::Model;
use planecal_core::identify::{FitOptions, calibrate};
use planecal_core::io::urdf_from_str;
use planecal_core::kinematics::{joint_jacobian, tool_pose};
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{PumaOptions, puma560};
use planecal_core::simulate::{
    JointNoise, NoiseShape, PAPER_STUDY, Sampling, Scenario, perturb, place_touches, stream_rng,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// UR5 (example-robot-data `ur5_robot.urdf`), chain `base_link → ee_link`.
pub const UR5_URDF: &str = r#"<?xml version="1.0"?>
<robot name="ur5">
  <link name="base_link"/><link name="shoulder_link"/><link name="upper_arm_link"/><link name="forearm_link"/>
  <link name="wrist_1_link"/><link name="wrist_2_link"/><link name="wrist_3_link"/><link name="ee_link"/>
  <joint name="shoulder_pan_joint" type="revolute">
    <parent link="base_link"/><child link="shoulder_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.089159"/><axis xyz="0 0 1"/>
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15"/>
  </joint>
  <joint name="shoulder_lift_joint" type="revolute">
    <parent link="shoulder_link"/><child link="upper_arm_link"/>
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.13585 0.0"/><axis xyz="0 1 0"/>
    <limit effort="150.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.15"/>
  </joint>
  <joint name="elbow_joint" type="revolute">
    <parent link="upper_arm_link"/><child link="forearm_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 -0.1197 0.425"/><axis xyz="0 1 0"/>
    <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15"/>
  </joint>
  <joint name="wrist_1_joint" type="revolute">
    <parent link="forearm_link"/><child link="wrist_1_link"/>
    <origin rpy="0.0 1.57079632679 0.0" xyz="0.0 0.0 0.39225"/><axis xyz="0 1 0"/>
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2"/>
  </joint>
  <joint name="wrist_2_joint" type="revolute">
    <parent link="wrist_1_link"/><child link="wrist_2_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.093 0.0"/><axis xyz="0 0 1"/>
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2"/>
  </joint>
  <joint name="wrist_3_joint" type="revolute">
    <parent link="wrist_2_link"/><child link="wrist_3_link"/>
    <origin rpy="0.0 0.0 0.0" xyz="0.0 0.0 0.09465"/><axis xyz="0 1 0"/>
    <limit effort="28.0" lower="-6.28318530718" upper="6.28318530718" velocity="3.2"/>
  </joint>
  <joint name="ee_fixed_joint" type="fixed">
    <parent link="wrist_3_link"/><child link="ee_link"/>
    <origin rpy="0.0 0.0 1.57079632679" xyz="0.0 0.0823 0.0"/>
  </joint>
</robot>
"#;

/// Franka Panda (example-robot-data `panda.urdf`), chain `panda_link0 → panda_link8`.
pub const PANDA_URDF: &str = r#"<?xml version="1.0"?>
<robot name="panda">
  <link name="panda_link0"/><link name="panda_link1"/><link name="panda_link2"/><link name="panda_link3"/>
  <link name="panda_link4"/><link name="panda_link5"/><link name="panda_link6"/><link name="panda_link7"/>
  <link name="panda_link8"/>
  <joint name="panda_joint1" type="revolute">
    <origin rpy="0 0 0" xyz="0 0 0.333"/><parent link="panda_link0"/><child link="panda_link1"/>
    <axis xyz="0 0 1"/><limit effort="87.0" lower="-2.8973" upper="2.8973" velocity="2.175"/>
  </joint>
  <joint name="panda_joint2" type="revolute">
    <origin rpy="-1.5707963267948966 0 0" xyz="0 0 0"/><parent link="panda_link1"/><child link="panda_link2"/>
    <axis xyz="0 0 1"/><limit effort="87.0" lower="-1.7628" upper="1.7628" velocity="2.175"/>
  </joint>
  <joint name="panda_joint3" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0 -0.316 0"/><parent link="panda_link2"/><child link="panda_link3"/>
    <axis xyz="0 0 1"/><limit effort="87.0" lower="-2.8973" upper="2.8973" velocity="2.175"/>
  </joint>
  <joint name="panda_joint4" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0.0825 0 0"/><parent link="panda_link3"/><child link="panda_link4"/>
    <axis xyz="0 0 1"/><limit effort="87.0" lower="-3.0718" upper="-0.0698" velocity="2.175"/>
  </joint>
  <joint name="panda_joint5" type="revolute">
    <origin rpy="-1.5707963267948966 0 0" xyz="-0.0825 0.384 0"/><parent link="panda_link4"/><child link="panda_link5"/>
    <axis xyz="0 0 1"/><limit effort="12.0" lower="-2.8973" upper="2.8973" velocity="2.61"/>
  </joint>
  <joint name="panda_joint6" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0 0 0"/><parent link="panda_link5"/><child link="panda_link6"/>
    <axis xyz="0 0 1"/><limit effort="12.0" lower="-0.0175" upper="3.7525" velocity="2.61"/>
  </joint>
  <joint name="panda_joint7" type="revolute">
    <origin rpy="1.5707963267948966 0 0" xyz="0.088 0 0"/><parent link="panda_link6"/><child link="panda_link7"/>
    <axis xyz="0 0 1"/><limit effort="12.0" lower="-2.8973" upper="2.8973" velocity="2.61"/>
  </joint>
  <joint name="panda_joint8" type="fixed">
    <origin rpy="0 0 0" xyz="0 0 0.107"/><parent link="panda_link7"/><child link="panda_link8"/>
  </joint>
</robot>
"#;

/// Tool point of the UR5: a probe 10 cm along `ee_link`'s x axis (the flange normal) and 5 cm
/// off it (a tip on the last joint's axis would make that joint invisible to the touches).
pub const UR5_TOOL: [f64; 3] = [0.1, 0.0, 0.05];
/// Tool point of the Panda: the hand's TCP height (0.1034 m along `panda_link8`'s z axis), 5 cm
/// off the last joint's axis for the same reason.
pub const PANDA_TOOL: [f64; 3] = [0.05, 0.0, 0.1034];

/// The UR5 with every parameter of the six joint frames free (6 origin + 1 offset each: 42).
pub fn ur5() -> Model {
    let m = urdf_from_str(UR5_URDF, "ur5.urdf", "base_link", "ee_link", UR5_TOOL).expect("inline UR5 URDF");
    m.with_free_only(&["shoulder_*", "elbow_*", "wrist_*"]).expect("UR5 joint names")
}

/// The Panda with every parameter of the seven joint frames free (49).
pub fn panda() -> Model {
    let m =
        urdf_from_str(PANDA_URDF, "panda.urdf", "panda_link0", "panda_link8", PANDA_TOOL).expect("inline Panda URDF");
    m.with_free_only(&[
        "panda_joint1.*",
        "panda_joint2.*",
        "panda_joint3.*",
        "panda_joint4.*",
        "panda_joint5.*",
        "panda_joint6.*",
        "panda_joint7.*",
    ])
    .expect("Panda joint names")
}

/// The PUMA 560 of the study (24 study parameters free).
pub fn puma() -> Model {
    puma560(PumaOptions::default()).expect("built-in PUMA")
}

/// Four planes with no common point (three would leave the scale about their meeting point
/// unobservable), placed in the reach of the arm: `scale` ≈ its reach (m).
pub fn planes(scale: f64, estimated: bool) -> Vec<PlaneEntry> {
    let p = |name: &str, n: [f64; 3], through: [f64; 3]| {
        let n = Vector3::from(n).normalize();
        let x = Vector3::from(through) * scale;
        PlaneEntry { name: name.into(), plane: Plane::new(n, -n.dot(&x)).unwrap(), estimated }
    };
    vec![
        p("floor", [0.0, 0.0, 1.0], [0.0, 0.0, 0.15]),
        p("wall_x", [1.0, 0.0, 0.0], [0.45, 0.0, 0.0]),
        p("wall_y", [0.0, 1.0, 0.0], [0.0, 0.45, 0.0]),
        p("slope", [1.0, 1.0, 1.0], [0.35, 0.35, 0.45]),
    ]
}

/// Random joints within the limits, clamped to ±π (so random draws stay in a sensible range
/// for 2π-limited arms).
pub fn draw_q(model: &Model, rng: &mut impl Rng) -> Vec<f64> {
    model
        .joints()
        .iter()
        .map(|j| {
            let (lo, hi) = (j.limits.0.max(-std::f64::consts::PI), j.limits.1.min(std::f64::consts::PI));
            rng.random_range(lo..hi)
        })
        .collect()
}

/// Newton projection of `q0` onto the plane (true joints of a touch), or `None`.
pub fn onto_plane(model: &Model, plane: &Plane, q0: &[f64]) -> Option<Vec<f64>> {
    let mut q = q0.to_vec();
    let n = plane.normal();
    for _ in 0..30 {
        let (pose, jj) = joint_jacobian(model, model.values(), &q).ok()?;
        let f = plane.signed_distance(&pose.translation);
        if f.abs() < 1e-13 {
            return model.within_limits(&q).then_some(q);
        }
        let g: Vec<f64> = (0..q.len()).map(|j| n.x * jj[(0, j)] + n.y * jj[(1, j)] + n.z * jj[(2, j)]).collect();
        let gg: f64 = g.iter().map(|x| x * x).sum();
        if gg < 1e-6 {
            return None;
        }
        let step = (f / gg).clamp(-2.0, 2.0);
        q.iter_mut().zip(&g).for_each(|(qj, gj)| *qj -= step * gj);
    }
    None
}

/// The "actual" robot: `nominal` with its free parameters moved by up to 1 mm / 0.1°.
pub fn actual_of(nominal: &Model, seed: u64) -> Model {
    perturb(nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut stream_rng(seed, &[1])).unwrap()
}

pub const NOISE: JointNoise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };

/// `n` touches spread round-robin over `planes`, made by `actual`, with joint noise (parallel,
/// reproducible: touch `i` uses its own random stream).
pub fn touches(actual: &Model, planes: Vec<PlaneEntry>, n: usize, seed: u64) -> DataSet {
    let np = planes.len();
    let readings: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng: ChaCha8Rng = stream_rng(seed, &[2, i as u64]);
            let plane = &planes[i % np].plane;
            loop {
                let q0 = draw_q(actual, &mut rng);
                if let Some(q) = onto_plane(actual, plane, &q0) {
                    return NOISE.apply(&q, &mut rng);
                }
            }
        })
        .collect();
    let mut data = DataSet::new(actual.n_joints(), planes);
    for (i, q) in readings.iter().enumerate() {
        data.add_touch(i % np, q).unwrap();
    }
    data
}

/// `n` point measurements by `actual` (random joints within limits, exact tool point, then
/// joint noise on the reading).
pub fn points(actual: &Model, n: usize, seed: u64) -> DataSet {
    let readings: Vec<(Vec<f64>, Vector3<f64>)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let mut rng: ChaCha8Rng = stream_rng(seed, &[3, i as u64]);
            let q = draw_q(actual, &mut rng);
            let target = tool_pose(actual, actual.values(), &q).unwrap().translation;
            (NOISE.apply(&q, &mut rng), target)
        })
        .collect();
    let mut data = DataSet::new(actual.n_joints(), vec![]);
    for (q, t) in &readings {
        data.add_point(q, *t).unwrap();
    }
    data
}

/// Random touches (not on the planes: for timing the Jacobian only).
pub fn random_touches(model: &Model, planes: Vec<PlaneEntry>, n: usize) -> DataSet {
    let mut rng = stream_rng(99, &[]);
    let np = planes.len();
    let mut data = DataSet::new(model.n_joints(), planes);
    for i in 0..n {
        data.add_touch(i % np, &draw_q(model, &mut rng)).unwrap();
    }
    data
}

/// Random point measurements at the model's own tool points (for timing the Jacobian only).
pub fn random_points(model: &Model, n: usize) -> DataSet {
    let mut rng = stream_rng(98, &[]);
    let mut data = DataSet::new(model.n_joints(), vec![]);
    for _ in 0..n {
        let q = draw_q(model, &mut rng);
        data.add_point(&q, tool_pose(model, model.values(), &q).unwrap().translation).unwrap();
    }
    data
}

/// 1024 random joint vectors within the limits (the per-touch Jacobian benchmark cycles them).
pub fn configs(model: &Model) -> Vec<Vec<f64>> {
    let mut rng = stream_rng(560, &[]);
    (0..1024).map(|_| draw_q(model, &mut rng)).collect()
}

/// Mean and max tool-point error (m) of `model` against `actual` over `n` random configurations.
pub fn point_error(model: &Model, actual: &Model, n: usize) -> (f64, f64) {
    let mut rng = stream_rng(12345, &[]);
    let mut sum = 0.0f64;
    let mut max = 0.0f64;
    for _ in 0..n {
        let q = draw_q(actual, &mut rng);
        let e = (tool_pose(model, model.values(), &q).unwrap().translation
            - tool_pose(actual, actual.values(), &q).unwrap().translation)
            .norm();
        sum += e;
        max = max.max(e);
    }
    (sum / n as f64, max)
}

/// The study's set-up I: 120 touches on three known planes, 24 parameters (as `benches/fit.rs`).
pub fn paper_problem() -> (Model, Model, DataSet) {
    let scenario = Scenario::from_toml(PAPER_STUDY, std::path::Path::new("paper")).unwrap();
    let nominal = puma();
    let mut rng = stream_rng(7, &[0]);
    let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let planes: Vec<PlaneEntry> = scenario.setups[0]
        .planes
        .iter()
        .map(|p| PlaneEntry { name: p.name.clone(), plane: p.plane(), estimated: false })
        .collect();
    let mut data = DataSet::new(nominal.n_joints(), planes.clone());
    for (s, p) in planes.iter().enumerate() {
        for q in place_touches(&actual, &p.plane, 40, &Sampling::default(), &mut rng).unwrap().joints {
            data.add_touch(s, &NOISE.apply(&q, &mut rng)).unwrap();
        }
    }
    (nominal, actual, data)
}

/// A calibration set-up by name: (nominal, actual, data).
pub fn setup(name: &str, n: usize) -> (Model, Model, DataSet) {
    match name {
        "paper_puma560" => paper_problem(),
        "ur5_planes" => {
            let nominal = ur5();
            let actual = actual_of(&nominal, 5);
            let data = touches(&actual, planes(1.0, false), n, 5);
            (nominal, actual, data)
        }
        "ur5_points" => {
            let nominal = ur5();
            let actual = actual_of(&nominal, 5);
            let data = points(&actual, n, 5);
            (nominal, actual, data)
        }
        _ => unreachable!(),
    }
}

pub fn describe(name: &str, n: usize, nominal: &Model, actual: &Model, data: &DataSet) {
    let t = std::time::Instant::now();
    let cal = calibrate(nominal, data, &FitOptions::default()).unwrap();
    let dt = t.elapsed();
    let (mean0, max0) = point_error(nominal, actual, 2000);
    let (mean, max) = point_error(cal.calibrated_model(), actual, 2000);
    eprintln!(
        "[{name} n={n}] {} rows, {} columns, {} estimated, {} iterations, {:?}; tool-point error vs actual: nominal {:.3}/{:.3} mm, calibrated {:.4}/{:.4} mm (mean/max); one run {:.1} ms",
        data.n_rows(),
        cal.observability.columns.len(),
        cal.estimated.len(),
        cal.iterations,
        cal.termination,
        mean0 * 1e3,
        max0 * 1e3,
        mean * 1e3,
        max * 1e3,
        dt.as_secs_f64() * 1e3
    );
}
