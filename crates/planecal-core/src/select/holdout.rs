//! Hold-out folds and held-out residuals.
//!
//! A fold holds out whole *poses*: every touch recorded at one pose of the robot (the touch
//! log's `pose` column) and every point measurement (one pose each) leave the training set
//! together. Holding out single touches of a pose whose other touches stay in training lets the
//! training fit see that pose already, so the held-out figure says nothing about a new pose.

use std::collections::HashMap;
use std::hash::Hash;

use nalgebra::Vector3;
use rand::seq::SliceRandom;

use crate::error::{Error, Result};
use crate::identify::{Calibration, FitOptions, Termination, calibrate};
use crate::measure::{DataSet, Plane};
use crate::model::Model;
use crate::simulate::stream_rng;

/// Measurements held out together.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Fold {
    /// Name in reports (`fold 3`, `plane wall`).
    pub name: String,
    /// Held-out touches.
    pub touches: Vec<usize>,
    /// Held-out point measurements.
    pub points: Vec<usize>,
}

/// Pose group of every touch from optional labels: touches with equal labels share a group,
/// an unlabelled touch is a pose of its own. Group ids are 0, 1, … in order of first appearance.
pub fn pose_ids<K: Eq + Hash>(labels: impl IntoIterator<Item = Option<K>>) -> Vec<usize> {
    let mut seen: HashMap<K, usize> = HashMap::new();
    let mut next = 0;
    let mut out = vec![];
    for label in labels {
        let id = match label {
            Some(k) => *seen.entry(k).or_insert_with(|| {
                next += 1;
                next - 1
            }),
            None => {
                next += 1;
                next - 1
            }
        };
        out.push(id);
    }
    out
}

/// Number of poses: distinct touch poses plus one per point measurement.
pub(crate) fn n_poses(data: &DataSet, touch_poses: Option<&[usize]>) -> usize {
    let touches = match touch_poses {
        Some(p) => {
            let mut v = p.to_vec();
            v.sort_unstable();
            v.dedup();
            v.len()
        }
        None => data.n_touches(),
    };
    touches + data.n_points()
}

/// k folds over poses, stratified by plane (a pose's plane is its first touch's; point
/// measurements form the last stratum), shuffled with `seed`. `touch_poses[i]` is the pose
/// group of touch `i` (`None`: every touch is its own pose).
pub(crate) fn kfold_over_poses(
    data: &DataSet,
    k: usize,
    seed: u64,
    touch_poses: Option<&[usize]>,
) -> Result<Vec<Fold>> {
    let nt = data.n_touches();
    if let Some(p) = touch_poses.filter(|p| p.len() != nt) {
        return Err(Error::Data(format!("{} pose labels for {nt} touches", p.len())));
    }
    // Units of hold-out: (stratum, touches, points).
    let mut units: Vec<(usize, Vec<usize>, Vec<usize>)> = vec![];
    let mut unit_of_pose: HashMap<usize, usize> = HashMap::new();
    for i in 0..nt {
        let pose = touch_poses.map(|p| p[i]);
        match pose.and_then(|p| unit_of_pose.get(&p)) {
            Some(&u) => units[u].1.push(i),
            None => {
                if let Some(p) = pose {
                    unit_of_pose.insert(p, units.len());
                }
                units.push((data.touch(i).0, vec![i], vec![]));
            }
        }
    }
    let touch_units = units.len();
    units.extend((0..data.n_points()).map(|j| (usize::MAX, vec![], vec![j])));
    if k < 2 || k > units.len() {
        return Err(Error::Data(format!(
            "{k} folds for {} poses ({nt} touches in {touch_units} poses, {} point measurements): need 2 ≤ k ≤ poses",
            units.len(),
            data.n_points()
        )));
    }
    let mut rng = stream_rng(seed, &[0xF01D]);
    let mut strata: Vec<usize> = units.iter().map(|u| u.0).collect();
    strata.sort_unstable();
    strata.dedup();
    let mut out: Vec<Fold> =
        (0..k).map(|f| Fold { name: format!("fold {}", f + 1), touches: vec![], points: vec![] }).collect();
    let mut next = 0;
    for s in strata {
        let mut idx: Vec<usize> = (0..units.len()).filter(|&u| units[u].0 == s).collect();
        idx.shuffle(&mut rng);
        for u in idx {
            out[next % k].touches.extend_from_slice(&units[u].1);
            out[next % k].points.extend_from_slice(&units[u].2);
            next += 1;
        }
    }
    Ok(out)
}

/// One fold per plane with touches (point measurements always stay in training).
pub(crate) fn leave_one_plane_out(data: &DataSet) -> Result<Vec<Fold>> {
    let out: Vec<Fold> = data
        .planes()
        .iter()
        .enumerate()
        .map(|(s, p)| Fold {
            name: format!("plane {}", p.name),
            touches: (0..data.n_touches()).filter(|&i| data.touch(i).0 == s).collect(),
            points: vec![],
        })
        .filter(|f| !f.touches.is_empty())
        .collect();
    if out.len() < 2 {
        return Err(Error::Data("leave-one-plane-out needs touches on at least two planes".into()));
    }
    Ok(out)
}

/// The data set restricted to `touches` and `points`, keeping only planes that still have
/// touches; returns the new data and, per kept plane, its index in the original.
fn training_set(data: &DataSet, touches: &[usize], points: &[usize]) -> Result<(DataSet, Vec<usize>)> {
    let mut used: Vec<usize> = touches.iter().map(|&i| data.touch(i).0).collect();
    used.sort_unstable();
    used.dedup();
    let planes = used.iter().map(|&s| data.planes()[s].clone()).collect();
    let mut out = DataSet::new(data.n_joints(), planes);
    for &i in touches {
        let (s, q) = data.touch(i);
        out.add_touch(used.binary_search(&s).expect("plane kept"), q)?;
    }
    for &j in points {
        let (q, t) = data.point(j);
        out.add_point(q, t)?;
    }
    for g in data.gauges() {
        if let (Ok(a), Ok(b)) = (used.binary_search(&g.faces[0]), used.binary_search(&g.faces[1])) {
            out.add_gauge(crate::measure::GaugeBlock { faces: [a, b], ..g.clone() })?;
        }
    }
    Ok((out, used))
}

/// Why a fit is not a calibration that identifies its candidate, or `None` when it is. An
/// unobservable direction is named first: such a candidate must never ship, whatever the
/// optimiser reports.
pub(crate) fn fit_problem(cal: &Calibration) -> Option<String> {
    if cal.observability.has_unobservable() {
        // Every loss that moves the tool (unobservable, scale, missing reference), in words.
        let lost: Vec<String> = cal
            .observability
            .lost
            .iter()
            .filter(|l| l.kind.is_incomplete())
            .map(|l| format!("{} ({}): {}", l.parameter, l.kind, l.description))
            .collect();
        return Some(format!("unobservable: {}", lost.join("; ")));
    }
    match &cal.termination {
        Termination::Converged(_) => None,
        Termination::IterationCap => Some("iteration cap reached".into()),
        Termination::RankDeficient(why) => Some(format!("rank-deficient: {why}")),
        Termination::Diverged(why) => Some(format!("diverged: {why}")),
    }
}

/// Held-out residuals of one candidate under one set of folds.
#[derive(Clone, Debug)]
pub(crate) struct HeldOut {
    /// Signed distance of every touch to its plane, from the fit without its fold (NaN: never
    /// held out).
    pub touch: Vec<f64>,
    /// Error norm of every point measurement, from the fit without its fold.
    pub point: Vec<f64>,
    /// Per fold: why its training fit does not identify the candidate, or `None`.
    pub problems: Vec<Option<String>>,
}

/// Fits `m` (the candidate's free set) without each fold and evaluates the fold. A held-out
/// plane (`lopo`) that is estimated is refitted to the calibrated tool points, robot fixed, so
/// its figure measures flatness; a known one keeps its given pose.
pub(crate) fn held_out(m: &Model, data: &DataSet, folds: &[Fold], lopo: bool, fit: &FitOptions) -> Result<HeldOut> {
    let mut out =
        HeldOut { touch: vec![f64::NAN; data.n_touches()], point: vec![f64::NAN; data.n_points()], problems: vec![] };
    for fold in folds {
        let train_t: Vec<usize> = (0..data.n_touches()).filter(|i| !fold.touches.contains(i)).collect();
        let train_p: Vec<usize> = (0..data.n_points()).filter(|j| !fold.points.contains(j)).collect();
        let (train, kept) = training_set(data, &train_t, &train_p)?;
        let cal = calibrate(m, &train, fit)?;
        out.problems.push(fit_problem(&cal));
        let fitted = cal.calibrated_model();
        let tips: Vec<Vector3<f64>> = fold
            .touches
            .iter()
            .map(|&i| crate::kinematics::tool_pose(fitted, fitted.values(), data.touch(i).1).map(|p| p.translation))
            .collect::<Result<_>>()?;
        for (k, &i) in fold.touches.iter().enumerate() {
            let s = data.touch(i).0;
            let plane = match kept.iter().position(|&x| x == s) {
                Some(j) if !lopo => cal.planes[j].plane,
                _ if lopo && data.planes()[s].estimated => Plane::fit(&tips)?.0,
                _ => data.planes()[s].plane,
            };
            out.touch[i] = plane.signed_distance(&tips[k]);
        }
        for &j in &fold.points {
            let (q, t) = data.point(j);
            out.point[j] = (crate::kinematics::tool_pose(fitted, fitted.values(), q)?.translation - t).norm();
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::PlaneEntry;
    use proptest::prelude::*;

    fn data(planes_of_touches: &[usize], points: usize) -> DataSet {
        let planes = (0..3)
            .map(|s| PlaneEntry {
                name: format!("P{s}"),
                plane: Plane::from_height_and_tilts(s as f64, 0.0, 0.0),
                estimated: false,
            })
            .collect();
        let mut d = DataSet::new(1, planes);
        for &s in planes_of_touches {
            d.add_touch(s, &[0.0]).unwrap();
        }
        for _ in 0..points {
            d.add_point(&[0.0], Vector3::zeros()).unwrap();
        }
        d
    }

    proptest! {
        /// Every touch and point is held out exactly once, a pose's touches always in the same
        /// fold, and the folds' pose counts differ by at most one.
        #[test]
        fn kfold_folds_partition_the_data_and_keep_poses_together(
            touches in prop::collection::vec((0usize..3, 0usize..12), 4..60),
            points in 0usize..15,
            k in 2usize..8,
            seed in 0u64..1000,
        ) {
            let d = data(&touches.iter().map(|t| t.0).collect::<Vec<_>>(), points);
            let poses: Vec<usize> = touches.iter().map(|t| t.1).collect();
            let n = n_poses(&d, Some(&poses));
            let folds = match kfold_over_poses(&d, k, seed, Some(&poses)) {
                Ok(f) => f,
                Err(_) => { prop_assert!(k > n); return Ok(()); }
            };
            prop_assert!(k <= n);
            let mut seen_t = vec![0; d.n_touches()];
            let mut seen_p = vec![0; d.n_points()];
            let mut pose_fold: HashMap<usize, usize> = HashMap::new();
            let mut units_per_fold = vec![];
            for (f, fold) in folds.iter().enumerate() {
                let mut units: Vec<usize> = fold.touches.iter().map(|&i| poses[i]).collect();
                units.sort_unstable();
                units.dedup();
                units_per_fold.push(units.len() + fold.points.len());
                for &i in &fold.touches {
                    seen_t[i] += 1;
                    prop_assert_eq!(*pose_fold.entry(poses[i]).or_insert(f), f, "pose {} split across folds", poses[i]);
                }
                for &j in &fold.points {
                    seen_p[j] += 1;
                }
            }
            prop_assert!(seen_t.iter().chain(&seen_p).all(|&c| c == 1));
            let (lo, hi) = (units_per_fold.iter().min().unwrap(), units_per_fold.iter().max().unwrap());
            prop_assert!(hi - lo <= 1, "poses per fold {:?}", units_per_fold);
        }
    }

    #[test]
    fn unlabelled_touches_are_poses_of_their_own() {
        assert_eq!(pose_ids([Some("a"), None, Some("b"), Some("a"), None]), vec![0, 1, 2, 0, 3]);
    }

    #[test]
    fn too_many_folds_name_the_poses() {
        let d = data(&[0, 0, 1, 1], 0);
        let e = kfold_over_poses(&d, 3, 0, Some(&[0, 0, 1, 1])).unwrap_err().to_string();
        assert!(e.contains("3 folds for 2 poses"), "{e}");
    }
}
