//! Model selection on simulated data: the study's full set is chosen when the data supports it,
//! and a smaller set when the data is thin and rough — and the smaller set really is better.
//! Each guard rule has a case: leave-one-plane-out vetoes a model that k-fold would ship, a
//! leave-one-plane-out fold that cannot identify the candidate only warns, point and mixed data
//! get selection and guard, an unobservable candidate never ships.

use nalgebra::Vector3;
use planecal_core::identify::FitOptions;
use planecal_core::kinematics::tool_pose;
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{Model, PumaOptions, puma560};
use planecal_core::select::{Candidate, Folds, default_candidates, select_model};
use planecal_core::simulate::{JointNoise, NoiseShape, Sampling, perturb, place_touches, stream_rng};

struct Sim {
    nominal: Model,
    data: DataSet,
    ver_readings: Vec<Vec<f64>>,
    ver_truth: Vec<Vector3<f64>>,
}

fn simulate(planes: &[(f64, f64, f64)], per_plane: usize, roughness: f64, perturbed: &[usize], seed: u64) -> Sim {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut rng = stream_rng(seed, &[1]);
    let actual = perturb(&nominal, perturbed, 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let sampling = Sampling { roughness, ..Sampling::default() };
    let noise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };
    let entries: Vec<PlaneEntry> = planes
        .iter()
        .enumerate()
        .map(|(i, &(h, ax, ay))| PlaneEntry {
            name: format!("P{i}"),
            plane: Plane::from_height_and_tilts(h, ax.to_radians(), ay.to_radians()),
            estimated: false,
        })
        .collect();
    let mut data = DataSet::new(6, entries.clone());
    for (s, e) in entries.iter().enumerate() {
        for q in place_touches(&actual, &e.plane, per_plane, &sampling, &mut rng).unwrap().joints {
            data.add_touch(s, &noise.apply(&q, &mut rng)).unwrap();
        }
    }
    let ver = place_touches(
        &actual,
        &Plane::from_height_and_tilts(0.5, 5f64.to_radians(), 10f64.to_radians()),
        20,
        &sampling,
        &mut rng,
    )
    .unwrap();
    let ver_readings = ver.joints.iter().map(|q| noise.apply(q, &mut rng)).collect();
    Sim { nominal, data, ver_readings, ver_truth: ver.points }
}

fn verification_error(model: &Model, sim: &Sim) -> f64 {
    sim.ver_readings
        .iter()
        .zip(&sim.ver_truth)
        .map(|(q, p)| (tool_pose(model, model.values(), q).unwrap().translation - p).norm())
        .sum::<f64>()
        / sim.ver_truth.len() as f64
}

const SETUP_I: [(f64, f64, f64); 3] = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)];

#[test]
fn the_reference_study_chooses_the_identifiable_set() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let sim = simulate(&SETUP_I, 40, 10e-6, &nominal.free_indices(), 3);
    let cands = default_candidates(&sim.nominal);
    let sel = select_model(
        &sim.nominal,
        &sim.data,
        &cands,
        Folds::KFold { k: 10, seed: 1 },
        None,
        &FitOptions::default(),
        None,
    )
    .unwrap();
    let chosen = &sel.scores[sel.chosen];
    assert_eq!(chosen.candidate.name, "full", "{:#?}", sel.explanation);
    assert_eq!(chosen.identified, 23);
    assert!(sel.guard.is_none(), "{:?}", sel.guard);
    // Against the in-sample residual standard error (the raw in-sample RMS is biased low by
    // √((m − p)/m) ≈ 0.9 for 120 touches and 23 parameters).
    assert!(
        chosen.held_out_rms <= 1.2 * chosen.in_sample_sigma,
        "held-out {} vs in-sample σ̂ {}",
        chosen.held_out_rms,
        chosen.in_sample_sigma
    );
    assert!(sel.predicted.as_ref().unwrap().predicts_improvement());
}

#[test]
fn thin_rough_data_gets_a_smaller_set_and_the_full_set_would_have_been_worse() {
    // The actual robot differs in joint offsets only; two planes of 15 touches, 20 µm roughness.
    let nominal = puma560(PumaOptions::default()).unwrap();
    let offsets: Vec<usize> = nominal.joint_offset_indices();
    let sim = simulate(&SETUP_I[..2], 15, 20e-6, &offsets, 11);
    let cands = default_candidates(&sim.nominal);
    let sel = select_model(
        &sim.nominal,
        &sim.data,
        &cands,
        Folds::KFold { k: 5, seed: 2 },
        None,
        &FitOptions::default(),
        None,
    )
    .unwrap();
    let chosen = &sel.scores[sel.chosen];
    assert_ne!(chosen.candidate.name, "full", "{:#?}", sel.explanation);
    // The full set fitted to the same touches, checked on the verification plane.
    let full = cands.iter().find(|c| c.name == "full").unwrap();
    let names: Vec<&str> = full.parameters.iter().map(String::as_str).collect();
    let full_model = sim.nominal.with_free_only(&names).unwrap();
    let full_fit = planecal_core::identify::calibrate(&full_model, &sim.data, &FitOptions::default()).unwrap();
    let chosen_error = verification_error(sel.calibration.as_ref().unwrap().calibrated_model(), &sim);
    let full_error = verification_error(full_fit.calibrated_model(), &sim);
    assert!(full_error > chosen_error, "full set {full_error} vs chosen {chosen_error}: {:#?}", sel.explanation);
}

#[test]
fn the_guard_fires_when_nothing_beats_the_nominal_model() {
    // The actual robot is the nominal one: no candidate can beat it on held-out touches.
    let sim = simulate(&SETUP_I, 20, 10e-6, &[], 5);
    let cands = default_candidates(&sim.nominal);
    let sel =
        select_model(&sim.nominal, &sim.data, &cands, Folds::LeaveOnePlaneOut, None, &FitOptions::default(), None)
            .unwrap();
    assert!(sel.guard.is_some(), "{:#?}", sel.explanation);
}

fn candidate(name: &str, model: &Model, patterns: &[&str]) -> Candidate {
    Candidate {
        name: name.into(),
        parameters: model.select(patterns).unwrap().into_iter().map(|i| model.parameters()[i].name.clone()).collect(),
    }
}

#[test]
fn the_reference_study_reports_its_votes_and_non_identifying_plane_folds_only_warn() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let sim = simulate(&SETUP_I, 40, 10e-6, &nominal.free_indices(), 3);
    let cands = default_candidates(&sim.nominal);
    let sel = select_model(
        &sim.nominal,
        &sim.data,
        &cands,
        Folds::KFold { k: 10, seed: 1 },
        None,
        &FitOptions::default(),
        None,
    )
    .unwrap();
    assert!(sel.guard.is_none(), "{:#?}", sel.explanation);
    // Both schemes judged the full set; two known planes cannot identify it, so those folds warn.
    assert_eq!(sel.votes.len(), 2, "{:#?}", sel.votes);
    let (kfold, lopo) = (&sel.votes[0], &sel.votes[1]);
    assert!(
        matches!(kfold.holdout, Folds::KFold { .. }) && kfold.voted && kfold.beats_nominal && kfold.warnings.is_empty()
    );
    assert_eq!(lopo.holdout, Folds::LeaveOnePlaneOut);
    assert!(!lopo.warnings.is_empty() && lopo.counted_folds < lopo.total_folds, "{lopo:#?}");
    assert!(lopo.warnings.iter().all(|w| w.contains("does not identify")), "{:?}", lopo.warnings);
    assert!(sel.explanation.iter().any(|l| l.contains("warning:")), "{:#?}", sel.explanation);
}

#[test]
fn leave_one_plane_out_vetoes_a_model_that_bends_the_arm_to_a_misplaced_plane() {
    // The robot is the nominal one, but the third plane is given 1 mm away from where it is:
    // a fit on all planes bends the arm towards it and k-fold (every plane in every training
    // fold) calls that better; held out plane by plane, the bend makes the other planes worse.
    let mut sim = simulate(&SETUP_I, 40, 10e-6, &[], 21);
    let mut planes = sim.data.planes().to_vec();
    planes[2].plane = Plane::new(planes[2].plane.normal(), planes[2].plane.offset() + 1e-3).unwrap();
    sim.data.set_planes(planes).unwrap();
    let cands = vec![candidate("tool point", &sim.nominal, &["tool.x", "tool.y", "tool.z"])];
    let sel = select_model(
        &sim.nominal,
        &sim.data,
        &cands,
        Folds::KFold { k: 10, seed: 1 },
        None,
        &FitOptions::default(),
        None,
    )
    .unwrap();
    assert_eq!(sel.chosen, 1, "{:#?}", sel.explanation);
    let kfold = &sel.votes[0];
    assert!(kfold.beats_nominal, "{kfold:#?}");
    let lopo = sel.votes.iter().find(|v| v.holdout == Folds::LeaveOnePlaneOut).unwrap();
    assert!(lopo.voted && !lopo.beats_nominal, "{lopo:#?}");
    let guard = sel.guard.as_deref().unwrap_or_else(|| panic!("shipped: {:#?}", sel.explanation));
    assert!(guard.contains("leave one plane out"), "{guard}");
}

/// Readings at random workspace configurations, their tool points measured in a tracker frame
/// 2 m away and turned by 30° (20 µm noise per coordinate).
fn points_in_a_tracker_frame(actual: &Model, n: usize, seed: u64) -> Vec<(Vec<f64>, Vector3<f64>)> {
    tracked_points(actual, planecal_core::select::workspace_samples(actual, n, seed), seed)
}

fn tracked_points(actual: &Model, joints: Vec<Vec<f64>>, seed: u64) -> Vec<(Vec<f64>, Vector3<f64>)> {
    let mut rng = stream_rng(seed, &[2]);
    let mut tracked = actual.clone();
    for (name, v) in [("base.x", 2.0), ("base.y", -0.5), ("base.z", 0.3), ("base.yaw", 30f64.to_radians())] {
        tracked = tracked.with_value(name, v).unwrap();
    }
    joints
        .into_iter()
        .map(|q| {
            let noise = Vector3::from_fn(|_, _| rand::Rng::random_range(&mut rng, -1.0..1.0) * 3f64.sqrt() * 20e-6);
            let p = tool_pose(&tracked, tracked.values(), &q).unwrap().translation + noise;
            (q, p)
        })
        .collect()
}

#[test]
fn point_data_gets_selection_over_poses_and_a_guard() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut rng = stream_rng(7, &[1]);
    let actual = perturb(&nominal, &nominal.joint_offset_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let mut data = DataSet::new(6, vec![]);
    for (q, p) in points_in_a_tracker_frame(&actual, 60, 7) {
        data.add_point(&q, p).unwrap();
    }
    let cands = vec![
        candidate("offsets", &nominal, &["base.*", "*.theta"]),
        candidate("+ tool", &nominal, &["base.*", "*.theta", "tool.x", "tool.y", "tool.z"]),
    ];
    let sel =
        select_model(&nominal, &data, &cands, Folds::KFold { k: 10, seed: 0 }, None, &FitOptions::default(), None)
            .unwrap();
    // The nominal model is registered (the base is in every candidate), not left 2 m away.
    assert!(sel.scores[0].candidate.name.contains("registration"), "{}", sel.scores[0].candidate.name);
    assert!(sel.scores[0].held_out_rms < 0.05, "{:#?}", sel.explanation);
    assert_eq!(sel.scores[sel.chosen].candidate.name, "offsets", "{:#?}", sel.explanation);
    assert!(sel.guard.is_none(), "{:#?}", sel.explanation);
    // Held out, the chosen model is at the measurement noise (√3 × 20 µm per point norm).
    let chosen = &sel.scores[sel.chosen];
    assert!(chosen.point_held_out_rms.unwrap() < 2.0 * 3f64.sqrt() * 20e-6, "{:#?}", sel.explanation);
    assert_eq!(sel.votes.len(), 1, "no planes: only k-fold votes");

    // The robot is the nominal one: nothing beats the registered nominal model, so nothing ships.
    let mut data0 = DataSet::new(6, vec![]);
    for (q, p) in points_in_a_tracker_frame(&nominal, 60, 8) {
        data0.add_point(&q, p).unwrap();
    }
    let sel0 =
        select_model(&nominal, &data0, &cands, Folds::KFold { k: 10, seed: 0 }, None, &FitOptions::default(), None)
            .unwrap();
    assert_eq!(sel0.chosen, 0, "{:#?}", sel0.explanation);
    assert!(sel0.guard.is_some());
}

#[test]
fn mixed_touches_and_points_share_the_folds() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut sim = simulate(&SETUP_I, 20, 10e-6, &nominal.joint_offset_indices(), 9);
    // Points in the robot's base frame (the planes' frame): no registration.
    let mut rng = stream_rng(9, &[3]);
    let actual =
        perturb(&nominal, &nominal.joint_offset_indices(), 1e-3, 0.1f64.to_radians(), &mut stream_rng(9, &[1]))
            .unwrap();
    for q in planecal_core::select::workspace_samples(&nominal, 30, 9) {
        let noise = Vector3::from_fn(|_, _| rand::Rng::random_range(&mut rng, -1.0..1.0) * 20e-6);
        sim.data.add_point(&q, tool_pose(&actual, actual.values(), &q).unwrap().translation + noise).unwrap();
    }
    let cands = vec![candidate("offsets", &nominal, &["*.theta"])];
    let sel =
        select_model(&nominal, &sim.data, &cands, Folds::KFold { k: 10, seed: 0 }, None, &FitOptions::default(), None)
            .unwrap();
    assert_eq!(sel.chosen, 1, "{:#?}", sel.explanation);
    assert!(sel.guard.is_none(), "{:#?}", sel.explanation);
    let s = &sel.scores[1];
    assert!(s.point_held_out_rms.unwrap() < 0.2 * sel.scores[0].point_held_out_rms.unwrap(), "{:#?}", sel.explanation);
    assert!(s.planes.iter().all(|p| p.held_out_rms < 0.5 * sel.scores[0].planes[0].held_out_rms.max(1e-6) + 1e-4));
}

#[test]
fn a_candidate_with_an_unobservable_direction_never_ships() {
    // Known planes and a free base: the arm's size about the point where the planes meet is
    // unobservable (every touch stays on its plane). That candidate fits best and must not win.
    let nominal = puma560(PumaOptions::default()).unwrap();
    let sim = simulate(&SETUP_I, 40, 10e-6, &nominal.free_indices(), 4);
    let mut everything =
        nominal.free_indices().iter().map(|&i| nominal.parameters()[i].name.clone()).collect::<Vec<_>>();
    everything.extend(["base.x", "base.y", "base.z", "base.yaw", "base.pitch", "base.roll"].map(String::from));
    let cands = vec![
        candidate("offsets", &nominal, &["*.theta"]),
        Candidate { name: "everything".into(), parameters: everything },
    ];
    let sel = select_model(
        &sim.nominal,
        &sim.data,
        &cands,
        Folds::KFold { k: 5, seed: 0 },
        None,
        &FitOptions::default(),
        None,
    )
    .unwrap();
    let e = sel.scores.iter().find(|s| s.candidate.name == "everything").unwrap();
    assert!(!e.usable && e.problem.as_deref().is_some_and(|p| p.starts_with("unobservable")), "{:#?}", sel.explanation);
    assert_ne!(sel.scores[sel.chosen].candidate.name, "everything");
    assert!(!sel.calibration.as_ref().unwrap().observability.has_unobservable());
}

#[test]
fn the_touch_log_pose_column_groups_touches() {
    let model = planecal_core::model::scara_rrp().unwrap();
    let planes = planecal_core::io::planes_from_toml_str(
        "units = { length = \"m\" }\n[[plane]]\nname = \"t\"\nnormal = [0, 0, 1]\noffset = 0\n",
        "p.toml",
    )
    .unwrap();
    let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    let row = vec!["0"; names.len()].join(",");
    let text =
        format!("# units: angle=rad, length=m\nplane,{},pose\nt,{row},a\nt,{row},b\nt,{row},a\n", names.join(","));
    let log = planecal_core::io::touch_log_from_str(&text, "log.csv", &model, Some(&planes)).unwrap();
    let poses: Vec<Option<&str>> = log.touches.iter().map(|t| t.pose.as_deref()).collect();
    assert_eq!(poses, vec![Some("a"), Some("b"), Some("a")]);
    assert!(log.notes.iter().all(|n| !n.contains("ignored")), "{:?}", log.notes);
    assert_eq!(planecal_core::select::pose_ids(poses), vec![0, 1, 0]);
}

#[test]
fn points_from_one_corner_of_the_workspace_do_not_vouch_for_the_rest() {
    // The prediction rules on point data: the full set beats the registered nominal model on
    // held-out points from a neighbourhood of one configuration, yet over the workspace its
    // predicted error is above the correction it makes (±0.05 rad per joint) or, with the
    // correction larger, above the nominal error the held-out points attest (±0.12 rad).
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut all: Vec<&str> = vec!["base.*"];
    let free: Vec<String> = nominal.free_indices().iter().map(|&i| nominal.parameters()[i].name.clone()).collect();
    all.extend(free.iter().map(String::as_str));
    let cands = vec![candidate("offsets", &nominal, &["base.*", "*.theta"]), candidate("full", &nominal, &all)];
    for (spread, rule) in [(0.05, "not below the correction it makes"), (0.12, "attest")] {
        let mut rng = stream_rng(13, &[1]);
        let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
        let home = planecal_core::select::workspace_samples(&nominal, 1, 13).remove(0);
        let joints: Vec<Vec<f64>> = (0..60)
            .map(|_| home.iter().map(|q| q + rand::Rng::random_range(&mut rng, -spread..spread)).collect())
            .collect();
        let mut data = DataSet::new(6, vec![]);
        for (q, p) in tracked_points(&actual, joints, 13) {
            data.add_point(&q, p).unwrap();
        }
        let sel =
            select_model(&nominal, &data, &cands, Folds::KFold { k: 10, seed: 0 }, None, &FitOptions::default(), None)
                .unwrap();
        assert_eq!(sel.scores[sel.chosen].candidate.name, "full", "{:#?}", sel.explanation);
        assert!(sel.votes[0].beats_nominal, "{:#?}", sel.votes);
        let p = sel.predicted.as_ref().unwrap();
        assert!(p.rms_std >= p.attested_nominal_error.unwrap(), "{p:?}");
        let guard = sel.guard.as_deref().unwrap_or_else(|| panic!("shipped: {:#?}", sel.explanation));
        assert!(guard.contains(rule), "±{spread} rad: {guard}");
    }
}

#[test]
fn the_default_ladder_registers_a_free_base_in_every_candidate() {
    let mut nominal = puma560(PumaOptions::default()).unwrap();
    let mut free: Vec<String> = nominal.free_indices().iter().map(|&i| nominal.parameters()[i].name.clone()).collect();
    free.push("base.*".into());
    nominal = nominal.with_free_only(&free.iter().map(String::as_str).collect::<Vec<_>>()).unwrap();
    let cands = default_candidates(&nominal);
    assert_eq!(cands[0].name, "joint offsets");
    for c in &cands {
        for b in ["base.x", "base.y", "base.z", "base.yaw", "base.pitch", "base.roll"] {
            assert!(c.parameters.iter().any(|p| p == b), "{} lacks {b}: {:?}", c.name, c.parameters);
        }
    }
    // Points in a tracker frame with the default ladder: the nominal model is registered.
    let mut rng = stream_rng(7, &[1]);
    let actual = perturb(&nominal, &nominal.joint_offset_indices(), 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let mut data = DataSet::new(6, vec![]);
    for (q, p) in points_in_a_tracker_frame(&actual, 60, 7) {
        data.add_point(&q, p).unwrap();
    }
    let sel =
        select_model(&nominal, &data, &cands, Folds::KFold { k: 10, seed: 0 }, None, &FitOptions::default(), None)
            .unwrap();
    assert!(
        sel.scores[0].candidate.name.contains("registration") && sel.scores[0].held_out_rms < 0.05,
        "{:#?}",
        sel.explanation
    );
    assert_ne!(sel.chosen, 0, "{:#?}", sel.explanation);
}
