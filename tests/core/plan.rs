//! Planning a calibration (`planecal_core::plan`): planned touches beat random ones from the same
//! pool on the study's set-up I, the predicted error matches the simulated one, the set-ups
//! I–IV rank as in the study, the plan is deterministic for any thread count, the exchange never
//! loses to its greedy start, the prediction matches a Monte-Carlo of the linearised problem, and
//! bad input fails naming the item. The 100-seed figures are the `#[ignore]`d test at the end
//! (command and output in docs/plan.md).

use crate::common::plan_study;

use nalgebra::DMatrix;
use planecal_core::measure::{Estimate, Layout, PlaneEntry, Problem};
use planecal_core::plan::{self, PlanOptions, TaskRegion, predicted_accuracy, task_configurations};
use planecal_core::simulate::stream_rng;
use planecal_core::{Error, Plane, analyze};
use proptest::prelude::*;
use rand::Rng;

/// Small pools and few restarts: the CI versions run in a debug build.
fn cheap(budget: usize, pool: usize) -> PlanOptions {
    let scenario = plan_study::paper();
    PlanOptions {
        restarts: 1,
        task: TaskRegion::Workspace { samples: 100 },
        ..plan_study::study_options(&scenario, budget, pool)
    }
}

#[test]
fn planned_touches_beat_random_ones_and_the_prediction_holds_on_setup_i() {
    let scenario = plan_study::paper();
    let nominal = scenario.model().unwrap();
    let mut options = cheap(60, 120);
    options.task = plan_study::verification_task(&scenario, &nominal, 40);
    let task = task_configurations(&nominal, &options).unwrap();
    let out = plan_study::run(&options, 8, &task);
    let (p, r, r2) = (&out.planned, &out.random, &out.random_double);
    assert_eq!(p.failed + r.failed + r2.failed, 0, "every run calibrates");
    assert_eq!(out.plan.identifiable.len(), 23, "{:?}", out.plan.identifiable);
    // 8 seeds and a pool of 360: margins well inside what the 100-seed run shows (docs/plan.md).
    let ratio = p.mean_verification() / r.mean_verification();
    assert!(ratio < 0.8, "planned / random 60 = {ratio}");
    assert!(out.plan.predicted.mean < 0.8 * out.plan.random.mean, "{:?} vs {:?}", out.plan.predicted, out.plan.random);
    let agreement = out.plan.predicted.mean / p.task_mean();
    assert!((0.7..1.3).contains(&agreement), "predicted / simulated task-region error = {agreement}");
}

#[test]
fn the_layout_ranking_agrees_with_the_study() {
    let scenario = plan_study::paper();
    let nominal = scenario.model().unwrap();
    let layouts: Vec<plan::LayoutCandidate> = (0..4)
        .map(|s| plan::LayoutCandidate {
            name: scenario.setups[s].name.clone(),
            planes: plan_study::setup_planes(&scenario, s),
        })
        .collect();
    let ranks = plan::rank_layouts(&nominal, &layouts, &cheap(60, 80), &|| {}).unwrap();
    let names: Vec<&str> = ranks.iter().map(|r| r.name.as_str()).collect();
    assert_eq!(names, ["II", "I", "III", "IV"], "{ranks:#?}");
    assert!(ranks[..3].iter().all(|r| r.rejected.is_none()));
    let why = ranks[3].rejected.as_deref().expect("set-up IV is rejected");
    assert!(why.contains("unobservable") && why.contains("parallel to every known plane"), "{why}");
}

#[test]
fn the_same_seed_gives_the_same_plan_whatever_the_thread_count() {
    let scenario = plan_study::paper();
    let nominal = scenario.model().unwrap();
    let planes = plan_study::setup_planes(&scenario, 0);
    let options = PlanOptions { budget: 30, ..cheap(30, 40) };
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| plan::plan(&nominal, &planes, &options, &|| {}).unwrap())
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(serde_json::to_string(&one).unwrap(), serde_json::to_string(&two).unwrap());
    let other = plan::plan(&nominal, &planes, &PlanOptions { seed: 1, ..options.clone() }, &|| {}).unwrap();
    assert_ne!(one.touches, other.touches, "another seed draws another pool");
}

/// The information of the planned data and the Monte-Carlo of the linearised weighted fit: the
/// residual of touch i is `aᵢᵀδ + eᵢ`, eᵢ the joint noise through `nᵀJ_q` (uniform, σ per joint)
/// plus the roughness (uniform ±r); the weighted least-squares δ moves the tool point by `J_t δ`.
fn monte_carlo_task_error(options: &PlanOptions, plan: &plan::Plan, planes: &[PlaneEntry], draws: usize) -> f64 {
    let scenario = plan_study::paper();
    let nominal = scenario.model().unwrap();
    let data = plan.data_set(planes, nominal.n_joints()).unwrap();
    let layout = Layout::new(&data, nominal.free_indices());
    let problem = Problem::new(&nominal, &data, &layout).unwrap();
    let est = Estimate::initial(&nominal, &data);
    let cols = analyze(&problem, &est, &Default::default()).unwrap().identifiable;
    let (n, nc) = (data.n_touches(), layout.n_cols());
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * nc];
    problem.linearize(&est, &mut r, &mut jac);
    let rows: Vec<nalgebra::RowDVector<f64>> = (0..n)
        .map(|i| {
            let (s, q) = data.touch(i);
            let (_, jq) = planecal_core::joint_jacobian(&nominal, nominal.values(), q).unwrap();
            (planes[s].plane.normal().transpose() * jq.rows(0, 3)).into_owned()
        })
        .collect();
    let sd: Vec<f64> = rows
        .iter()
        .map(|g| (options.noise.powi(2) * g.norm_squared() + options.roughness.powi(2) / 3.0).sqrt())
        .collect();
    let a = DMatrix::from_fn(n, cols.len(), |i, j| jac[i * nc + cols[j]] / sd[i]);
    let solve = (a.transpose() * &a).cholesky().unwrap();
    let task = task_configurations(&nominal, options).unwrap();
    let jt: Vec<DMatrix<f64>> = task
        .iter()
        .map(|q| {
            let mut ws = planecal_core::kinematics::Workspace::new(&nominal);
            planecal_core::point_jacobian(&nominal, nominal.values(), &mut ws, q);
            DMatrix::from_fn(3, cols.len(), |ax, j| ws.row(ax)[layout.robot[cols[j]]])
        })
        .collect();
    let mut rng = stream_rng(7, &[]);
    let mut sq = vec![0.0; task.len()];
    for _ in 0..draws {
        let e = nalgebra::DVector::from_fn(n, |i, _| {
            let joint: f64 =
                rows[i].iter().map(|g| g * rng.random_range(-1.0..1.0) * 3f64.sqrt() * options.noise).sum();
            (joint + rng.random_range(-1.0..1.0) * options.roughness) / sd[i]
        });
        let delta = solve.solve(&(a.transpose() * e));
        for (t, j) in jt.iter().enumerate() {
            sq[t] += (j * &delta).norm_squared();
        }
    }
    sq.iter().map(|s| (s / draws as f64).sqrt()).sum::<f64>() / task.len() as f64
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3, ..ProptestConfig::default() })]

    /// The exchange starts from the greedy selection and only accepts improvements; the
    /// prediction is the exact covariance of the linearised weighted fit (Monte-Carlo within 10 %).
    #[test]
    fn the_exchange_never_loses_to_its_greedy_start_and_the_prediction_matches_a_monte_carlo(
        seed in 0u64..1000,
        budget in 30usize..45,
        d_optimal in any::<bool>(),
    ) {
        let scenario = plan_study::paper();
        let nominal = scenario.model().unwrap();
        let planes = plan_study::setup_planes(&scenario, 1);
        let mut options = PlanOptions { seed, budget, ..cheap(budget, 40) };
        options.task = TaskRegion::Workspace { samples: 30 };
        if d_optimal {
            options.criterion = plan::Criterion::DOptimal;
        }
        let p = plan::plan(&nominal, &planes, &options, &|| {}).unwrap();
        prop_assert!(p.search.best <= p.search.greedy, "{:?}", p.search);
        let data = p.data_set(&planes, nominal.n_joints()).unwrap();
        let predicted = predicted_accuracy(&nominal, &data, &nominal.free_indices(), &options).unwrap();
        prop_assert!((predicted.mean - p.predicted.mean).abs() <= 1e-9 * p.predicted.mean, "{predicted:?} vs {:?}", p.predicted);
        let mc = monte_carlo_task_error(&options, &p, &planes, 400);
        prop_assert!((mc / predicted.mean - 1.0).abs() < 0.1, "Monte-Carlo {mc} vs predicted {}", predicted.mean);
    }
}

#[test]
fn bad_input_fails_naming_the_item() {
    let scenario = plan_study::paper();
    let nominal = scenario.model().unwrap();
    let planes = plan_study::setup_planes(&scenario, 0);
    let quiet = &|| {};
    // A budget below the identifiable set.
    let e = plan::plan(&nominal, &planes, &cheap(10, 40), quiet).unwrap_err().to_string();
    assert!(e.contains("`budget` = 10") && e.contains("23 unknowns"), "{e}");
    // A plate out of reach.
    let mut far = planes.clone();
    far[2] =
        PlaneEntry { name: "ceiling".into(), plane: Plane::from_height_and_tilts(5.0, 0.0, 0.0), estimated: false };
    match plan::plan(&nominal, &far, &cheap(60, 20), quiet) {
        Err(Error::Plane { name, reason }) => {
            assert_eq!(name, "ceiling");
            assert!(reason.contains("unreachable") && reason.contains("none of the 20"), "{reason}");
        }
        other => panic!("expected the unreachable plane, got {:?}", other.map(|p| p.touches.len())),
    }
    // A task configuration beyond a joint limit, a task point out of reach.
    let mut q = vec![0.0; 6];
    q[1] = 1.0; // link2's upper limit is 45°
    let beyond = PlanOptions { task: TaskRegion::Joints(vec![vec![0.0; 6], q]), ..cheap(60, 20) };
    let e = task_configurations(&nominal, &beyond).unwrap_err().to_string();
    assert!(e.contains("task configuration 1") && e.contains("`link2`") && e.contains("outside its limits"), "{e}");
    let far_point = PlanOptions { task: TaskRegion::Points(vec![[0.3, 0.2, 0.1], [4.0, 0.0, 0.0]]), ..cheap(60, 20) };
    let e = task_configurations(&nominal, &far_point).unwrap_err().to_string();
    assert!(e.contains("task point 1") && e.contains("outside the robot's reach"), "{e}");
    // An empty pool, a noise that is not a number.
    for (o, field) in [
        (PlanOptions { pool: 0, ..PlanOptions::default() }, "`pool`"),
        (PlanOptions { noise: f64::NAN, ..PlanOptions::default() }, "`noise`"),
        (PlanOptions { budget: 0, ..PlanOptions::default() }, "`budget`"),
    ] {
        let e = plan::plan(&nominal, &planes, &o, quiet).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
    // The options file names the line and key.
    let e = PlanOptions::from_toml_str("budget = 60\npool = -3\n", "plan.toml").unwrap_err().to_string();
    assert!(e.starts_with("plan.toml:2: pool"), "{e}");
    let e = PlanOptions::from_toml_str("budgte = 60\n", "plan.toml").unwrap_err().to_string();
    assert!(e.contains("plan.toml:1") && e.contains("budgte"), "{e}");
}

/// The must-show with 100 seeds (a few minutes in release):
/// `cargo test --release -p planecal-core --test integration -- plan:: --ignored` (docs/plan.md).
#[test]
#[ignore]
fn must_show_setup_i_100_seeds() {
    let scenario = plan_study::paper();
    let nominal = scenario.model().unwrap();
    let mut options = plan_study::study_options(&scenario, 60, 1000);
    options.task = plan_study::verification_task(&scenario, &nominal, 200);
    let task = task_configurations(&nominal, &options).unwrap();
    let out = plan_study::run(&options, 100, &task);
    let (p, r, r2) = (&out.planned, &out.random, &out.random_double);
    let (v, v1, v2) = (p.mean_verification(), r.mean_verification(), r2.mean_verification());
    println!("verification mm: planned {:.4}, random 60 {:.4}, random 120 {:.4}", v * 1e3, v1 * 1e3, v2 * 1e3);
    println!("task-region mm: predicted {:.4}, simulated {:.4}", out.plan.predicted.mean * 1e3, p.task_mean() * 1e3);
    assert!(v <= 0.65 * v1, "planned / random 60 = {}", v / v1);
    assert!(v <= v2, "planned / random 120 = {}", v / v2);
    let agreement = out.plan.predicted.mean / p.task_mean();
    assert!((0.75..=1.25).contains(&agreement), "predicted / simulated = {agreement}");
}
