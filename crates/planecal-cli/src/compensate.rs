//! `planecal compensate`: joints (and corrected Cartesian targets for controllers that use
//! their nominal model) that bring the calibrated robot's tool onto target points.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use planecal_core::compensate::compensate;
use planecal_core::ik::IkOptions;
use planecal_core::io::{load_model_file, read_target_log};
use planecal_core::{Error, Result};
use serde_json::json;

use crate::export::apply_values;
use crate::model_args::ModelArgs;
use crate::output::{self, Outputs, Target};

/// Arguments of `planecal compensate`.
#[derive(Args, Debug)]
pub struct CompensateCmd {
    /// The nominal model (the one the controller uses).
    #[command(flatten)]
    pub model: ModelArgs,
    /// The calibrated model file (from `planecal calibrate --out`).
    #[arg(long, value_name = "FILE")]
    pub calibrated: PathBuf,
    /// Targets: CSV with `# units: length=mm|m`, columns x, y, z and optionally ax, ay, az
    /// (tool axis direction).
    #[arg(long, value_name = "FILE")]
    pub targets: PathBuf,
    /// Joint values (rad or m, comma-separated) to start the nominal IK from, e.g. the home pose.
    #[arg(long, value_name = "Q", value_delimiter = ',', allow_negative_numbers = true)]
    pub home: Vec<f64>,
    /// Write the compensated joints and corrected targets here (CSV; joints in rad/m,
    /// points in mm).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: CompensateCmd) -> Result<ExitCode> {
    let mut inputs = a.model.inputs();
    inputs.extend([("--calibrated", a.calibrated.as_path()), ("--targets", a.targets.as_path())]);
    let targets: Vec<Target<'_>> = a.out.as_deref().map(|p| ("--out", p)).into_iter().collect();
    let mut outputs = Outputs::plan(&inputs, &targets)?;
    let (nominal, _) = a.model.load()?;
    let calibrated = apply_values(&nominal, &load_model_file(&a.calibrated)?, &a.calibrated)?;
    let records = read_target_log(&a.targets)?;
    for r in &records {
        r.target.validate().map_err(|(field, message)| Error::Input {
            path: a.targets.clone(),
            line: r.line,
            field: field.into(),
            message,
        })?;
    }
    let home = if a.home.is_empty() { vec![0.0; nominal.n_joints()] } else { a.home.clone() };
    if home.len() != nominal.n_joints() {
        return Err(Error::Data(format!(
            "--home has {} values, the model has {} joints",
            home.len(),
            nominal.n_joints()
        )));
    }
    let targets: Vec<_> = records.iter().map(|r| r.target).collect();
    let result = compensate(&nominal, &calibrated, &targets, &home, &IkOptions::default())?;
    let failed = result.iter().filter(|c| c.problem.is_some()).count();

    let names: Vec<&str> = nominal.joints().iter().map(|j| j.name.as_str()).collect();
    // One file, so no mixed set to tell apart: no run-id line, the CSV stays plain.
    let mut csv = format!("target,line,status,{},x_mm,y_mm,z_mm,ax,ay,az,residual_mm,problem\n", names.join(","));
    for (c, r) in result.iter().zip(&records) {
        let joints = c
            .joints
            .as_ref()
            .map_or(vec![String::new(); names.len()], |q| q.iter().map(|v| format!("{v:.12}")).collect());
        let p = c
            .corrected_point
            .map_or([String::new(), String::new(), String::new()], |p| [0, 1, 2].map(|i| format!("{:.6}", p[i] * 1e3)));
        let ax = c
            .corrected_axis
            .map_or([String::new(), String::new(), String::new()], |v| [0, 1, 2].map(|i| format!("{:.9}", v[i])));
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            c.target,
            r.line,
            if c.problem.is_none() { "ok" } else { "failed" },
            joints.join(","),
            p.join(","),
            ax.join(","),
            if c.residual.is_finite() { format!("{:.6}", c.residual * 1e3) } else { String::new() },
            c.problem.as_deref().unwrap_or("").replace(',', ";"),
        );
    }
    if let Some(out) = &a.out {
        outputs.add(out.clone(), csv);
        outputs.write()?;
    }
    if a.json {
        println!("{}", output::json(&json!({ "targets": result, "failed": failed })));
    } else {
        println!("{} targets, {} compensated, {} could not be", result.len(), result.len() - failed, failed);
        for c in result.iter().filter(|c| c.problem.is_some()) {
            println!("  {}:{}: {}", a.targets.display(), records[c.target].line, c.problem.as_deref().unwrap_or(""));
        }
        if let Some(out) = &a.out {
            println!("wrote {}", out.display());
        }
    }
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
