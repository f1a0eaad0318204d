//! Running a scenario: repetitions in parallel, each deterministic for its seed, summarised
//! into the study's table (error per set-up and noise type) and figure (error against touches).

use nalgebra::Vector3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::sample::{JointNoise, PlacedTouches, perturb, place_touches, stream_rng};
use super::scenario::Scenario;
use crate::error::{Error, Result};
use crate::identify::{FitOptions, Status, calibrate};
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
        condition_number: upper_median(&mut runs.iter().map(|r| r.condition_number).collect::<Vec<_>>())
            .unwrap_or(f64::NAN),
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
        errs.push((crate::kinematics::tool_pose(model, model.values(), q)?.translation - p).norm());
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
pub fn run_study_cancellable(
    scenario: &Scenario,
    progress: &(dyn Fn() + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<StudyReport> {
    let nominal = scenario.model()?;
    let figure_setup = scenario.figure_setup.clone().unwrap_or_else(|| scenario.setups[0].name.clone());
    let jobs: Vec<(usize, usize)> =
        (0..scenario.setups.len()).flat_map(|s| (0..scenario.repetitions).map(move |r| (s, r))).collect();
    let results: Vec<Result<Vec<Run>>> = jobs
        .par_iter()
        .map(|&(setup, repetition)| {
            if cancelled() {
                return Err(Error::Cancelled);
            }
            let counts = touch_counts(scenario, setup, &figure_setup);
            let runs = Repetition::simulate(scenario, &nominal, setup, repetition)?
                .calibrate(scenario, &nominal, &counts, cancelled)?;
            progress();
            Ok(runs)
        })
        .collect();
    let mut runs = vec![];
    for r in results {
        runs.extend(r?);
    }
    let (table, figure) = summarise_study(scenario, &runs, &figure_setup);
    Ok(StudyReport { scenario: scenario.name.clone(), table, figure, runs })
}

/// The touch counts calibrated for set-up `setup`: all its touches, and for the figure's set-up
/// also the scenario's smaller counts (the touches are added plane by plane, round robin).
fn touch_counts(scenario: &Scenario, setup: usize, figure_setup: &str) -> Vec<usize> {
    let s = &scenario.setups[setup];
    let full: usize = s.planes.iter().map(|p| p.touches).sum();
    let mut counts = vec![full];
    if s.name == figure_setup {
        counts.extend(scenario.touch_counts.iter().copied().filter(|&n| n != full));
    }
    counts
}

/// Joint readings, one vector per touch.
pub type Readings = Vec<Vec<f64>>;

/// One repetition of one set-up, as the study simulates it: the perturbed robot (the truth), the
/// true joints of its touches on the set-up's planes and on the verification plane. Every draw
/// comes from the repetition's own random stream (`stream_rng(seed, [setup, repetition])`, and
/// `[setup, repetition, 1 + noise]` for the joint noise), so a repetition can be rebuilt alone.
#[derive(Clone, Debug)]
pub struct Repetition {
    /// The actual robot of this repetition: the nominal model perturbed.
    pub actual: Model,
    setup: usize,
    repetition: usize,
    planes: Vec<PlaneEntry>,
    /// (plane, touch) in the order the touches are added: round robin over the planes.
    order: Vec<(usize, usize)>,
    placed: Vec<PlacedTouches>,
    verification: PlacedTouches,
}

impl Repetition {
    /// Simulates repetition `repetition` of set-up `setup` (indices into the scenario).
    pub fn simulate(scenario: &Scenario, nominal: &Model, setup: usize, repetition: usize) -> Result<Repetition> {
        let s = scenario.setups.get(setup).ok_or_else(|| {
            Error::Data(format!("the scenario has {} set-ups, not {}", scenario.setups.len(), setup + 1))
        })?;
        let sampling = scenario.sampling();
        let mut rng = stream_rng(scenario.seed, &[setup as u64, repetition as u64]);
        let free = nominal.free_indices();
        let actual = perturb(
            nominal,
            &free,
            scenario.perturbation.length_mm * 1e-3,
            scenario.perturbation.angle_deg.to_radians(),
            &mut rng,
        )?;
        let mut placed = vec![];
        for p in &s.planes {
            let touches = place_touches(&actual, &p.plane(), p.touches, &sampling, &mut rng)
                .map_err(|e| scenario.plane_error(Some(setup), &p.name, e.to_string()))?;
            placed.push(touches);
        }
        let v = &scenario.verification;
        let verification = place_touches(&actual, &v.plane(), v.touches, &sampling, &mut rng)
            .map_err(|e| scenario.plane_error(None, &v.name, e.to_string()))?;
        let order = round_robin(&s.planes.iter().map(|p| p.touches).collect::<Vec<_>>());
        let planes = s
            .planes
            .iter()
            .map(|p| PlaneEntry { name: p.name.clone(), plane: p.plane(), estimated: p.estimated })
            .collect();
        Ok(Repetition { actual, setup, repetition, planes, order, placed, verification })
    }

    /// The joint readings with the scenario's noise type `noise`: the touches in the order they
    /// are added, then the verification touches.
    pub fn readings(&self, scenario: &Scenario, noise: usize) -> Result<(Readings, Readings)> {
        let n = scenario.noise.get(noise).ok_or_else(|| {
            Error::Data(format!("the scenario has {} noise types, not {}", scenario.noise.len(), noise + 1))
        })?;
        let jn = JointNoise { shape: n.shape, intensity: n.joint_urad * 1e-6 };
        jn.validate()?;
        let mut rng = stream_rng(scenario.seed, &[self.setup as u64, self.repetition as u64, 1 + noise as u64]);
        let touches = self.order.iter().map(|&(s, k)| jn.apply(&self.placed[s].joints[k], &mut rng)).collect();
        let verification = self.verification.joints.iter().map(|q| jn.apply(q, &mut rng)).collect();
        Ok((touches, verification))
    }

    /// The data set of the first `n` touch readings (from [`Repetition::readings`]).
    pub fn data(&self, readings: &[Vec<f64>], n: usize) -> Result<DataSet> {
        let mut data = DataSet::new(self.actual.n_joints(), self.planes.clone());
        for (&(s, _), q) in self.order.iter().zip(readings).take(n) {
            data.add_touch(s, q)?;
        }
        Ok(data)
    }

    /// True tool points of the verification touches (on the rough plane).
    pub fn verification_points(&self) -> &[Vector3<f64>] {
        &self.verification.points
    }

    /// Calibrates the nominal model on every noise type and touch count, one [`Run`] each.
    fn calibrate(
        &self,
        scenario: &Scenario,
        nominal: &Model,
        counts: &[usize],
        cancelled: &(dyn Fn() -> bool + Sync),
    ) -> Result<Vec<Run>> {
        let fit = FitOptions::default();
        let setup = &scenario.setups[self.setup];
        let mut runs = vec![];
        for (ni, noise) in scenario.noise.iter().enumerate() {
            let (readings, ver_readings) = self.readings(scenario, ni)?;
            let (uncal_mean, _) = verification_errors(nominal, &ver_readings, &self.verification.points)?;
            for &n in counts {
                if cancelled() {
                    return Err(Error::Cancelled);
                }
                let cal = calibrate(nominal, &self.data(&readings, n)?, &fit)?;
                let (mean_error, max_error) =
                    verification_errors(cal.calibrated_model(), &ver_readings, &self.verification.points)?;
                runs.push(Run {
                    setup: setup.name.clone(),
                    noise: noise.name.clone(),
                    repetition: self.repetition,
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
        Ok(runs)
    }
}

/// The study's table (set-up × noise at the full touch count) and figure (the figure set-up's
/// error against touches, per noise).
fn summarise_study(scenario: &Scenario, runs: &[Run], figure_setup: &str) -> (Vec<Cell>, Vec<Cell>) {
    let mut table = vec![];
    let mut figure = vec![];
    for setup in &scenario.setups {
        let full: usize = setup.planes.iter().map(|p| p.touches).sum();
        for noise in &scenario.noise {
            let cell = |n: usize| -> Vec<&Run> {
                runs.iter().filter(|r| r.setup == setup.name && r.noise == noise.name && r.touches == n).collect()
            };
            table.push(summarise(&cell(full)));
            if setup.name == figure_setup {
                let mut counts = scenario.touch_counts.clone();
                counts.sort_unstable();
                for n in counts {
                    let sel = cell(n);
                    if !sel.is_empty() {
                        figure.push(summarise(&sel));
                    }
                }
            }
        }
    }
    (table, figure)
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
        let r = run_study_cancellable(
            &s,
            &|| {
                done.fetch_add(1, Ordering::Relaxed);
            },
            &cancelled,
        );
        assert!(matches!(r, Err(Error::Cancelled)), "{:?}", r.map(|_| ()));
        assert!(done.load(Ordering::Relaxed) < 20, "{} repetitions ran after the cancel", done.load(Ordering::Relaxed));
    }
}
