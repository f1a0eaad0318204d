//! Running a scenario: repetitions in parallel, each deterministic for its seed, summarised
//! into the study's table (error per set-up and noise type) and figure (error against touches).

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::sample::{perturb, place_touches, stream_rng, JointNoise};
use super::scenario::Scenario;
use crate::error::{Error, Result};
use crate::identify::{calibrate, FitOptions, Status};
use crate::measure::{DataSet, PlaneEntry};
use crate::model::Model;

/// One calibration run of the study.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Run {
    /// Set-up name.
    pub setup: String,
    /// Noise type name.
    pub noise: String,
    /// Repetition index.
    pub repetition: usize,
    /// Touches used.
    pub touches: usize,
    /// How the fit ended (serialised `converged`, `rank_deficient`, `diverged` or `iteration_cap`).
    pub status: Status,
    /// Mean verification error of the returned model (m).
    pub mean_error: f64,
    /// Largest verification error of the returned model (m).
    pub max_error: f64,
    /// Mean verification error of the nominal model (m).
    pub uncalibrated_mean: f64,
    /// Numerical rank of the identification Jacobian (SI columns).
    pub rank: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Condition number of the identifiable set (SI columns).
    pub condition_number: f64,
}

/// Summary of the runs of one set-up × noise × touch count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Cell {
    /// Set-up name.
    pub setup: String,
    /// Noise type name.
    pub noise: String,
    /// Touches per run.
    pub touches: usize,
    /// Runs.
    pub runs: usize,
    /// Runs that returned a calibration (converged).
    pub calibrated: usize,
    /// Runs reported rank-deficient.
    pub rank_deficient: usize,
    /// Runs that diverged or hit the iteration cap.
    pub diverged: usize,
    /// Mean over calibrated runs of the mean verification error (m); NaN when none.
    pub mean_error: f64,
    /// Largest verification error over calibrated runs (m); NaN when none.
    pub max_error: f64,
    /// Mean verification error of whatever the non-calibrations returned (m); NaN when none.
    pub rejected_mean_error: f64,
    /// Mean uncalibrated verification error (m).
    pub uncalibrated_mean: f64,
    /// Median rank.
    pub rank: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Median condition number (SI columns).
    pub condition_number: f64,
}

/// Everything a study run produces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StudyReport {
    /// Scenario name.
    pub scenario: String,
    /// Set-up × noise at the full touch count.
    pub table: Vec<Cell>,
    /// Figure set-up × touch count × noise.
    pub figure: Vec<Cell>,
    /// Every run.
    pub runs: Vec<Run>,
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// The upper median: a member of the sample, so the median rank stays a rank (a count) even for
/// an even number of runs, where [`crate::identify::median`] would average the middle two. The
/// study's published table is made with it.
fn upper_median<T: Copy + PartialOrd>(v: &mut [T]) -> Option<T> {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    v.get(v.len() / 2).copied()
}

fn summarise(runs: &[&Run]) -> Cell {
    let ok: Vec<&&Run> = runs.iter().filter(|r| r.status == Status::Converged).collect();
    let bad: Vec<&&Run> = runs.iter().filter(|r| r.status != Status::Converged).collect();
    let r0 = runs[0];
    Cell {
        setup: r0.setup.clone(),
        noise: r0.noise.clone(),
        touches: r0.touches,
        runs: runs.len(),
        calibrated: ok.len(),
        rank_deficient: runs.iter().filter(|r| r.status == Status::RankDeficient).count(),
        diverged: runs.iter().filter(|r| matches!(r.status, Status::Diverged | Status::IterationCap)).count(),
        mean_error: mean(&ok.iter().map(|r| r.mean_error).collect::<Vec<_>>()),
        max_error: ok.iter().map(|r| r.max_error).fold(f64::NAN, f64::max),
        rejected_mean_error: mean(&bad.iter().map(|r| r.mean_error).collect::<Vec<_>>()),
        uncalibrated_mean: mean(&runs.iter().map(|r| r.uncalibrated_mean).collect::<Vec<_>>()),
        rank: upper_median(&mut runs.iter().map(|r| r.rank).collect::<Vec<_>>()).unwrap_or(0),
        unknowns: r0.unknowns,
        condition_number: upper_median(&mut runs.iter().map(|r| r.condition_number).collect::<Vec<_>>()).unwrap_or(f64::NAN),
    }
}

/// Interleaves touches plane by plane, so the first `n` use every plane evenly.
fn round_robin(per_plane: &[usize]) -> Vec<(usize, usize)> {
    let mut out = vec![];
    let most = per_plane.iter().copied().max().unwrap_or(0);
    for k in 0..most {
        for (s, &n) in per_plane.iter().enumerate() {
            if k < n {
                out.push((s, k));
            }
        }
    }
    out
}

fn verification_errors(model: &Model, readings: &[Vec<f64>], truth: &[Vector3<f64>]) -> Result<(f64, f64)> {
    let mut errs = Vec::with_capacity(readings.len());
    for (q, p) in readings.iter().zip(truth) {
        errs.push((crate::kinematics::tool_pose(&model, model.values(), q)?.translation - p).norm());
    }
    Ok((mean(&errs), errs.iter().copied().fold(0.0, f64::max)))
}

/// Runs every set-up × repetition of `scenario` in parallel; `progress` is called once per
/// finished repetition. The result does not depend on the thread count.
pub fn run_study(scenario: &Scenario, progress: &(dyn Fn() + Sync)) -> Result<StudyReport> {
    run_study_cancellable(scenario, progress, &|| false)
}

/// [`run_study`] that asks `cancelled` before every calibration (each takes milliseconds) and
/// stops with [`Error::Cancelled`] when it says yes: the jobs not started return at once, so
/// the whole study stops within about one calibration per thread.
pub fn run_study_cancellable(scenario: &Scenario, progress: &(dyn Fn() + Sync), cancelled: &(dyn Fn() -> bool + Sync)) -> Result<StudyReport> {
    let nominal = scenario.model()?;
    let sampling = scenario.sampling();
    let free = nominal.free_indices();
    let figure_setup = scenario.figure_setup.clone().unwrap_or_else(|| scenario.setups[0].name.clone());
    let jobs: Vec<(usize, usize)> = (0..scenario.setups.len()).flat_map(|s| (0..scenario.repetitions).map(move |r| (s, r))).collect();
    let fit = FitOptions::default();
    let results: Vec<Result<Vec<Run>>> = jobs
        .par_iter()
        .map(|&(si, rep)| {
            if cancelled() {
                return Err(Error::Cancelled);
            }
            let setup = &scenario.setups[si];
            let mut rng = stream_rng(scenario.seed, &[si as u64, rep as u64]);
            let actual = perturb(&nominal, &free, scenario.perturbation.length_mm * 1e-3, scenario.perturbation.angle_deg.to_radians(), &mut rng)?;
            let mut placed = vec![];
            for p in &setup.planes {
                let touches = place_touches(&actual, &p.plane(), p.touches, &sampling, &mut rng)
                    .map_err(|e| scenario.plane_error(Some(si), &p.name, e.to_string()))?;
                placed.push(touches);
            }
            let v = &scenario.verification;
            let ver = place_touches(&actual, &v.plane(), v.touches, &sampling, &mut rng).map_err(|e| scenario.plane_error(None, &v.name, e.to_string()))?;
            let order = round_robin(&setup.planes.iter().map(|p| p.touches).collect::<Vec<_>>());
            let full = order.len();
            let mut counts = vec![full];
            if setup.name == figure_setup {
                counts.extend(scenario.touch_counts.iter().copied().filter(|&n| n != full));
            }
            let planes: Vec<PlaneEntry> = setup.planes.iter().map(|p| PlaneEntry { name: p.name.clone(), plane: p.plane(), estimated: p.estimated }).collect();
            let mut runs = vec![];
            for (ni, noise) in scenario.noise.iter().enumerate() {
                let jn = JointNoise { shape: noise.shape, intensity: noise.joint_urad * 1e-6 };
                jn.validate()?;
                let mut nrng = stream_rng(scenario.seed, &[si as u64, rep as u64, 1 + ni as u64]);
                let readings: Vec<Vec<f64>> = order.iter().map(|&(s, k)| jn.apply(&placed[s].joints[k], &mut nrng)).collect();
                let ver_readings: Vec<Vec<f64>> = ver.joints.iter().map(|q| jn.apply(q, &mut nrng)).collect();
                let (uncal_mean, _) = verification_errors(&nominal, &ver_readings, &ver.points)?;
                for &n in &counts {
                    if cancelled() {
                        return Err(Error::Cancelled);
                    }
                    let mut data = DataSet::new(nominal.n_joints(), planes.clone());
                    for (&(s, _), q) in order.iter().zip(&readings).take(n) {
                        data.add_touch(s, q)?;
                    }
                    let cal = calibrate(&nominal, &data, &fit)?;
                    let (mean_error, max_error) = verification_errors(cal.calibrated_model(), &ver_readings, &ver.points)?;
                    runs.push(Run {
                        setup: setup.name.clone(),
                        noise: noise.name.clone(),
                        repetition: rep,
                        touches: n,
                        status: cal.termination.status(),
                        mean_error,
                        max_error,
                        uncalibrated_mean: uncal_mean,
                        rank: cal.observability.rank,
                        unknowns: cal.observability.columns.len(),
                        condition_number: cal.observability.condition_number,
                    });
                }
            }
            progress();
            Ok(runs)
        })
        .collect();
    let mut runs = vec![];
    for r in results {
        runs.extend(r?);
    }
    let mut table = vec![];
    let mut figure = vec![];
    for setup in &scenario.setups {
        let full: usize = setup.planes.iter().map(|p| p.touches).sum();
        for noise in &scenario.noise {
            let sel: Vec<&Run> = runs.iter().filter(|r| r.setup == setup.name && r.noise == noise.name && r.touches == full).collect();
            table.push(summarise(&sel));
            if setup.name == figure_setup {
                let mut counts = scenario.touch_counts.clone();
                counts.sort_unstable();
                for n in counts {
                    let sel: Vec<&Run> = runs.iter().filter(|r| r.setup == setup.name && r.noise == noise.name && r.touches == n).collect();
                    if !sel.is_empty() {
                        figure.push(summarise(&sel));
                    }
                }
            }
        }
    }
    Ok(StudyReport { scenario: scenario.name.clone(), table, figure, runs })
}

#[cfg(test)]
mod tests {
    use std::sync::atomic::{AtomicUsize, Ordering};

    use super::*;
    use crate::simulate::PAPER_STUDY;

    #[test]
    fn a_cancelled_study_stops_with_cancelled() {
        let mut s = Scenario::from_toml(PAPER_STUDY, std::path::Path::new("paper")).unwrap();
        s.repetitions = 1000;
        let asked = AtomicUsize::new(0);
        // Cancel after a few calibrations: the rest of the 4000 jobs must not run.
        let cancelled = || asked.fetch_add(1, Ordering::Relaxed) > 5;
        let done = AtomicUsize::new(0);
        let r = run_study_cancellable(&s, &|| {
            done.fetch_add(1, Ordering::Relaxed);
        }, &cancelled);
        assert!(matches!(r, Err(Error::Cancelled)), "{:?}", r.map(|_| ()));
        assert!(done.load(Ordering::Relaxed) < 20, "{} repetitions ran after the cancel", done.load(Ordering::Relaxed));
    }
}
