//! `planecal calibrate`: fit the free parameters (and estimated planes) to recorded logs, print
//! the report, write the calibrated model atomically.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use clap::builder::PossibleValuesParser;
use planecal_core::identify::{Calibration, FitOptions, Loss, Status, calibrate};
use planecal_core::io::{
    LoadedData, ModelFormat, export_urdf, model_to_json_string_with_run_id, model_to_toml_string, planes_to_toml_string,
};
use planecal_core::report::{CalibrationReport, Shipping};
use planecal_core::select::{
    Folds, Selection, candidates_from_patterns, default_candidates, holdout_words, pose_ids, select_model,
};
use planecal_core::{Error, Model, Result};
use serde_json::json;

use crate::checks::{self, BeforeFit, DiagnosisArgs};
use crate::flags;
use crate::model_args::{DataArgs, ModelArgs, UrdfSource};
use crate::observe::ObserveArgs;
use crate::output::{self, Outputs, Target};
use crate::report_html::ReportHtmlArgs;

/// Arguments of `planecal calibrate`.
#[derive(Args, Debug)]
pub struct CalibrateCmd {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub analysis: ObserveArgs,
    #[command(flatten)]
    pub diagnosis: DiagnosisArgs,
    /// Write the calibrated model file here (.toml or .json; SI units).
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub out: Option<PathBuf>,
    /// Also write a calibrated URDF (only for --urdf models).
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub urdf_out: Option<PathBuf>,
    /// Also write the planes after the fit as a planes file (all known, in m).
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub planes_out: Option<PathBuf>,
    /// Also write the full report as JSON.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub report_out: Option<PathBuf>,
    #[command(flatten)]
    pub html: ReportHtmlArgs,
    /// Write the outputs even when the result is not a complete calibration (rank-deficient or
    /// at the iteration cap; never for a diverged fit).
    #[arg(long, help_heading = "Output")]
    pub accept_incomplete: bool,
    /// Print JSON instead of text.
    #[arg(long, help_heading = "Output")]
    pub json: bool,
    /// Loss function (robust losses reweight; outliers are listed).
    #[arg(long, value_parser = flags::loss(), default_value = "squared", help_heading = "Fit")]
    pub loss: Loss,
    /// Drop touches whose standardized residual exceeds this (robust losses only), then refit.
    #[arg(long, value_name = "K", value_parser = flags::positive, allow_negative_numbers = true, help_heading = "Fit")]
    pub drop_beyond: Option<f64>,
    /// A fit that moves a length further than this from its start has run away, in mm
    /// (default 250).
    #[arg(long, value_name = "MM", value_parser = flags::positive, allow_negative_numbers = true, help_heading = "Fit")]
    pub max_length_change: Option<f64>,
    /// A fit that moves an angle further than this from its start has run away, in deg
    /// (default 0.7 rad ≈ 40.1).
    #[arg(long, value_name = "DEG", value_parser = flags::positive, allow_negative_numbers = true, help_heading = "Fit")]
    pub max_angle_change: Option<f64>,
    /// Levenberg–Marquardt iteration cap.
    #[arg(long, default_value_t = 100, value_parser = flags::at_least_one, allow_negative_numbers = true, help_heading = "Fit")]
    pub max_iterations: usize,
    /// Choose the parameter set by held-out validation among candidates from small to large
    /// (joint offsets → + tool point → + link lengths → the free set, or --candidate lists).
    #[arg(long, help_heading = "Model selection")]
    pub select: bool,
    /// A candidate parameter set, as comma-separated names or patterns; repeat, from small to
    /// large. Implies --select.
    #[arg(long = "candidate", value_name = "PATTERNS", help_heading = "Model selection")]
    pub candidates: Vec<String>,
    /// How measurements are held out for the choice: k-fold over poses (a `pose` column of the
    /// touch log keeps a pose's touches together) or leave-one-plane-out. The guard also asks
    /// the other scheme wherever it applies.
    #[arg(long, value_parser = PossibleValuesParser::new(Folds::NAMES), default_value = "kfold", help_heading = "Model selection")]
    pub holdout: String,
    /// Folds of --holdout kfold.
    #[arg(long, default_value_t = 10, help_heading = "Model selection")]
    pub folds: usize,
    /// Write the chosen model even when the guard says it is not better than the nominal one.
    #[arg(long, help_heading = "Model selection")]
    pub force: bool,
}

/// What usually makes a fit run away, said after "the fit diverged".
const DIVERGED_HINT: &str = "; check the units of the logs (the `# units:` line: deg or rad, mm or m), the joint order and conventions, and the start (--set, e.g. the base pose in the planes' frame); the run-away guards are --max-length-change and --max-angle-change";

/// Exit code when the model-selection guard fires: nothing beats the nominal model.
pub const GUARD_EXIT: u8 = 3;

pub fn run(a: CalibrateCmd) -> Result<ExitCode> {
    let inputs = [a.model.inputs(), a.data.inputs()].concat();
    let targets: Vec<Target<'_>> = [
        ("--out", &a.out),
        ("--urdf-out", &a.urdf_out),
        ("--planes-out", &a.planes_out),
        ("--report-out", &a.report_out),
    ]
    .into_iter()
    .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
    .chain(a.html.target())
    .collect();
    let mut outputs = Outputs::plan(&inputs, &targets)?;
    let (model, urdf) = a.model.load()?;
    if a.urdf_out.is_some() && urdf.is_none() {
        return Err(Error::Data("--urdf-out needs a model loaded with --urdf (the URDF to rewrite)".into()));
    }
    if let Some(out) = &a.out {
        ModelFormat::from_path(out)?;
    }
    let options = fit_options(&a)?;
    let (loaded, conventions) = a.data.load_with_conventions(&model)?;
    let before = BeforeFit::run(&model, &loaded, conventions, &a.diagnosis)?;
    let selection =
        if a.select || !a.candidates.is_empty() { Some(select(&a, &model, &loaded, &options)?) } else { None };
    let mut cal = match &selection {
        Some(sel) => {
            sel.calibration.clone().ok_or_else(|| Error::Numerical("the model selection returned no fit".into()))?
        }
        None => calibrate(&model, &loaded.data, &options)?,
    };
    crate::observe::price_length_fixes(&model, &loaded.data, &mut cal.observability)?;
    let after = planecal_core::sanity::check_fit(&model, &loaded.data, &cal, &options)?;
    let guard = selection.as_ref().and_then(|s| s.guard.clone());

    let writable = match cal.termination.status() {
        Status::Converged => guard.is_none() || a.force,
        Status::RankDeficient | Status::IterationCap => a.accept_incomplete,
        Status::Diverged => false,
    };
    let run_id = outputs.run_id().to_string();
    add_model_outputs(&a, &mut outputs, &model, urdf.as_ref(), &loaded, &cal)?;
    let shipping = Shipping { written: Some(writable), forced: a.force && guard.is_some() };
    let full = CalibrationReport::new(
        &model,
        &loaded,
        &cal,
        selection.as_ref(),
        &run_id,
        before.json(&loaded),
        checks::after_fit_json(&loaded, &after),
        a.html.inputs(&inputs)?,
        shipping,
    )?;
    let report = serde_json::to_value(&full).expect("report types serialise");
    if let Some(out) = &a.report_out {
        outputs.add(out.clone(), output::json(&report) + "\n");
    }
    let model_outputs = !outputs.is_empty();
    // The HTML is the one output also written for a refused fit: it says why.
    let html = a.html.report_html.as_ref().map(|p| (p.clone(), full.to_html()));
    let html_alone = html.as_ref().filter(|_| !writable).map(|(p, _)| p.display().to_string());
    if let Some((path, text)) = html {
        if writable {
            outputs.add(path, text);
        } else {
            let mut alone = Outputs::plan(&inputs, &[("--report-html", &path)])?;
            alone.add(path, text);
            alone.write()?;
        }
    }
    let written = writable && !outputs.is_empty();
    if written {
        outputs.write()?;
    }
    let nothing_written = match &html_alone {
        Some(p) => format!("; only the HTML report was written ({p})"),
        None if model_outputs => "; no output file written".into(),
        None => String::new(),
    };

    if a.json {
        let mut v = report;
        v["written"] = json!(if written { outputs.paths() } else { html_alone.iter().cloned().collect() });
        println!("{}", output::json(&v));
    } else {
        print_report(&model, &loaded, &cal);
        before.print(&model, &loaded);
        checks::print_after_fit(&loaded, &after);
        if let Some(sel) = &selection {
            print_selection(sel);
        }
        if written {
            println!("\nwrote {}", outputs.paths().join(", "));
        }
    }
    if let (Some(g), false) = (&guard, writable) {
        eprintln!(
            "planecal: the calibrated model is not shipped: {g}{nothing_written}; pass --force to write it anyway"
        );
        return Ok(ExitCode::from(GUARD_EXIT));
    }
    if let Some(why) = cal.termination.refusal().filter(|_| !writable) {
        let hint = match cal.termination.status() {
            Status::Diverged => DIVERGED_HINT,
            Status::IterationCap => "; raise --max-iterations or pass --accept-incomplete",
            _ => "; fix those parameters (--fix) or pass --accept-incomplete",
        };
        eprintln!("planecal: not a calibration: {why}{nothing_written}{hint}");
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

/// The fit options of the flags (mm and deg converted to SI), checked by the core.
fn fit_options(a: &CalibrateCmd) -> Result<FitOptions> {
    let mut options =
        FitOptions { observe: a.analysis.options(), loss: a.loss, drop_beyond: a.drop_beyond, ..FitOptions::default() };
    options.lm.max_iterations = a.max_iterations;
    if let Some(v) = a.max_length_change {
        options.lm.max_length_change = v * 1e-3;
    }
    if let Some(v) = a.max_angle_change {
        options.lm.max_angle_change = v.to_radians();
    }
    options.validate().map_err(flags::in_flag_terms)?;
    Ok(options)
}

/// Prepares the calibrated model, URDF and planes files the flags ask for (written later, all
/// or none, when the result is writable).
fn add_model_outputs(
    a: &CalibrateCmd,
    outputs: &mut Outputs,
    model: &Model,
    urdf: Option<&UrdfSource>,
    loaded: &LoadedData,
    cal: &Calibration,
) -> Result<()> {
    let run_id = outputs.run_id().to_string();
    let calibrated = cal.calibrated_model();
    if let Some(out) = &a.out {
        let text = match ModelFormat::from_path(out)? {
            ModelFormat::Toml => output::stamp_comment(&model_to_toml_string(calibrated)?, &run_id, false),
            ModelFormat::Json => model_to_json_string_with_run_id(calibrated, &run_id)?,
        };
        outputs.add(out.clone(), text);
    }
    if let (Some(out), Some(src)) = (&a.urdf_out, urdf) {
        outputs.add(out.clone(), output::stamp_comment(&urdf_text(calibrated, src)?, &run_id, true));
    }
    if let Some(out) = &a.planes_out {
        let comment = format!(
            "planes after `planecal calibrate` of model `{}` ({} touches)",
            model.name(),
            loaded.data.n_touches()
        );
        outputs.add(out.clone(), output::stamp_comment(&planes_to_toml_string(&cal.planes, &comment), &run_id, false));
    }
    Ok(())
}

/// Runs the model selection: the user's candidate lists or the default ladder.
fn select(a: &CalibrateCmd, model: &Model, loaded: &LoadedData, options: &FitOptions) -> Result<Selection> {
    let candidates = if a.candidates.is_empty() {
        default_candidates(model)
    } else {
        let lists: Vec<Vec<&str>> = a
            .candidates
            .iter()
            .map(|list| list.split(',').map(str::trim).filter(|p| !p.is_empty()).collect())
            .collect();
        candidates_from_patterns(model, &lists)?
    };
    let folds = Folds::from_name(&a.holdout, a.folds, 0)?;
    // A `pose` label is local to its log: equal labels in two logs are two poses.
    let labelled = loaded.touch_origins.iter().any(|o| o.pose.is_some());
    let poses = labelled.then(|| pose_ids(loaded.touch_origins.iter().map(|o| o.pose.clone().map(|p| (o.file, p)))));
    select_model(model, &loaded.data, &candidates, folds, poses.as_deref(), options, None)
}

fn print_selection(sel: &Selection) {
    println!("\nmodel selection ({}):", holdout_words(sel.folds));
    for line in &sel.explanation {
        println!("  {line}");
    }
    println!("  held-out RMS per plane (and of the point error norms), mm (in-sample beside it):");
    for s in &sel.scores {
        let planes: Vec<String> = s
            .planes
            .iter()
            .map(|p| format!("{} {} ({})", p.plane, output::mm(p.held_out_rms), output::mm(p.in_sample_rms)))
            .collect();
        let points = s.point_held_out_rms.map_or(String::new(), |r| format!("  points {}", output::mm(r)));
        println!("    {:<16} {}{points}", s.candidate.name, planes.join("  "));
    }
    if let Some(p) = &sel.predicted {
        println!(
            "  predicted accuracy over {} workspace configurations: {} mm RMS (max {}) against a correction of {} mm RMS from nominal",
            p.points,
            output::mm(p.rms_std),
            output::mm(p.max_std),
            output::mm(p.rms_correction)
        );
    }
}

/// The calibrated URDF text (the original file with new joint origins and the tool joint).
pub fn urdf_text(model: &Model, src: &UrdfSource) -> Result<String> {
    let text = std::fs::read_to_string(&src.path).map_err(|source| Error::Io { path: src.path.clone(), source })?;
    export_urdf(model, &text, &src.path, &src.base, &src.tip)
}

fn print_report(model: &Model, loaded: &LoadedData, cal: &Calibration) {
    println!("{}", output::model_line(model));
    print!("{}", output::data_lines(loaded));
    println!("\nobservability at the start:");
    for l in cal.observability.summary().lines() {
        println!("  {l}");
    }
    println!("\nfit: {}; {} iterations", cal.termination, cal.iterations);
    println!("\nresiduals (touches: signed distance to the plane; points: error norm), mm:");
    print!("{}", output::residual_table(Some(&cal.residuals_before), &cal.residuals_after, "after"));

    let calibrated = cal.calibrated_model();
    let std: std::collections::HashMap<&str, f64> = cal
        .uncertainty
        .as_ref()
        .map(|u| u.names.iter().map(String::as_str).zip(u.std_dev.iter().copied()).collect())
        .unwrap_or_default();
    println!("\nestimated parameters (calibrated value, change from the start, 1σ):");
    for name in &cal.estimated {
        let Ok(i) = model.param_index(name) else { continue };
        let (p0, p1) = (&model.parameters()[i], &calibrated.parameters()[i]);
        let sd = std
            .get(name.as_str())
            .map_or(String::new(), |s| format!("  ± {}", output::value(p0.kind, *s).trim_start_matches('+')));
        println!(
            "  {:<24} {:>18}  {:>18}{sd}",
            name,
            output::value(p0.kind, p1.value),
            output::delta(p0.kind, p1.value - p0.value)
        );
    }
    if let Some(u) = &cal.uncertainty {
        println!("  noise estimate σ̂ = {} mm", output::mm(u.sigma));
        for (a, b, r) in u.correlated.iter().take(5) {
            println!("  strongly correlated: {a} ~ {b} ({r:+.3})");
        }
    }
    if !cal.fixed.is_empty() {
        println!("\nheld fixed (not identifiable from these data):");
        for (n, why) in &cal.fixed {
            println!("  {n}: {why}");
        }
    }
    let est: Vec<_> = cal.planes.iter().filter(|p| p.estimated).collect();
    if !est.is_empty() {
        println!("\nestimated planes (n·x + d = 0):");
        for p in est {
            let n = p.plane.normal();
            println!(
                "  {:<16} n = ({:+.6}, {:+.6}, {:+.6})  d = {} mm",
                p.name,
                n.x,
                n.y,
                n.z,
                output::mm(p.plane.offset())
            );
        }
    }
    if !cal.outliers.is_empty() {
        println!("\noutliers (standardized residual above the threshold):");
        for o in &cal.outliers {
            println!(
                "  {}: {} mm, weight {:.3}{}",
                loaded.touch_source(o.touch),
                output::mm(o.residual),
                o.weight,
                if o.dropped { ", dropped" } else { "" }
            );
        }
    }
}
