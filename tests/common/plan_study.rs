//! The planning must-show of the PUMA, paper set-up I: plan on the nominal model, run the
//! planned touches and random selections of the same pool on the study's actual robots (one per
//! seed, perturbed as in the study), calibrate, and measure the error on the study's
//! verification touches and over the task region. Shared by tests/core/plan.rs (few seeds) and the
//! example `plan_setup_i` (100 seeds).
#![allow(dead_code)]

use std::path::Path;

use planecal_core::kinematics::tool_pose;
use planecal_core::measure::PlaneEntry;
use planecal_core::model::Model;
use planecal_core::plan::{self, Candidate, Plan, PlanOptions};
use planecal_core::simulate::{
    Execution, JointNoise, NoiseShape, PAPER_STUDY, Repetition, Scenario, execute, stream_rng,
};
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
    PlanOptions {
        budget,
        pool,
        noise: n.joint_urad * 1e-6,
        roughness: scenario.sampling.roughness_um * 1e-6,
        sampling: scenario.sampling(),
        ..PlanOptions::default()
    }
}

/// The study's verification patch as a task region: `samples` reachable configurations touching
/// the verification plane, drawn like the pool's candidates (a user naming the region where the
/// robot will work).
pub fn verification_task(scenario: &Scenario, nominal: &Model, samples: usize) -> plan::TaskRegion {
    let v = &scenario.verification;
    let planes = [PlaneEntry { name: v.name.clone(), plane: v.plane(), estimated: false }];
    let options = PlanOptions { pool: samples, ..study_options(scenario, 1, samples) };
    let pool = plan::candidate_pool(nominal, &planes, &options, &|| {}).expect("the verification plane is reachable");
    plan::TaskRegion::Joints(pool.into_iter().map(|c| c.joints).collect())
}

/// Mean verification error of the actual robot itself over `seeds` (m): the floor that the
/// verification readings' own noise sets.
pub fn noise_floor(seeds: usize) -> f64 {
    let scenario = paper();
    let nominal = scenario.model().unwrap();
    let per: Vec<f64> = (0..seeds)
        .into_par_iter()
        .map(|seed| {
            let rep = Repetition::simulate(&scenario, &nominal, 0, seed).unwrap();
            let (_, ver) = rep.readings(&scenario, 0).unwrap();
            let a = &rep.actual;
            let e: Vec<f64> = ver
                .iter()
                .zip(rep.verification_points())
                .map(|(q, p)| (tool_pose(a, a.values(), q).unwrap().translation - p).norm())
                .collect();
            e.iter().sum::<f64>() / e.len() as f64
        })
        .collect();
    per.iter().sum::<f64>() / per.len() as f64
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

/// One calibrated run: its mean verification error and the squared task-region errors (m, m²);
/// `None` when the fit returned no calibration.
type Sample = Option<(f64, Vec<f64>)>;

/// What the runs of one seed share.
struct Trial<'a> {
    scenario: &'a Scenario,
    nominal: &'a Model,
    rep: Repetition,
    planes: &'a [PlaneEntry],
    task: &'a [Vec<f64>],
    seed: usize,
}

impl Trial<'_> {
    /// Calibrates the nominal model from `touches` run on the seed's actual robot.
    fn run(&self, touches: &[Candidate], stream: u64) -> Sample {
        let (scenario, rep) = (self.scenario, &self.rep);
        let noise = &scenario.noise[0];
        let execution = Execution {
            noise: JointNoise { shape: NoiseShape::UniformStd, intensity: noise.joint_urad * 1e-6 },
            roughness: scenario.sampling.roughness_um * 1e-6,
            ..Execution::default()
        };
        let mut rng = stream_rng(scenario.seed, &[self.seed as u64, 1000 + stream]);
        let data = execute(&rep.actual, self.planes, touches, &execution, &mut rng).unwrap().data;
        let cal = calibrate(self.nominal, &data, &FitOptions::default()).unwrap();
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
        let task_sq = self
            .task
            .iter()
            .map(|q| {
                let a = tool_pose(&rep.actual, rep.actual.values(), q).unwrap().translation;
                (tool_pose(model, model.values(), q).unwrap().translation - a).norm_squared()
            })
            .collect();
        Some((errs.iter().sum::<f64>() / errs.len() as f64, task_sq))
    }
}

fn collect(results: Vec<Sample>, n_task: usize) -> Errors {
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
    let per_seed: Vec<[Sample; 3]> = (0..seeds)
        .into_par_iter()
        .map(|seed| {
            let rep = Repetition::simulate(&scenario, &nominal, 0, seed).unwrap();
            let trial = Trial { scenario: &scenario, nominal: &nominal, rep, planes: &planes, task, seed };
            let mut rng = stream_rng(scenario.seed, &[seed as u64, 999]);
            let mut pick = |n: usize| -> Vec<Candidate> {
                rand::seq::index::sample(&mut rng, pool.len(), n).into_iter().map(|i| pool[i].clone()).collect()
            };
            let (r1, r2) = (pick(options.budget), pick(2 * options.budget));
            [trial.run(&plan.touches, 0), trial.run(&r1, 1), trial.run(&r2, 2)]
        })
        .collect();
    let mut cols: [Vec<Sample>; 3] = [vec![], vec![], vec![]];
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
