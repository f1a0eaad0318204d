//! The planning must-show of the PUMA, paper set-up I: plan on the nominal model, run the
//! planned touches and random selections of the same pool on the study's actual robots (one per
//! seed, perturbed as in the study), calibrate, and measure the error on the study's
//! verification touches and over the task region. Shared by tests/plan.rs (few seeds) and the
//! example `plan_setup_i` (100 seeds).
#![allow(dead_code)]

use std::path::Path;

use planecal_core::kinematics::tool_pose;
use planecal_core::measure::PlaneEntry;
use planecal_core::model::Model;
use planecal_core::plan::{self, Candidate, Plan, PlanOptions};
use planecal_core::simulate::{JointNoise, NoiseShape, PAPER_STUDY, Repetition, Scenario, stream_rng};
use planecal_core::{FitOptions, Status, calibrate};
use rayon::prelude::*;

/// The study's scenario.
pub fn paper() -> Scenario {
    Scenario::from_toml(PAPER_STUDY, Path::new("paper_study.toml")).expect("the shipped study parses")
}

/// The known planes of the study's set-up `setup` (index).
pub fn setup_planes(scenario: &Scenario, setup: usize) -> Vec<PlaneEntry> {
    scenario.setups[setup]
        .planes
        .iter()
        .map(|p| PlaneEntry { name: p.name.clone(), plane: p.plane(), estimated: false })
        .collect()
}

/// Plan options with the study's noise type I, roughness and sampling.
pub fn study_options(scenario: &Scenario, budget: usize, pool: usize) -> PlanOptions {
    let n = &scenario.noise[0];
    let sampling = planecal_core::simulate::Sampling { roughness: 0.0, ..scenario.sampling() };
    PlanOptions {
        budget,
        pool,
        noise: n.joint_urad * 1e-6,
        roughness: scenario.sampling.roughness_um * 1e-6,
        sampling,
        ..PlanOptions::default()
    }
}

/// Errors of one selection over the seeds.
#[derive(Clone, Debug, Default)]
pub struct Errors {
    /// Mean verification error per seed (m), calibrated runs only.
    pub verification: Vec<f64>,
    /// Per task configuration, the squared error of every seed (m²).
    pub task_sq: Vec<Vec<f64>>,
    /// Runs that did not return a calibration.
    pub failed: usize,
}

impl Errors {
    /// Mean over seeds of the mean verification error (m).
    pub fn mean_verification(&self) -> f64 {
        self.verification.iter().sum::<f64>() / self.verification.len() as f64
    }

    /// Mean over task configurations of the RMS error over seeds (m): what
    /// `Accuracy::mean` predicts.
    pub fn task_mean(&self) -> f64 {
        let rms: Vec<f64> = self.task_sq.iter().map(|v| (v.iter().sum::<f64>() / v.len() as f64).sqrt()).collect();
        rms.iter().sum::<f64>() / rms.len() as f64
    }
}

/// The figures of one run of the must-show.
#[derive(Debug)]
pub struct Outcome {
    /// The plan.
    pub plan: Plan,
    /// Planned touches.
    pub planned: Errors,
    /// Random selections of the budget from the same pool (a new one per seed).
    pub random: Errors,
    /// Random selections of twice the budget.
    pub random_double: Errors,
}

/// Calibrates `nominal` from `touches` run on the seed's actual robot; pushes the errors.
fn run_one(
    scenario: &Scenario,
    nominal: &Model,
    rep: &Repetition,
    planes: &[PlaneEntry],
    touches: &[Candidate],
    task: &[Vec<f64>],
    stream: u64,
    seed: usize,
) -> Option<(f64, Vec<f64>)> {
    let noise = &scenario.noise[0];
    let jn = JointNoise { shape: NoiseShape::UniformStd, intensity: noise.joint_urad * 1e-6 };
    let mut rng = stream_rng(scenario.seed, &[seed as u64, 1000 + stream]);
    let data =
        plan::execute(&rep.actual, planes, touches, &jn, scenario.sampling.roughness_um * 1e-6, &mut rng).unwrap();
    let cal = calibrate(nominal, &data, &FitOptions::default()).unwrap();
    if cal.termination.status() != Status::Converged {
        return None;
    }
    let model = cal.calibrated_model();
    let (_, ver) = rep.readings(scenario, 0).unwrap();
    let errs: Vec<f64> = ver
        .iter()
        .zip(rep.verification_points())
        .map(|(q, p)| (tool_pose(model, model.values(), q).unwrap().translation - p).norm())
        .collect();
    let task_sq = task
        .iter()
        .map(|q| {
            let a = tool_pose(&rep.actual, rep.actual.values(), q).unwrap().translation;
            (tool_pose(model, model.values(), q).unwrap().translation - a).norm_squared()
        })
        .collect();
    Some((errs.iter().sum::<f64>() / errs.len() as f64, task_sq))
}

fn collect(results: Vec<Option<(f64, Vec<f64>)>>, n_task: usize) -> Errors {
    let mut e = Errors { task_sq: vec![vec![]; n_task], ..Errors::default() };
    for r in results {
        match r {
            Some((v, t)) => {
                e.verification.push(v);
                t.into_iter().enumerate().for_each(|(i, x)| e.task_sq[i].push(x));
            }
            None => e.failed += 1,
        }
    }
    e
}

/// Plans set-up I with `options`, then runs `seeds` seeds of the planned touches and of random
/// selections of the budget and of twice the budget from the same pool. The task configurations
/// are drawn like the plan's (`task`).
pub fn run(options: &PlanOptions, seeds: usize, task: &[Vec<f64>]) -> Outcome {
    let scenario = paper();
    let nominal = scenario.model().unwrap();
    let planes = setup_planes(&scenario, 0);
    let plan = plan::plan(&nominal, &planes, options, &|| {}).expect("set-up I plans");
    let pool = plan::candidate_pool(&nominal, &planes, options, &|| {}).unwrap();
    let per_seed: Vec<[Option<(f64, Vec<f64>)>; 3]> = (0..seeds)
        .into_par_iter()
        .map(|seed| {
            let rep = Repetition::simulate(&scenario, &nominal, 0, seed).unwrap();
            let mut rng = stream_rng(scenario.seed, &[seed as u64, 999]);
            let pick = |n: usize, rng: &mut rand_chacha::ChaCha8Rng| -> Vec<Candidate> {
                rand::seq::index::sample(rng, pool.len(), n).into_iter().map(|i| pool[i].clone()).collect()
            };
            let r1 = pick(options.budget, &mut rng);
            let r2 = pick(2 * options.budget, &mut rng);
            [
                run_one(&scenario, &nominal, &rep, &planes, &plan.touches, task, 0, seed),
                run_one(&scenario, &nominal, &rep, &planes, &r1, task, 1, seed),
                run_one(&scenario, &nominal, &rep, &planes, &r2, task, 2, seed),
            ]
        })
        .collect();
    let mut cols: [Vec<Option<(f64, Vec<f64>)>>; 3] = [vec![], vec![], vec![]];
    for [a, b, c] in per_seed {
        cols[0].push(a);
        cols[1].push(b);
        cols[2].push(c);
    }
    let [a, b, c] = cols;
    Outcome {
        plan,
        planned: collect(a, task.len()),
        random: collect(b, task.len()),
        random_double: collect(c, task.len()),
    }
}
