//! `planecal study` and `planecal simulate`: run scenarios, print the table and figure data
//! with the paper's values beside ours, write JSON and CSV.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use planecal_core::io::write_atomic;
use planecal_core::simulate::{run_study, Cell, Scenario, StudyReport, PAPER_STUDY};
use planecal_core::Result;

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
}

pub fn study(a: StudyArgs) -> Result<ExitCode> {
    if a.name != "paper" {
        return Err(planecal_core::Error::Data(format!("unknown study `{}` (known: paper)", a.name)));
    }
    let scenario = Scenario::from_toml(PAPER_STUDY, std::path::Path::new("<built-in paper study>"))?;
    run(scenario, a.seeds, &a.out, a.json)
}

pub fn simulate(a: SimulateArgs) -> Result<ExitCode> {
    let scenario = Scenario::load(&a.scenario)?;
    run(scenario, a.seeds, &a.out, a.json)
}

fn run(mut scenario: Scenario, seeds: Option<usize>, out: &std::path::Path, json: bool) -> Result<ExitCode> {
    if let Some(n) = seeds {
        if n == 0 {
            return Err(planecal_core::Error::Data("--seeds must be at least 1".into()));
        }
        scenario.repetitions = n;
    }
    let jobs = (scenario.setups.len() * scenario.repetitions) as u64;
    let bar = if std::io::stderr().is_terminal() { ProgressBar::new(jobs) } else { ProgressBar::hidden() };
    bar.set_style(ProgressStyle::with_template("{bar:40} {pos}/{len} repetitions, {elapsed}").expect("static template"));
    let started = std::time::Instant::now();
    let report = run_study(&scenario, &|| bar.inc(1))?;
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(out).map_err(|source| planecal_core::Error::Io { path: out.into(), source })?;
    let name = &scenario.name;
    let text = serde_json::to_string_pretty(&report).expect("report serialises");
    write_atomic(out.join(format!("{name}.json")), &text)?;
    write_atomic(out.join(format!("{name}-table.csv")), cells_csv(&report.table))?;
    write_atomic(out.join(format!("{name}-figure.csv")), cells_csv(&report.figure))?;
    write_atomic(out.join(format!("{name}-runs.csv")), runs_csv(&report))?;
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
    println!("verification error on plane `{}` ({} touches), mm; condition numbers with columns in SI units (m, rad)\n", s.verification.name, s.verification.touches);
    println!("Table 4 — noise type {first_noise} ({} µrad, {:?})", s.noise[0].joint_urad, s.noise[0].shape);
    println!("{:<6} {:>9} {:>9} {:>9} {:>12} {:>7} {:>9}  status", "setup", "mean", "max", "paper", "uncalibrated", "rank", "cond");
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
            println!("{:<6} (the {} non-calibrations would have given {} mm mean error)", "", c.runs - c.calibrated, mm(c.rejected_mean_error));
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
    let mut s = String::from("setup,noise,touches,runs,calibrated,rank_deficient,diverged,mean_error_mm,max_error_mm,rejected_mean_error_mm,uncalibrated_mean_mm,rank,unknowns,condition_number\n");
    for c in cells {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            c.setup, c.noise, c.touches, c.runs, c.calibrated, c.rank_deficient, c.diverged,
            c.mean_error * 1e3, c.max_error * 1e3, c.rejected_mean_error * 1e3, c.uncalibrated_mean * 1e3, c.rank, c.unknowns, c.condition_number
        );
    }
    s
}

fn runs_csv(r: &StudyReport) -> String {
    let mut s = String::from("setup,noise,repetition,touches,status,mean_error_mm,max_error_mm,uncalibrated_mean_mm,rank,unknowns,condition_number\n");
    for x in &r.runs {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{}\n",
            x.setup, x.noise, x.repetition, x.touches, x.status, x.mean_error * 1e3, x.max_error * 1e3, x.uncalibrated_mean * 1e3, x.rank, x.unknowns, x.condition_number
        );
    }
    s
}
