//! Model selection on real data (issue 9): the CTU Motoman MA1400 right arm touching three
//! unknown planes (the `no_leica_*` contact files), with the chosen model checked against the
//! laser tracker (`leica_right_hand_6x6x6`, `updated_leica_dataset`). See docs/model-selection.md.
//!
//! The data states no licence: it is read from ../shared/data/ctu_motoman_ma1400 (relative to
//! the workspace root) at run time, converted into a temporary directory, never copied into
//! the project. Without it the test prints a note and passes.
//!
//! What it asserts is what the runs showed: every candidate lowers the held-out plane
//! residuals, yet every one makes the robot less accurate on the tracker; the selection's
//! guard fires (k-fold and leave-one-plane-out), so planecal's prediction and the tracker agree.
//! It also pins why the guard needs the attested nominal error: the fit's own correction
//! (39.6 mm RMS) is larger than its predicted error (8 mm RMS), so that test alone would ship it.
//!
//! Issue 15: the ladder that stops at "+ tool" (k-fold) used to ship a model the tracker finds
//! worse; the leave-one-plane-out vote now refuses it. And the tracker grid itself is point data
//! that gets a selection (k-fold over poses) whose held-out RMS matches an independent tracker
//! calibration's, and a guard that refuses to extrapolate the grid fit to the workspace.

use planecal_core::kinematics::tool_pose;
use std::path::Path;

use crate::common::ctu;

use nalgebra::Vector3;
use planecal_core::Model;
use planecal_core::identify::{FitOptions, Termination, calibrate};
use planecal_core::io::{load_data, load_model_file};
use planecal_core::measure::DataSet;
use planecal_core::register::register_base;
use planecal_core::select::{Candidate, Folds, Selection, pose_ids, predicted_accuracy, select_model};

use ctu::{convert, data_dir};

/// The candidate ladder of docs/model-selection.md. Held out of every candidate: the gauge of
/// three estimated planes (`S.theta`, `S.d`, the torso `E.*`), the scale (`L.a`), the tool length
/// (`tool.z`, `T.d`, degenerate with the plane offsets) and the parameters that are redundant
/// with the on-axis EE1 tip (`T.a` ~ `tool.x`, `T.alpha` ~ `tool.y`).
const OFFSETS: &[&str] = &["L.theta", "U.theta", "R.theta", "B.theta", "T.theta"];
const TOOL: &[&str] = &["tool.x", "tool.y"];
const LENGTHS: &[&str] = &["S.a", "U.a", "U.d", "R.a", "R.d", "B.a", "B.d"];
const TWISTS: &[&str] = &["S.alpha", "L.alpha", "L.beta", "U.alpha", "R.alpha", "B.alpha"];

fn ladder() -> Vec<Candidate> {
    let mut out = vec![];
    let mut names: Vec<String> = vec![];
    for (label, add) in [("joint offsets", OFFSETS), ("+ tool", TOOL), ("+ link lengths", LENGTHS), ("full", TWISTS)] {
        names.extend(add.iter().map(|s| s.to_string()));
        out.push(Candidate { name: label.into(), parameters: names.clone() });
    }
    out
}

/// Tracker points: joints and the measured reflector position (tracker frame).
struct Points(Vec<(Vec<f64>, Vector3<f64>)>);

impl Points {
    fn load(model: &Model, path: &Path) -> Points {
        let data = load_data(model, None, &[], &[path.to_path_buf()]).unwrap().data;
        Points(
            (0..data.n_points())
                .map(|i| {
                    let (q, t) = data.point(i);
                    (q.to_vec(), t)
                })
                .collect(),
        )
    }
    fn subset(&self, keep: &[usize]) -> Points {
        Points(keep.iter().map(|&i| self.0[i].clone()).collect())
    }
}

/// Error norms |measured − model| of the reflector after fitting the tracker-to-base rigid
/// transform (robot fixed), as `planecal verify --tool-point LR1 --fit-base` does.
fn tracker_errors(model: &Model, lr1: [f64; 3], pts: &Points) -> Vec<f64> {
    let mut m = model.clone();
    for (name, v) in ["tool.x", "tool.y", "tool.z"].iter().zip(lr1) {
        m = m.with_value(name, v).unwrap();
    }
    m = m.with_free_only(&[]).unwrap();
    let mut data = DataSet::new(m.n_joints(), vec![]);
    for (q, t) in &pts.0 {
        data.add_point(q, *t).unwrap();
    }
    let reg = register_base(&m, &data, &FitOptions::default()).unwrap();
    assert!(matches!(reg.termination, Termination::Converged(_)), "tracker registration: {:?}", reg.termination);
    let fitted = reg.calibrated_model();
    pts.0.iter().map(|(q, t)| (tool_pose(fitted, fitted.values(), q).unwrap().translation - t).norm()).collect()
}

/// (RMS, mean, max) in m.
fn summary(e: &[f64]) -> (f64, f64, f64) {
    let n = e.len() as f64;
    (
        (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        e.iter().sum::<f64>() / n,
        e.iter().copied().fold(0.0, f64::max),
    )
}

fn median(e: &[f64]) -> f64 {
    let mut s = e.to_vec();
    s.sort_by(f64::total_cmp);
    let k = s.len() / 2;
    if s.len() % 2 == 1 { s[k] } else { 0.5 * (s[k - 1] + s[k]) }
}

/// The outlier rule of docs/model-selection.md: with the nominal model registered, drop the
/// points whose error exceeds 5× the median error; re-register on the rest; repeat until none.
fn drop_gross_outliers(nominal: &Model, lr1: [f64; 3], pts: &Points) -> Vec<usize> {
    let mut keep: Vec<usize> = (0..pts.0.len()).collect();
    loop {
        let e = tracker_errors(nominal, lr1, &pts.subset(&keep));
        let limit = 5.0 * median(&e);
        let next: Vec<usize> = keep.iter().zip(&e).filter(|&(_, &x)| x <= limit).map(|(&i, _)| i).collect();
        if next.len() == keep.len() {
            return keep;
        }
        keep = next;
    }
}

fn with_free(model: &Model, names: &[String]) -> Model {
    let pats: Vec<&str> = names.iter().map(String::as_str).collect();
    model.with_free_only(&pats).unwrap()
}

fn mm(x: f64) -> String {
    format!("{:.3}", x * 1e3)
}

#[test]
fn ctu_selection_guard_agrees_with_the_laser_tracker() {
    let Some(src) = data_dir() else {
        eprintln!(
            "skipped: ../shared/data/ctu_motoman_ma1400 is not there (the CTU data is read at run time, never copied)"
        );
        return;
    };
    let dir = std::env::temp_dir().join(format!("planecal-select-real-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let lr1 = convert(&src, &dir);
    let nominal = load_model_file(&dir.join("model.toml")).unwrap();
    let loaded = load_data(&nominal, Some(&dir.join("planes.toml")), &[dir.join("touches.csv")], &[]).unwrap();
    let data = loaded.data.clone();
    assert_eq!(data.n_touches(), 552);
    // The converter's `pose` column: one pose per point of each 5×5 pattern.
    let poses = pose_ids(loaded.touch_origins.iter().map(|o| o.pose.clone()));
    let n_poses = poses.iter().max().unwrap() + 1;
    eprintln!("{n_poses} poses for {} touches", data.n_touches());
    assert!((100..400).contains(&n_poses), "{n_poses} poses");
    let grid = Points::load(&nominal, &dir.join("grid.csv"));
    let updated_all = Points::load(&nominal, &dir.join("updated.csv"));
    assert_eq!((grid.0.len(), updated_all.0.len()), (212, 587));
    let keep = drop_gross_outliers(&nominal, lr1, &updated_all);
    let dropped = updated_all.0.len() - keep.len();
    assert!((1..=5).contains(&dropped), "{dropped} gross outliers dropped from the updated set");
    let updated = updated_all.subset(&keep);

    let nom_grid = summary(&tracker_errors(&nominal, lr1, &grid));
    let nom_upd = summary(&tracker_errors(&nominal, lr1, &updated));
    eprintln!("updated set: {dropped} of {} points dropped (> 5× median after registration)", updated_all.0.len());
    eprintln!(
        "nominal: 6x6x6 grid RMS/mean/max {} / {} / {} mm; updated {} / {} / {} mm",
        mm(nom_grid.0),
        mm(nom_grid.1),
        mm(nom_grid.2),
        mm(nom_upd.0),
        mm(nom_upd.1),
        mm(nom_upd.2)
    );
    assert!((0.30e-3..0.37e-3).contains(&nom_grid.0), "nominal grid RMS {}", nom_grid.0);

    // Every candidate fitted on all touches, checked on the tracker (the figures of the doc).
    let fit = FitOptions::default();
    let cands = ladder();
    let workspace = planecal_core::select::workspace_samples(&nominal, 500, 0);
    for c in &cands {
        let cal = calibrate(&with_free(&nominal, &c.parameters), &data, &fit).unwrap();
        let g = summary(&tracker_errors(cal.calibrated_model(), lr1, &grid));
        let u = summary(&tracker_errors(cal.calibrated_model(), lr1, &updated));
        let p = predicted_accuracy(&nominal, &cal, &workspace).unwrap();
        // How much of the correction is a rigid motion (which any registration absorbs).
        for (label, joints) in
            [("workspace", workspace.clone()), ("grid", grid.0.iter().map(|(q, _)| q.clone()).collect::<Vec<_>>())]
        {
            let a: Vec<Vector3<f64>> =
                joints.iter().map(|q| tool_pose(&nominal, nominal.values(), q).unwrap().translation).collect();
            let b: Vec<Vector3<f64>> = joints
                .iter()
                .map(|q| tool_pose(cal.calibrated_model(), cal.calibrated_model().values(), q).unwrap().translation)
                .collect();
            let t = planecal_core::register::rigid_fit(&b, &a).unwrap();
            let e: Vec<f64> = a.iter().zip(&b).map(|(x, y)| (t.rotation * y + t.translation - x).norm()).collect();
            eprintln!("    {label}: correction modulo a rigid motion {} mm RMS", mm(summary(&e).0));
        }
        eprintln!(
            "{:<15} {:?}: grid {} / {} / {} mm, updated {} / {} / {} mm; predicted {} mm RMS vs correction {} mm RMS",
            c.name,
            cal.termination,
            mm(g.0),
            mm(g.1),
            mm(g.2),
            mm(u.0),
            mm(u.1),
            mm(u.2),
            mm(p.rms_std),
            mm(p.rms_correction)
        );
        // The tracker: no planes-only candidate is more accurate than the nominal model.
        assert!(
            g.0 > nom_grid.0 && u.0 > nom_upd.0,
            "{}: grid {} vs {}, updated {} vs {}",
            c.name,
            g.0,
            nom_grid.0,
            u.0,
            nom_upd.0
        );
    }

    for folds in [Folds::KFold { k: 10, seed: 0 }, Folds::LeaveOnePlaneOut] {
        let sel: Selection = select_model(&nominal, &data, &cands, folds, Some(&poses), &fit, None).unwrap();
        for line in &sel.explanation {
            eprintln!("  {folds:?}: {line}");
        }
        let chosen = &sel.scores[sel.chosen];
        // The plane data say "better": a candidate beats the nominal model on held-out touches.
        assert_ne!(sel.chosen, 0, "{:#?}", sel.explanation);
        assert!(chosen.held_out_rms < 0.6 * sel.scores[0].held_out_rms, "{:#?}", sel.explanation);
        // The tracker says "worse" for the chosen fit.
        let cal = sel.calibration.as_ref().unwrap().calibrated_model();
        let (g, u) = (summary(&tracker_errors(cal, lr1, &grid)), summary(&tracker_errors(cal, lr1, &updated)));
        eprintln!(
            "  {folds:?}: chosen `{}`: tracker grid RMS {} mm (nominal {}), updated {} mm (nominal {})",
            chosen.candidate.name,
            mm(g.0),
            mm(nom_grid.0),
            mm(u.0),
            mm(nom_upd.0)
        );
        let tracker_says_worse = g.0 > nom_grid.0 && u.0 > nom_upd.0;
        // Agreement: the guard fires exactly when the tracker finds the calibration worse.
        assert_eq!(sel.guard.is_some(), tracker_says_worse, "guard {:?}; {:#?}", sel.guard, sel.explanation);
        assert!(tracker_says_worse);
        // Why: the predicted error is below the fit's own correction (that test alone would ship
        // it) but above the nominal error that the held-out touches attest.
        let p = sel.predicted.as_ref().unwrap();
        let calib = sel.calibration.as_ref().unwrap();
        for (label, pts) in [("grid", &grid), ("updated", &updated)] {
            let joints: Vec<Vec<f64>> = pts.0.iter().map(|(q, _)| q.clone()).collect();
            let at = predicted_accuracy(&nominal, calib, &joints).unwrap();
            eprintln!(
                "  {folds:?}: at the {label} poses (EE1 tip): predicted {} mm RMS, correction {} mm RMS",
                mm(at.rms_std),
                mm(at.rms_correction)
            );
        }
        let attested = p.attested_nominal_error.unwrap();
        assert!(p.rms_std < p.rms_correction && p.rms_std >= attested, "{p:?}");
        assert!(sel.guard.as_ref().unwrap().contains("attest"), "{:?}", sel.guard);
        assert_eq!(sel.votes.len(), 2, "both schemes vote: {:#?}", sel.votes);
    }

    // The ladder that stops at "+ tool", chosen under k-fold: the tracker finds it worse, and
    // the leave-one-plane-out vote refuses it (k-fold over touches alone shipped it).
    let short: Vec<Candidate> = cands[..2].to_vec();
    let sel = select_model(&nominal, &data, &short, Folds::KFold { k: 10, seed: 0 }, Some(&poses), &fit, None).unwrap();
    for line in &sel.explanation {
        eprintln!("  short ladder: {line}");
    }
    assert_eq!(sel.scores[sel.chosen].candidate.name, "+ tool", "{:#?}", sel.explanation);
    let cal = sel.calibration.as_ref().unwrap().calibrated_model();
    let (g, u) = (summary(&tracker_errors(cal, lr1, &grid)), summary(&tracker_errors(cal, lr1, &updated)));
    eprintln!(
        "  short ladder: chosen `+ tool`: tracker grid RMS {} mm (nominal {}), updated {} mm (nominal {})",
        mm(g.0),
        mm(nom_grid.0),
        mm(u.0),
        mm(nom_upd.0)
    );
    assert!(g.0 > nom_grid.0 && u.0 > nom_upd.0);
    let guard = sel.guard.as_deref().unwrap_or_else(|| panic!("shipped: {:#?}", sel.explanation));
    assert!(guard.contains("leave one plane out"), "{guard}");
    let p = sel.predicted.as_ref().unwrap();
    let kfold = &sel.votes[0];
    assert!(p.rms_std < kfold.attested_nominal_error, "k-fold alone would ship it: {p:?} {kfold:?}");

    grid_point_selection(&nominal, lr1, &grid, &updated);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Point data: the 6×6×6 tracker grid (a pure translation cube, constant orientation) with the
/// tool at the reflector LR1. Every candidate frees the base (the tracker frame), so the nominal
/// model is registered too. `T.theta` and the tool point are left out: with one orientation
/// they move the reflector like the base translation does.
fn grid_point_selection(nominal: &Model, lr1: [f64; 3], grid: &Points, updated: &Points) {
    let mut m = nominal.clone();
    for (name, v) in ["tool.x", "tool.y", "tool.z"].iter().zip(lr1) {
        m = m.with_value(name, v).unwrap();
    }
    let mut data = DataSet::new(m.n_joints(), vec![]);
    for (q, t) in &grid.0 {
        data.add_point(q, *t).unwrap();
    }
    let base = ["base.x", "base.y", "base.z", "base.yaw", "base.pitch", "base.roll"];
    let steps: [(&str, &[&str]); 4] = [
        ("offsets", &["L.theta", "U.theta", "R.theta", "B.theta"]),
        ("+ arm lengths", &["S.a", "U.a", "U.d", "R.a", "R.d"]),
        ("+ wrist lengths", &["B.a", "B.d"]),
        ("+ twists", TWISTS),
    ];
    let mut names: Vec<String> = base.iter().map(|s| s.to_string()).collect();
    let mut cands = vec![];
    for (label, add) in steps {
        names.extend(add.iter().map(|s| s.to_string()));
        cands.push(Candidate { name: label.into(), parameters: names.clone() });
    }
    let fit = FitOptions::default();
    let sel = select_model(&m, &data, &cands, Folds::KFold { k: 10, seed: 0 }, None, &fit, None).unwrap();
    for line in &sel.explanation {
        eprintln!("  grid points: {line}");
    }
    let chosen = &sel.scores[sel.chosen];
    // What an independent tracker calibration of the same grid reaches held out: 0.075 mm.
    assert!((0.8 * 0.075e-3..1.2 * 0.075e-3).contains(&chosen.held_out_rms), "{:#?}", sel.explanation);
    let cal = sel.calibration.as_ref().unwrap();
    let (g, u) = (
        summary(&tracker_errors(cal.calibrated_model(), lr1, grid)),
        summary(&tracker_errors(cal.calibrated_model(), lr1, updated)),
    );
    let nom_u = summary(&tracker_errors(nominal, lr1, updated));
    let joints: Vec<Vec<f64>> = grid.0.iter().map(|(q, _)| q.clone()).collect();
    // Only the predicted error: the correction from an unregistered model means nothing here.
    let at_grid = predicted_accuracy(&m, cal, &joints).unwrap();
    eprintln!(
        "  grid points: chosen `{}`: grid RMS {} mm (in-sample), updated set {} mm (nominal {}); predicted at the grid poses {} mm RMS",
        chosen.candidate.name,
        mm(g.0),
        mm(u.0),
        mm(nom_u.0),
        mm(at_grid.rms_std)
    );
    // A grid fit does not carry over to the workspace: the updated set finds it worse, and the
    // guard refuses it on the predicted workspace error.
    assert!(u.0 > nom_u.0);
    let guard = sel.guard.as_deref().unwrap_or_else(|| panic!("shipped: {:#?}", sel.explanation));
    assert!(guard.contains("attest"), "{guard}");
}
