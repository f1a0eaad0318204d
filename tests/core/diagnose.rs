//! Diagnosis of joint conventions before the fit (core): each hypothesis kind is found when
//! injected, nothing is named on a clean log, absorbed hypotheses are reported as such, MATE's
//! `q_1` is named from the unconverted data, and (`--ignored`) the rates over 100 random cases each
//! for UR5, Panda and PUMA.

use std::path::{Path, PathBuf};

use planecal_core::Model;
use planecal_core::diagnose::{Diagnosis, Hypothesis, Verdict, diagnose};
use planecal_core::io::{load_data, load_urdf};
use planecal_core::measure::DataSet;
use planecal_core::simulate::stream_rng;
use rand::Rng;
use rayon::prelude::*;

use crate::common::peers;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The log re-recorded under a convention error: the inverse of the hypothesis that fixes it.
fn inject(model: &Model, data: &DataSet, error: &Hypothesis) -> DataSet {
    let index = |j: &str| vec![model.joints().iter().position(|x| x.name == j).expect("a joint of the model")];
    let (js, f): (Vec<usize>, Box<dyn Fn(f64) -> f64>) = match error {
        Hypothesis::Reversed { joint } => (index(joint), Box::new(|q| -q)),
        Hypothesis::ZeroOffset { joint, offset } => {
            let o = *offset;
            (index(joint), Box::new(move |q| q - o))
        }
        Hypothesis::DegreesDeclaredRadians { joint: Some(joint) } => (index(joint), Box::new(|q: f64| q.to_degrees())),
        Hypothesis::DegreesDeclaredRadians { joint: None } => {
            ((0..model.n_joints()).collect(), Box::new(|q: f64| q.to_degrees()))
        }
        other => panic!("not injected here: {other:?}"),
    };
    let mut out = DataSet::new(data.n_joints(), data.planes().to_vec());
    for i in 0..data.n_touches() {
        let (s, q) = data.touch(i);
        let mut q = q.to_vec();
        for &j in &js {
            q[j] = f(q[j]);
        }
        out.add_touch(s, &q).unwrap();
    }
    out
}

fn named(d: &Diagnosis) -> Option<&Hypothesis> {
    d.finding().map(|t| &t.hypothesis)
}

fn mate_model() -> Model {
    load_urdf(&repo().join("tests/data/mate/mate.urdf"), "Base", "end_effector", [0.0; 3]).unwrap()
}

#[test]
fn mate_unconverted_log_names_q1_reversed() {
    let m = mate_model();
    let d = repo().join("tests/data/mate");
    let loaded = load_data(&m, Some(&d.join("planes.toml")), &[d.join("touches.csv")], &[]).unwrap();
    let diag = diagnose(&m, &loaded.data).unwrap();
    assert_eq!(named(&diag), Some(&Hypothesis::Reversed { joint: "q_1".into() }));
    assert_eq!(diag.finding().unwrap().declaration, vec!["joint.q_1 = { sign = -1 }".to_string()]);
}

/// One simulated case: the clean log and the log with one injected convention error.
struct Case {
    arm: &'static str,
    injected: Hypothesis,
    clean: Diagnosis,
    corrupted: Diagnosis,
}

impl Case {
    /// Whether the data can show the injected error under the stated rule: it raises the RMS
    /// after the base registration ≥ 3× and by ≥ 1 mm, and it is not a first-joint zero offset
    /// (a rigid motion of the base). Judged on the data, not on the diagnosis's verdicts.
    fn distinguishable(&self, model: &Model) -> bool {
        let first = &model.joints()[0].name;
        let absorbed = matches!(&self.injected, Hypothesis::ZeroOffset { joint, .. } if joint == first);
        let (c, x) = (self.clean.declared_rms, self.corrupted.declared_rms);
        !absorbed && x >= 3.0 * c && x - c >= 1e-3
    }

    /// Whether the diagnosis named the injected error (or a hypothesis it lists as equivalent).
    fn named_right(&self) -> bool {
        self.corrupted.finding().is_some_and(|f| f.hypothesis == self.injected)
            || (self.corrupted.finding.is_some()
                && self.corrupted.with_verdict(Verdict::Equivalent).any(|t| t.hypothesis == self.injected))
    }
}

/// Case `seed` of `arm`: actual = nominal ± 1 mm / 0.1°, 3 or 4 known planes, `per_plane`
/// touches each with 50 µrad joint noise, one random convention error (a joint reversed, a ±90°
/// zero shift, a column in degrees declared rad).
fn case(arm: &'static str, nominal: &Model, seed: u64, per_plane: usize) -> Case {
    let mut rng = stream_rng(seed, &[15]);
    let mut planes = peers::planes(1.0, false);
    planes.truncate(rng.random_range(3..=4));
    let n = per_plane * planes.len();
    let actual = peers::actual_of(nominal, seed);
    let data = peers::touches(&actual, planes, n, seed);
    let joint = nominal.joints()[rng.random_range(0..nominal.n_joints())].name.clone();
    let injected = match rng.random_range(0..3) {
        0 => Hypothesis::Reversed { joint },
        1 => Hypothesis::ZeroOffset { joint, offset: if rng.random_bool(0.5) { 90f64 } else { -90f64 }.to_radians() },
        _ => Hypothesis::DegreesDeclaredRadians { joint: Some(joint) },
    };
    let clean = diagnose(nominal, &data).unwrap();
    let corrupted = diagnose(nominal, &inject(nominal, &data, &injected)).unwrap();
    Case { arm, injected, clean, corrupted }
}

fn arms() -> Vec<(&'static str, Model)> {
    vec![("UR5", peers::ur5()), ("Panda", peers::panda()), ("PUMA", peers::puma())]
}

#[test]
fn each_injected_kind_is_named_and_a_clean_log_names_none() {
    // One case per kind: the rates over 300 cases are the ignored test below.
    let (_, ur5) = arms().remove(0);
    let actual = peers::actual_of(&ur5, 7);
    let data = peers::touches(&actual, peers::planes(1.0, false), 48, 7);
    let clean = diagnose(&ur5, &data).unwrap();
    assert!(clean.finding.is_none(), "clean log: {:?}", clean.finding().map(|t| &t.description));
    assert!(clean.not_tested.iter().all(|s| s.contains("degrees")), "{:?}", clean.not_tested);
    let cases = [
        Hypothesis::Reversed { joint: "elbow_joint".into() },
        Hypothesis::ZeroOffset { joint: "wrist_1_joint".into(), offset: 90f64.to_radians() },
        Hypothesis::DegreesDeclaredRadians { joint: Some("shoulder_lift_joint".into()) },
        // A whole log in degrees declared rad (the issue: it only gave "fit diverged").
        Hypothesis::DegreesDeclaredRadians { joint: None },
    ];
    for h in cases {
        let d = diagnose(&ur5, &inject(&ur5, &data, &h)).unwrap();
        let f = d.finding().unwrap_or_else(|| panic!("{h:?} not named"));
        assert_eq!(f.hypothesis, h);
        assert!(d.declared_rms > 3.0 * f.rms.unwrap() && !f.declaration.is_empty());
    }
    // A first-joint zero shift is a base rotation: indistinguishable, never a finding.
    let shifted =
        inject(&ur5, &data, &Hypothesis::ZeroOffset { joint: "shoulder_pan_joint".into(), offset: 90f64.to_radians() });
    let d = diagnose(&ur5, &shifted).unwrap();
    assert!(d.finding.is_none());
    assert!(
        d.with_verdict(Verdict::Indistinguishable)
            .any(|t| t.description.contains("shoulder_pan_joint") && t.description.contains("+90"))
    );
}

#[test]
fn a_large_log_is_diagnosed_on_a_spread_sample_and_the_error_still_named() {
    // Beyond DIAGNOSIS_READINGS each hypothesis is scored on a spread sample (a 10⁶-touch log
    // took 45–55 s to diagnose in full): the sample stays small and the error is still found.
    let (_, ur5) = arms().remove(0);
    let actual = peers::actual_of(&ur5, 11);
    let data = peers::touches(&actual, peers::planes(1.0, false), 48, 11);
    let mut large = DataSet::new(data.n_joints(), data.planes().to_vec());
    while large.n_touches() <= 2 * planecal_core::diagnose::DIAGNOSIS_READINGS {
        for i in 0..data.n_touches() {
            let (s, q) = data.touch(i);
            large.add_touch(s, q).unwrap();
        }
    }
    let h = Hypothesis::Reversed { joint: "elbow_joint".into() };
    let d = diagnose(&ur5, &inject(&ur5, &large, &h)).unwrap();
    assert!(
        d.readings <= planecal_core::diagnose::DIAGNOSIS_READINGS + 20 * data.planes().len(),
        "{} readings scored",
        d.readings
    );
    assert_eq!(d.finding().map(|t| &t.hypothesis), Some(&h));
    assert!(diagnose(&ur5, &large).unwrap().finding.is_none());
}

/// The Must-show rates (`scripts/test-all` runs it):
/// `cargo test -p planecal-core --test integration -- diagnose:: --ignored`.
#[test]
#[ignore = "300 simulated cases; run by scripts/test-all with -- diagnose:: --ignored"]
fn diagnosis_rates_over_100_random_cases_per_arm() {
    const CASES: u64 = 100;
    let start = std::time::Instant::now();
    for (arm, model) in arms() {
        let cases: Vec<Case> = (0..CASES).into_par_iter().map(|seed| case(arm, &model, 1000 + seed, 40)).collect();
        let clean_none = cases.iter().filter(|c| c.clean.finding.is_none()).count();
        let distinguishable: Vec<&Case> = cases.iter().filter(|c| c.distinguishable(&model)).collect();
        let right = distinguishable.iter().filter(|c| c.named_right()).count();
        let absorbed_named = cases
            .iter()
            .filter(|c| !c.distinguishable(&model) && c.corrupted.finding.is_some() && !c.named_right())
            .count();
        eprintln!(
            "{}: clean logs naming none {clean_none}/{CASES}; injected: {} distinguishable, named right {right}; {} not distinguishable ({absorbed_named} with a wrong name)",
            cases[0].arm,
            distinguishable.len(),
            cases.len() - distinguishable.len()
        );
        for c in cases.iter().filter(|c| !c.distinguishable(&model)) {
            eprintln!(
                "  not distinguishable: {:?} ({:.3} mm clean, {:.3} mm injected)",
                c.injected,
                c.clean.declared_rms * 1e3,
                c.corrupted.declared_rms * 1e3
            );
        }
        for c in distinguishable.iter().filter(|c| !c.named_right()) {
            eprintln!("  missed {:?}: named {:?}", c.injected, c.corrupted.finding().map(|t| &t.description));
        }
        assert!(clean_none >= 95, "{arm}: {clean_none} of {CASES} clean logs name nothing");
        assert!(distinguishable.len() >= 60, "{arm}: only {} distinguishable cases", distinguishable.len());
        assert!(right * 100 >= 95 * distinguishable.len(), "{arm}: {right} of {} named right", distinguishable.len());
        assert!(absorbed_named <= 5, "{arm}: {absorbed_named} indistinguishable cases named a wrong hypothesis");
    }
    eprintln!("300 cases in {:.1} s", start.elapsed().as_secs_f64());
}
