//! Robots and touch data shared by the observability tests: the UR5 and Panda from the
//! URDFs in tests/data/urdf (example-robot-data), the study's PUMA, and touches made by an
//! "actual" robot (Newton projection of random joints onto each plane, then joint noise).
#![allow(dead_code)]

use planecal_core::kinematics::tool_pose;
use std::path::Path;

use planecal_core::io::load_urdf;
use planecal_core::measure::{DataSet, PlaneEntry};
use planecal_core::model::Model;
use planecal_core::simulate::{JointNoise, NoiseShape, stream_rng};

/// The study's joint noise (noise type I).
pub const NOISE: JointNoise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };

fn urdf(file: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/urdf").join(file)
}

/// The UR5, `base_link` → `tool0`, with the tool point `tool` (m, in `tool0`).
pub fn ur5(tool: [f64; 3]) -> Model {
    load_urdf(&urdf("ur5_robot.urdf"), "base_link", "tool0", tool).expect("tests/data/urdf/ur5_robot.urdf loads")
}

/// The Panda, `panda_link0` → `panda_link8`, with the tool point `tool` (m, in `panda_link8`).
pub fn panda(tool: [f64; 3]) -> Model {
    load_urdf(&urdf("panda.urdf"), "panda_link0", "panda_link8", tool).expect("tests/data/urdf/panda.urdf loads")
}

// The touch-making pieces the benchmarks already have (one definition: benches/peers_common.rs).
pub use super::peers::{actual_of, draw_q, onto_plane, planes as four_planes, puma};

/// `per_plane` touches on each of `planes` made by `actual`, with joint noise `noise`.
pub fn touches(actual: &Model, planes: Vec<PlaneEntry>, per_plane: usize, noise: &JointNoise, seed: u64) -> DataSet {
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
pub fn rms_difference(a: &Model, b: &Model, n: usize, seed: u64) -> f64 {
    let mut rng = stream_rng(seed, &[4]);
    let sum: f64 = (0..n)
        .map(|_| {
            let q = draw_q(a, &mut rng);
            (tool_pose(a, a.values(), &q).unwrap().translation - tool_pose(b, b.values(), &q).unwrap().translation)
                .norm_squared()
        })
        .sum();
    (sum / n as f64).sqrt()
}
