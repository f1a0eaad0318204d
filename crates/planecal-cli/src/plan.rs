//! `planecal plan`: choose the touches of a calibration before making them — the touch program,
//! the identifiable set, the predicted accuracy beside a random selection — or rank plate
//! layouts by their plans. Everything is computed by `planecal_core::plan`; this file reads the
//! inputs, draws the progress and prints mm.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use clap::Args;
use planecal_core::io::conventions::Conventions;
use planecal_core::io::{ProgramUnits, load_planes_file, touch_program_to_string};
use planecal_core::measure::PlaneEntry;
use planecal_core::plan::{
    self, Criterion, LayoutRank, Plan, PlanOptions, TaskRegion, load_layouts, planes_for_plan, progress_steps,
    rank_layouts,
};
use planecal_core::{Error, Model, Result};
use serde_json::json;

use crate::flags;
use crate::model_args::ModelArgs;
use crate::output::{self, Outputs, Target};
use crate::study::{ProgressArgs, Ticker};

/// Arguments of `planecal plan`.
#[derive(Args)]
pub struct PlanCmd {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Planes file (TOML): the plates to touch, known or estimated (an estimated plane needs
    /// its guessed pose, where the touches are drawn).
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present = "layouts",
        conflicts_with = "layouts",
        help_heading = "Plan"
    )]
    pub planes: Option<PathBuf>,
    /// Layouts file (TOML): `[[layout]]` tables with `name` and `planes` (a planes file,
    /// relative to the layouts file). Plans each and ranks them.
    #[arg(long, value_name = "FILE", help_heading = "Plan")]
    pub layouts: Option<PathBuf>,
    /// Plan options (TOML, SI units: rad, m): budget, pool, criterion, noise, roughness,
    /// sampling, min_singular_value, task, restarts, seed. The flags below override it.
    #[arg(long, value_name = "FILE", help_heading = "Plan")]
    pub options: Option<PathBuf>,
    /// Touches to select, all planes together (default 60).
    #[arg(long, value_parser = flags::at_least_one, help_heading = "Plan")]
    pub budget: Option<usize>,
    /// Candidate touches drawn per plane (default 1000).
    #[arg(long, value_parser = flags::at_least_one, help_heading = "Plan")]
    pub pool: Option<usize>,
    /// What the selection optimises (default i_optimal: the mean predicted tool-point error
    /// over the task region).
    #[arg(long, value_parser = flags::named::<Criterion>(), help_heading = "Plan")]
    pub criterion: Option<Criterion>,
    /// Exchange runs from random starts after the greedy one (default 8).
    #[arg(long, help_heading = "Plan")]
    pub restarts: Option<usize>,
    /// Seed of every random draw (default 0).
    #[arg(long, help_heading = "Plan")]
    pub seed: Option<u64>,
    /// Joint conventions of the controller that runs the program (TOML, as `calibrate
    /// --joints`): the joint targets are written in them, so the recorded log reads back with
    /// the same file. Without it the program holds the model's joints (deg, mm).
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub joints: Option<PathBuf>,
    /// Output directory for `touches.csv` (the touch program, in the touch-log format) and
    /// `plan.json`; created if missing. Nothing is written without it.
    #[arg(long, value_name = "DIR", help_heading = "Output")]
    pub out: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long, help_heading = "Output")]
    pub json: bool,
    #[command(flatten)]
    pub progress: ProgressArgs,
}

/// Output file names inside `--out`.
const PROGRAM_FILE: &str = "touches.csv";
const PLAN_FILE: &str = "plan.json";

pub fn run(a: PlanCmd) -> Result<ExitCode> {
    let mut inputs = a.model.inputs();
    inputs.extend(a.planes.as_deref().map(|p| ("--planes", p)));
    inputs.extend(a.layouts.as_deref().map(|p| ("--layouts", p)));
    inputs.extend(a.options.as_deref().map(|p| ("--options", p)));
    inputs.extend(a.joints.as_deref().map(|p| ("--joints", p)));
    let paths: Vec<PathBuf> = a.out.iter().flat_map(|d| [d.join(PROGRAM_FILE), d.join(PLAN_FILE)]).collect();
    if let Some(dir) = &a.out {
        if dir.exists() && !dir.is_dir() {
            return Err(Error::Io {
                path: dir.clone(),
                source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "--out must be a directory"),
            });
        }
        if dir.is_dir() {
            Outputs::plan(&inputs, &targets(&paths))?;
        }
    }
    let options = options(&a)?;
    let (model, _) = a.model.load()?;
    let conventions = a.joints.as_deref().map(|p| Conventions::load(p, &model)).transpose()?;
    let program = Program { model: &model, conventions: conventions.as_ref() };
    match &a.layouts {
        Some(path) => {
            let layouts = load_layouts(path)?;
            let steps: usize = layouts.iter().map(|l| progress_steps(l.planes.len(), &options)).sum();
            let ticker = Ticker::new(steps as u64, every(&a.progress), "candidates and exchange starts");
            let ranks = rank_layouts(&model, &layouts, &options, &|| ticker.tick());
            ticker.finish();
            let ranks = ranks?;
            let best = ranks.first().filter(|r| r.rejected.is_none());
            let written = match (best, &a.out) {
                (Some(b), Some(dir)) => {
                    let planes = &layouts.iter().find(|l| l.name == b.name).expect("ranked layouts exist").planes;
                    let plan = b.plan.as_ref().expect("an accepted layout has a plan");
                    let value = json!({ "units": "SI (m, rad)", "best": b.name, "ranking": ranks });
                    write(dir, &inputs, &paths, &program, planes, plan, value)?
                }
                _ => vec![],
            };
            if a.json {
                println!("{}", output::json(&json!({ "units": "SI (m, rad)", "ranking": ranks, "written": written })));
            } else {
                print_ranking(&model, &options, &ranks);
                print_written(&written);
            }
            if best.is_none() {
                eprintln!("planecal: every layout is rejected (see the reasons above); nothing written");
                return Ok(ExitCode::from(1));
            }
        }
        None => {
            let path = a.planes.as_deref().expect("clap requires --planes without --layouts");
            let planes = planes_for_plan(&load_planes_file(path)?)?;
            let ticker = Ticker::new(progress_steps(planes.len(), &options) as u64, every(&a.progress), "steps");
            let result = plan::plan(&model, &planes, &options, &|| ticker.tick());
            ticker.finish();
            let p = result?;
            let incomplete = p.observability.has_unobservable();
            let written = match &a.out {
                Some(dir) if !incomplete => {
                    let value = serde_json::to_value(&p).expect("plans serialise");
                    write(
                        dir,
                        &inputs,
                        &paths,
                        &program,
                        &planes,
                        &p,
                        json!({ "units": "SI (m, rad)", "plan": value }),
                    )?
                }
                _ => vec![],
            };
            if a.json {
                println!("{}", output::json(&json!({ "units": "SI (m, rad)", "plan": p, "written": written })));
            } else {
                print_plan(&model, &planes, &options, &p);
                print_written(&written);
            }
            if incomplete {
                eprintln!(
                    "planecal: the planned touches leave the calibration incomplete (see `not identifiable` above); nothing written: add a plane, fix the lost parameters (--fix) or change the layout"
                );
                return Ok(ExitCode::from(1));
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn targets(paths: &[PathBuf]) -> Vec<Target<'_>> {
    paths.iter().map(|p| ("--out", p.as_path())).collect()
}

fn every(p: &ProgressArgs) -> Duration {
    Duration::from_secs_f64(p.progress_every)
}

/// The options file (or the defaults) with the flags applied, checked by the core.
fn options(a: &PlanCmd) -> Result<PlanOptions> {
    let mut o = match &a.options {
        Some(p) => PlanOptions::load(p)?,
        None => PlanOptions::default(),
    };
    o.budget = a.budget.unwrap_or(o.budget);
    o.pool = a.pool.unwrap_or(o.pool);
    o.criterion = a.criterion.unwrap_or(o.criterion);
    o.restarts = a.restarts.unwrap_or(o.restarts);
    o.seed = a.seed.unwrap_or(o.seed);
    o.validate()?;
    Ok(o)
}

/// What the touch program is written for: the model's joints, in the controller's conventions
/// when `--joints` names them.
struct Program<'a> {
    model: &'a Model,
    conventions: Option<&'a Conventions>,
}

/// Writes the touch program (`io::touch_program`: the touch-log format `calibrate` reads back,
/// deg/mm, with target numbers and approach directions) and the JSON into `dir` (created if
/// missing), all or nothing.
fn write(
    dir: &Path,
    inputs: &[Target<'_>],
    paths: &[PathBuf],
    program: &Program<'_>,
    planes: &[PlaneEntry],
    plan: &Plan,
    mut value: serde_json::Value,
) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Io { path: dir.into(), source })?;
    let mut outputs = Outputs::plan(inputs, &targets(paths))?;
    let run_id = outputs.run_id().to_string();
    value["run_id"] = json!(run_id);
    let text = touch_program_to_string(
        program.model,
        planes,
        &plan.touches,
        ProgramUnits::default(),
        program.conventions,
        &format!("planecal run-id: {run_id}"),
    )?;
    outputs.add(paths[0].clone(), text);
    outputs.add(paths[1].clone(), output::json(&value) + "\n");
    outputs.write()?;
    Ok(outputs.paths())
}

fn task_words(model: &Model, options: &PlanOptions) -> String {
    match &options.task {
        TaskRegion::Workspace { samples } => {
            format!("{samples} configurations drawn within the joint limits of `{}`", model.name())
        }
        TaskRegion::Joints(q) => format!("{} given joint configurations", q.len()),
        TaskRegion::Points(p) => format!("{} given tool points", p.len()),
    }
}

fn criterion_words(c: Criterion) -> &'static str {
    match c {
        Criterion::IOptimal => "I-optimal (mean predicted tool-point variance over the task region)",
        Criterion::DOptimal => "D-optimal (log det of the information on the identifiable set)",
    }
}

fn print_plan(model: &Model, planes: &[PlaneEntry], options: &PlanOptions, p: &Plan) {
    println!("{}", output::model_line(model));
    println!(
        "plan: {} touches chosen from {} reachable candidates ({} of {} drawn rejected: out of reach, within 2° / 2 mm of a joint limit, or near-singular)",
        p.touches.len(),
        p.pool_size,
        p.rejected,
        p.pool_size + p.rejected
    );
    println!("criterion: {}; {} exchange starts", criterion_words(options.criterion), p.search.starts);
    println!("task region: {}", task_words(model, options));
    let per: Vec<String> = planes
        .iter()
        .enumerate()
        .map(|(s, e)| format!("{} {}", e.name, p.touches.iter().filter(|t| t.plane == s).count()))
        .collect();
    println!("touches per plane: {}", per.join(", "));
    println!("\nidentifiable ({}): {}", p.identifiable.len(), p.identifiable.join(" "));
    for l in &p.observability.lost {
        println!("not identifiable: {} — {} ({})", l.parameter, l.description, l.kind);
    }
    if p.observability.length_reference.scale_lost {
        print!("\n{}", p.observability.length_reference.summary());
    }
    println!("\npredicted 1σ tool-point error over the task region (RMS length per configuration), mm:");
    println!("  {:<28} {:>10} {:>16}", "", "planned", "random");
    println!("  {:<28} {:>10} {:>16}", "", "", "(same budget and pool)");
    println!("  {:<28} {:>10} {:>16}", "mean", output::mm(p.predicted.mean), output::mm(p.random.mean));
    println!("  {:<28} {:>10} {:>16}", "95th percentile", output::mm(p.predicted.p95), output::mm(p.random.p95));
    println!("  {:<28} {:>10.1} {:>16.1}", "condition number (SI)", p.condition, p.random_condition);
    println!(
        "  noise model: joints σ = {:.1} µrad, plane roughness ±{:.1} µm",
        options.noise * 1e6,
        options.roughness * 1e6
    );
}

fn print_ranking(model: &Model, options: &PlanOptions, ranks: &[LayoutRank]) {
    println!("{}", output::model_line(model));
    println!(
        "layouts ranked by predicted mean tool-point error, {} touches each; criterion: {}",
        options.budget,
        criterion_words(options.criterion)
    );
    println!("task region: {}", task_words(model, options));
    println!("\n  {:<16} {:>10} {:>10} {:>10} {:>7}  status", "layout", "mean mm", "p95 mm", "cond", "rank");
    for r in ranks {
        let (mean, p95, cond, rank) = match &r.plan {
            Some(p) => (
                output::mm(p.predicted.mean),
                output::mm(p.predicted.p95),
                format!("{:.1}", p.condition),
                format!("{}/{}", p.rank, p.observability.columns.len()),
            ),
            None => ("—".into(), "—".into(), "—".into(), "—".into()),
        };
        let (mean, p95) = if r.rejected.is_some() { ("—".into(), "—".into()) } else { (mean, p95) };
        let status = r.rejected.as_ref().map_or("ok".to_string(), |why| format!("rejected: {why}"));
        println!("  {:<16} {:>10} {:>10} {:>10} {:>7}  {status}", r.name, mean, p95, cond, rank);
    }
    let accepted: Vec<&LayoutRank> = ranks.iter().filter(|r| r.rejected.is_none()).collect();
    if let Some(best) = accepted.first() {
        let p = best.plan.as_ref().expect("an accepted layout has a plan");
        let why = match accepted.get(1).and_then(|r| r.plan.as_ref().map(|q| (r, q))) {
            Some((next, q)) => format!(
                "its planned touches predict {} mm mean error against {} mm for `{}`, the next best (condition number {:.1} against {:.1})",
                output::mm(p.predicted.mean),
                output::mm(q.predicted.mean),
                next.name,
                p.condition,
                q.condition
            ),
            None => format!(
                "the only layout that identifies everything ({} mm predicted mean error)",
                output::mm(p.predicted.mean)
            ),
        };
        println!("\nbest: `{}` — {why}", best.name);
    }
}

fn print_written(written: &[String]) {
    if !written.is_empty() {
        println!("\nwrote {}", written.join(", "));
    }
}
