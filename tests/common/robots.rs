//! Robots and touch data shared by the observability tests: the UR5 and Panda from the
//! URDFs in tests/data/urdf (example-robot-data), the study's PUMA, and touches made by an
//! "actual" robot (Newton projection of random joints onto each plane, then joint noise).
#![allow(dead_code)]

use std::path::Path;

use nalgebra::Vector3;
use planecal_core::io::load_urdf;
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{puma560, KinematicModel, PumaOptions};
use planecal_core::simulate::{perturb, stream_rng, JointNoise, NoiseShape};
use rand::Rng;

/// The study's joint noise (noise type I).
pub const NOISE: JointNoise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };

fn urdf(file: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/urdf").join(file)
}

/// The UR5, `base_link` → `tool0`, with the tool point `tool` (m, in `tool0`).
pub fn ur5(tool: [f64; 3]) -> KinematicModel {
    load_urdf(&urdf("ur5_robot.urdf"), "base_link", "tool0", tool).expect("tests/data/urdf/ur5_robot.urdf loads")
}

/// The Panda, `panda_link0` → `panda_link8`, with the tool point `tool` (m, in `panda_link8`).
pub fn panda(tool: [f64; 3]) -> KinematicModel {
    load_urdf(&urdf("panda.urdf"), "panda_link0", "panda_link8", tool).expect("tests/data/urdf/panda.urdf loads")
}

/// The PUMA 560 of the study (24 study parameters free).
pub fn puma() -> KinematicModel {
    puma560(PumaOptions::default()).expect("built-in PUMA")
}

/// Four planes with no common point within the reach `scale` (m) of an arm.
pub fn four_planes(scale: f64, estimated: bool) -> Vec<PlaneEntry> {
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

/// Random joints within the limits (clamped to ±π).
pub fn draw_q(model: &KinematicModel, rng: &mut impl Rng) -> Vec<f64> {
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
pub fn onto_plane(model: &KinematicModel, plane: &Plane, q0: &[f64]) -> Option<Vec<f64>> {
    let mut q = q0.to_vec();
    let n = plane.normal();
    for _ in 0..30 {
        let (pose, jj) = model.joint_jacobian(&q).ok()?;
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
pub fn actual_of(nominal: &KinematicModel, seed: u64) -> KinematicModel {
    perturb(nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut stream_rng(seed, &[1])).unwrap()
}

/// `per_plane` touches on each of `planes` made by `actual`, with joint noise `noise`.
pub fn touches(actual: &KinematicModel, planes: Vec<PlaneEntry>, per_plane: usize, noise: &JointNoise, seed: u64) -> DataSet {
    let mut rng = stream_rng(seed, &[2]);
    let mut data = DataSet::new(actual.n_joints(), planes.clone());
    for (s, entry) in planes.iter().enumerate() {
        let mut placed = 0;
        for attempt in 0.. {
            if placed == per_plane {
                break;
            }
            assert!(attempt < 1000 * per_plane, "plane `{}` is out of reach of {}", entry.name, actual.name());
            let q0 = draw_q(actual, &mut rng);
            if let Some(q) = onto_plane(actual, &entry.plane, &q0) {
                data.add_touch(s, &noise.apply(&q, &mut rng)).unwrap();
                placed += 1;
            }
        }
    }
    data
}

/// Mean squared tool-point difference (m², as RMS²) of two models over `n` random configurations.
pub fn rms_difference(a: &KinematicModel, b: &KinematicModel, n: usize, seed: u64) -> f64 {
    let mut rng = stream_rng(seed, &[4]);
    let sum: f64 = (0..n)
        .map(|_| {
            let q = draw_q(a, &mut rng);
            (a.tool_point(&q).unwrap() - b.tool_point(&q).unwrap()).norm_squared()
        })
        .sum();
    (sum / n as f64).sqrt()
}
