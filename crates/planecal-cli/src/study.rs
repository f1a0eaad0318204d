//! `planecal study` and `planecal simulate`: run scenarios, print the table and figure data
//! with the paper's values beside ours, write JSON and CSV.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use planecal_core::Result;
use planecal_core::simulate::{Cell, PAPER_STUDY, Scenario, StudyReport, run_study};

use crate::flags;
use crate::output::{self, Outputs, Target};

/// Progress of a study: a bar on a terminal; elsewhere (a log file, CI) one line every
/// `every`, so a long run shows it is alive without flooding the log. `planecal plan` shares it.
pub(crate) struct Ticker {
    bar: Option<ProgressBar>,
    unit: &'static str,
    done: AtomicU64,
    total: u64,
    every: Duration,
    started: Instant,
    last_line: Mutex<Instant>,
}

impl Ticker {
    /// A ticker of `total` steps called `unit` (e.g. `repetitions`).
    pub(crate) fn new(total: u64, every: Duration, unit: &'static str) -> Ticker {
        let bar = std::io::stderr().is_terminal().then(|| {
            let b = ProgressBar::new(total);
            b.set_style(
                ProgressStyle::with_template(&format!("{{bar:40}} {{pos}}/{{len}} {unit}, {{elapsed}}"))
                    .expect("static template"),
            );
            b
        });
        let now = Instant::now();
        Ticker { bar, unit, done: AtomicU64::new(0), total, every, started: now, last_line: Mutex::new(now) }
    }

    pub(crate) fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(b) = &self.bar {
            b.inc(1);
            return;
        }
        let mut last = self.last_line.lock().unwrap_or_else(|p| p.into_inner());
        if last.elapsed() >= self.every && done < self.total {
            *last = Instant::now();
            eprintln!("planecal: {done}/{} {}, {:.0} s", self.total, self.unit, self.started.elapsed().as_secs_f64());
        }
    }

    pub(crate) fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Arguments of `planecal study`.
#[derive(Args)]
pub struct StudyArgs {
    /// Which study (`paper`).
    name: String,
    /// Repetitions (seeds) per set-up; default: the study's (100 for `paper`).
    #[arg(long)]
    seeds: Option<usize>,
    /// Directory for `NAME.json` and `NAME-table.csv`, `NAME-figure.csv`, `NAME-runs.csv`.
    #[arg(long, default_value = "planecal-out")]
    out: PathBuf,
    /// Print the report as JSON instead of tables.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    progress: ProgressArgs,
}

/// How progress is shown.
#[derive(Args)]
pub struct ProgressArgs {
    /// Seconds between progress lines on stderr when it is not a terminal (a log file, CI);
    /// a terminal shows a progress bar instead.
    #[arg(long, value_name = "SECONDS", default_value_t = 10.0, value_parser = flags::positive, allow_negative_numbers = true)]
    pub(crate) progress_every: f64,
}

/// Arguments of `planecal simulate`.
#[derive(Args)]
pub struct SimulateArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Override the scenario's repetitions.
    #[arg(long)]
    seeds: Option<usize>,
    /// Output directory.
    #[arg(long, default_value = "planecal-out")]
    out: PathBuf,
    /// Print the report as JSON instead of tables.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    progress: ProgressArgs,
}

pub fn study(a: StudyArgs) -> Result<ExitCode> {
    if a.name != "paper" {
        return Err(planecal_core::Error::Data(format!("unknown study `{}` (known: paper)", a.name)));
    }
    let scenario = Scenario::from_toml(PAPER_STUDY, std::path::Path::new("<built-in paper study>"))?;
    run(scenario, a.seeds, &a.out, a.json, &a.progress, &[])
}

pub fn simulate(a: SimulateArgs) -> Result<ExitCode> {
    let scenario = Scenario::load(&a.scenario)?;
    run(scenario, a.seeds, &a.out, a.json, &a.progress, &[("the scenario", &a.scenario)])
}

/// The four output files of a study, by suffix.
const OUTPUT_SUFFIXES: [&str; 4] = [".json", "-table.csv", "-figure.csv", "-runs.csv"];

fn run(
    mut scenario: Scenario,
    seeds: Option<usize>,
    out: &Path,
    json: bool,
    progress: &ProgressArgs,
    inputs: &[Target<'_>],
) -> Result<ExitCode> {
    if let Some(n) = seeds {
        if n == 0 {
            return Err(planecal_core::Error::Data("--seeds must be at least 1".into()));
        }
        scenario.repetitions = n;
    }
    let name = scenario.name.clone();
    let paths: Vec<PathBuf> = OUTPUT_SUFFIXES.iter().map(|s| out.join(format!("{name}{s}"))).collect();
    // The directory may not exist yet (it is created after the run): check the files in it then.
    if out.is_dir() {
        let targets: Vec<Target<'_>> = paths.iter().map(|p| ("--out", p.as_path())).collect();
        Outputs::plan(inputs, &targets)?;
    } else if out.exists() {
        return Err(planecal_core::Error::Io {
            path: out.into(),
            source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "--out must be a directory"),
        });
    }
    let jobs = (scenario.setups.len() * scenario.repetitions) as u64;
    let started = Instant::now();
    let ticker = Ticker::new(jobs, Duration::from_secs_f64(progress.progress_every), "repetitions");
    let report = run_study(&scenario, &|| ticker.tick())?;
    ticker.finish();
    let elapsed = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(out).map_err(|source| planecal_core::Error::Io { path: out.into(), source })?;
    let targets: Vec<Target<'_>> = paths.iter().map(|p| ("--out", p.as_path())).collect();
    let mut outputs = Outputs::plan(inputs, &targets)?;
    let run_id = outputs.run_id().to_string();
    let mut value = serde_json::to_value(&report).expect("report serialises");
    value["run_id"] = serde_json::json!(run_id);
    let text = serde_json::to_string_pretty(&value).expect("report serialises");
    let texts = [text.clone(), cells_csv(&report.table), cells_csv(&report.figure), runs_csv(&report)];
    for (i, (p, t)) in paths.into_iter().zip(texts).enumerate() {
        outputs.add(p, if i == 0 { t } else { output::stamp_comment(&t, &run_id, false) });
    }
    outputs.write()?;
    if json {
        println!("{text}");
    } else {
        print_report(&scenario, &report, elapsed, out);
    }
    Ok(ExitCode::SUCCESS)
}

fn mm(x: f64) -> String {
    if x.is_nan() { "—".into() } else { format!("{:.3}", x * 1e3) }
}

fn status(c: &Cell) -> String {
    if c.calibrated == c.runs {
        "calibrated".into()
    } else {
        let mut parts = vec![];
        if c.calibrated > 0 {
            parts.push(format!("{} calibrated", c.calibrated));
        }
        if c.rank_deficient > 0 {
            parts.push(format!("{} rank-deficient", c.rank_deficient));
        }
        if c.diverged > 0 {
            parts.push(format!("{} diverged", c.diverged));
        }
        parts.join(", ")
    }
}

fn print_report(s: &Scenario, r: &StudyReport, elapsed: f64, out: &std::path::Path) {
    let paper = s.paper.clone().unwrap_or_default();
    let first_noise = &s.noise[0].name;
    println!("planecal study `{}`: {} repetitions per set-up, {:.1} s", s.name, s.repetitions, elapsed);
    println!(
        "verification error on plane `{}` ({} touches), mm; condition numbers with columns in SI units (m, rad)\n",
        s.verification.name, s.verification.touches
    );
    println!("Table 4 — noise type {first_noise} ({} µrad, {:?})", s.noise[0].joint_urad, s.noise[0].shape);
    println!(
        "{:<6} {:>9} {:>9} {:>9} {:>12} {:>7} {:>9}  status",
        "setup", "mean", "max", "paper", "uncalibrated", "rank", "cond"
    );
    for c in r.table.iter().filter(|c| &c.noise == first_noise) {
        let p = if paper.diverges.contains(&c.setup) {
            "diverges".to_string()
        } else {
            paper.table4_mm.get(&c.setup).map_or("".into(), |v| format!("{v:.2}"))
        };
        println!(
            "{:<6} {:>9} {:>9} {:>9} {:>12} {:>7} {:>9.1}  {}",
            c.setup,
            mm(c.mean_error),
            mm(c.max_error),
            p,
            mm(c.uncalibrated_mean),
            format!("{}/{}", c.rank, c.unknowns),
            c.condition_number,
            status(c)
        );
        if c.calibrated < c.runs && !c.rejected_mean_error.is_nan() {
            println!(
                "{:<6} (the {} non-calibrations would have given {} mm mean error)",
                "",
                c.runs - c.calibrated,
                mm(c.rejected_mean_error)
            );
        }
    }
    println!("\nAll set-ups and noise types (mean / max mm)");
    print!("{:<6}", "setup");
    for n in &s.noise {
        print!(" {:>22}", format!("noise {} ({} µrad)", n.name, n.joint_urad));
    }
    println!();
    for setup in &s.setups {
        print!("{:<6}", setup.name);
        for n in &s.noise {
            let c = r.table.iter().find(|c| c.setup == setup.name && c.noise == n.name).expect("every cell is run");
            print!(" {:>22}", format!("{} / {}", mm(c.mean_error), mm(c.max_error)));
        }
        println!();
    }
    if !r.figure.is_empty() {
        let fs = s.figure_setup.clone().unwrap_or_else(|| s.setups[0].name.clone());
        println!("\nFigures 6–8 — set-up {fs}: mean verification error (mm) against touches");
        print!("{:<8}", "touches");
        for n in &s.noise {
            print!(" {:>10}", format!("noise {}", n.name));
        }
        println!();
        let mut counts: Vec<usize> = r.figure.iter().map(|c| c.touches).collect();
        counts.sort_unstable();
        counts.dedup();
        for t in counts {
            print!("{t:<8}");
            for n in &s.noise {
                let c = r.figure.iter().find(|c| c.touches == t && c.noise == n.name);
                print!(" {:>10}", c.map_or("".into(), |c| mm(c.mean_error)));
            }
            println!();
        }
        if !paper.noise_mm.is_empty() {
            print!("{:<8}", "paper");
            for n in &s.noise {
                print!(" {:>10}", paper.noise_mm.get(&n.name).map_or("".into(), |v| format!("{v:.2}")));
            }
            println!();
        }
    }
    if let Some([lo, hi]) = paper.condition_number {
        println!("\npaper: condition number {lo:.0}–{hi:.0}; 23 of 24 parameters identifiable");
    }
    println!("\nwrote {}/{}.json, -table.csv, -figure.csv, -runs.csv", out.display(), s.name);
}

fn cells_csv(cells: &[Cell]) -> String {
    let mut s = String::from(
        "setup,noise,touches,runs,calibrated,rank_deficient,diverged,mean_error_mm,max_error_mm,rejected_mean_error_mm,uncalibrated_mean_mm,rank,unknowns,condition_number\n",
    );
    for c in cells {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            c.setup,
            c.noise,
            c.touches,
            c.runs,
            c.calibrated,
            c.rank_deficient,
            c.diverged,
            c.mean_error * 1e3,
            c.max_error * 1e3,
            c.rejected_mean_error * 1e3,
            c.uncalibrated_mean * 1e3,
            c.rank,
            c.unknowns,
            c.condition_number
        );
    }
    s
}

fn runs_csv(r: &StudyReport) -> String {
    let mut s = String::from(
        "setup,noise,repetition,touches,status,mean_error_mm,max_error_mm,uncalibrated_mean_mm,rank,unknowns,condition_number\n",
    );
    for x in &r.runs {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            x.setup,
            x.noise,
            x.repetition,
            x.touches,
            x.status,
            x.mean_error * 1e3,
            x.max_error * 1e3,
            x.uncalibrated_mean * 1e3,
            x.rank,
            x.unknowns,
            x.condition_number
        );
    }
    s
}
