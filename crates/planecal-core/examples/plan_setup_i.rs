//! The planning must-show, 100 seeds: PUMA, paper set-up I, budget 60 (docs/plan.md).
//!
//! `PLAN_TASK=verification cargo run --release -p planecal-core --example plan_setup_i [pool per plane] [restarts] [seeds]`
//! (defaults 1000, 8, 100). `PLAN_TASK=verification` makes the study's verification patch the task
//! region (200 configurations); without it the task region is the workspace (400 configurations
//! within the joint limits). `PLAN_CRITERION=d_optimal` plans D-optimally instead.

#[path = "../../../tests/common/plan_study.rs"]
mod plan_study;

use planecal_core::plan::task_configurations;

fn main() {
    let args: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("numbers")).collect();
    let (pool, restarts, seeds) =
        (args.first().copied().unwrap_or(1000), args.get(1).copied().unwrap_or(8), args.get(2).copied().unwrap_or(100));
    let scenario = plan_study::paper();
    let nominal = scenario.model().unwrap();
    let mut options = plan_study::study_options(&scenario, 60, pool);
    options.restarts = restarts;
    if std::env::var("PLAN_TASK").as_deref() == Ok("verification") {
        options.task = plan_study::verification_task(&scenario, &nominal, 200);
    }
    if let Ok(c) = std::env::var("PLAN_CRITERION") {
        options.criterion = c.parse().unwrap();
    }
    let task = task_configurations(&nominal, &options).unwrap();
    let t0 = std::time::Instant::now();
    let out = plan_study::run(&options, seeds, &task);
    let p = &out.plan;
    println!(
        "pool {} reachable ({} rejected), {} starts, criterion greedy {:.4e} → {:.4e}, {:.1} s",
        p.pool_size,
        p.rejected,
        p.search.starts,
        p.search.greedy,
        p.search.best,
        t0.elapsed().as_secs_f64()
    );
    println!("per plane: {:?}", (0..3).map(|s| p.touches.iter().filter(|t| t.plane == s).count()).collect::<Vec<_>>());
    println!(
        "predicted task mean/p95 mm: planned {:.4}/{:.4}  random {:.4}/{:.4}; condition {:.1} vs {:.1}",
        p.predicted.mean * 1e3,
        p.predicted.p95 * 1e3,
        p.random.mean * 1e3,
        p.random.p95 * 1e3,
        p.condition,
        p.random_condition
    );
    for (name, e) in [("planned 60", &out.planned), ("random 60", &out.random), ("random 120", &out.random_double)] {
        println!(
            "{name:<11} verification {:.4} mm  task RMS {:.4} mm  ({} failed)",
            e.mean_verification() * 1e3,
            e.task_mean() * 1e3,
            e.failed
        );
    }
    println!(
        "noise floor (the actual robot at the noisy verification readings): {:.4} mm",
        plan_study::noise_floor(seeds) * 1e3
    );
    println!(
        "ratios: planned / random 60 = {:.3}, planned / random 120 = {:.3}; predicted / simulated task = {:.3}",
        out.planned.mean_verification() / out.random.mean_verification(),
        out.planned.mean_verification() / out.random_double.mean_verification(),
        p.predicted.mean / out.planned.task_mean()
    );
}
