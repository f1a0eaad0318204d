//! Diagnosis of joint conventions before the fit (core): each hypothesis kind is found when
//! injected, nothing is named on a clean log, absorbed hypotheses are reported as such, MATE's
//! `q_1` is named from the unconverted data, and (release, `--ignored`) the rates over 100 random
//! cases each for UR5, Panda and PUMA.

use std::path::{Path, PathBuf};

use planecal_core::diagnose::{diagnose, Diagnosis, Hypothesis, Verdict};
use planecal_core::io::{load_data, load_urdf};
use planecal_core::measure::DataSet;
use planecal_core::KinematicModel;

#[path = "../benches/peers_common.rs"]
mod peers;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The log re-recorded under a convention error: the inverse of the hypothesis that fixes it.
fn inject(model: &KinematicModel, data: &DataSet, error: &Hypothesis) -> DataSet {
    let index = |j: &str| model.joints().iter().position(|x| x.name == j).expect("a joint of the model");
    let (j, f): (usize, Box<dyn Fn(f64) -> f64>) = match error {
        Hypothesis::Reversed { joint } => (index(joint), Box::new(|q| -q)),
        Hypothesis::ZeroOffset { joint, offset } => {
            let o = *offset;
            (index(joint), Box::new(move |q| q - o))
        }
        Hypothesis::DegreesDeclaredRadians { joint: Some(joint) } => (index(joint), Box::new(|q: f64| q.to_degrees())),
        other => panic!("not injected here: {other:?}"),
    };
    let mut out = DataSet::new(data.n_joints(), data.planes().to_vec());
    for i in 0..data.n_touches() {
        let (s, q) = data.touch(i);
        let mut q = q.to_vec();
        q[j] = f(q[j]);
        out.add_touch(s, &q).unwrap();
    }
    out
}

fn named(d: &Diagnosis) -> Option<&Hypothesis> {
    d.finding().map(|t| &t.hypothesis)
}

fn mate_model() -> KinematicModel {
    load_urdf(&repo().join("tests/data/mate/mate.urdf"), "Base", "end_effector", [0.0; 3]).unwrap()
}

#[test]
fn mate_unconverted_log_names_q1_reversed() {
    let m = mate_model();
    let d = repo().join("tests/data/mate");
    let loaded = load_data(&m, Some(&d.join("planes.toml")), &[d.join("touches.csv")], &[]).unwrap();
    let diag = diagnose(&m, &loaded.data).unwrap();
    for t in &diag.trials {
        eprintln!("{:<50} {:?} {:?} {}", t.description, t.rms.map(|r| r * 1e3), t.verdict, t.reason);
    }
    eprintln!("declared {}", diag.declared_rms * 1e3);
    assert_eq!(named(&diag), Some(&Hypothesis::Reversed { joint: "q_1".into() }));
    assert_eq!(diag.finding().unwrap().declaration, vec!["joint.q_1 = { sign = -1 }".to_string()]);
}
