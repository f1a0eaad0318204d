//! `planecal observe`: what a log (or a plan of touches) can identify, before any fit.

use std::process::ExitCode;

use clap::Args;
use planecal_core::measure::{DataSet, Estimate, Layout, Problem};
use planecal_core::observe::{ObservabilityReport, ObserveOptions, Scaling, analyze};
use planecal_core::plan::PlanOptions;
use planecal_core::plan::predict_fixes;
use planecal_core::report::ObservationReport;
use planecal_core::{Model, Result};

use crate::model_args::{DataArgs, ModelArgs};
use crate::output::{self, Outputs};
use crate::report_html::ReportHtmlArgs;

/// Options of the observability analysis shared by `observe` and `calibrate`.
#[derive(Args, Debug, Clone)]
#[group(skip)]
pub struct ObserveArgs {
    /// Column scaling of the SVD.
    #[arg(long, value_parser = crate::flags::named::<Scaling>(), default_value = "si", help_heading = "Analysis")]
    pub scaling: Scaling,
    /// Relative rank tolerance (σ_k counts when σ_k > tol·σ₁).
    #[arg(long, default_value_t = planecal_core::observe::DEFAULT_RANK_TOLERANCE, value_parser = crate::flags::fraction, allow_negative_numbers = true, help_heading = "Analysis")]
    pub rank_tolerance: f64,
    /// Unknowns to keep first when choosing the identifiable set (repeatable, exact names).
    #[arg(long, value_name = "NAME", help_heading = "Analysis")]
    pub prefer: Vec<String>,
}

impl ObserveArgs {
    pub fn options(&self) -> ObserveOptions {
        ObserveOptions { scaling: self.scaling, rank_tolerance: self.rank_tolerance, prefer: self.prefer.clone() }
    }
}

/// When the data lose the scale, the predicted effect of each fix the report offers, with the
/// plan's default noise model and task region (the study's 50 µrad, the workspace): a user
/// deciding between a gauge block and a known length wants the numbers, not only the words.
pub fn price_length_fixes(model: &Model, data: &DataSet, report: &mut ObservabilityReport) -> Result<()> {
    if !report.length_reference.scale_lost {
        return Ok(());
    }
    predict_fixes(model, data, &model.free_indices(), report, &PlanOptions::default())
}

/// Arguments of `planecal observe`.
#[derive(Args, Debug)]
pub struct ObserveCmd {
    #[command(flatten)]
    pub model: ModelArgs,
    #[command(flatten)]
    pub data: DataArgs,
    #[command(flatten)]
    pub analysis: ObserveArgs,
    #[command(flatten)]
    pub diagnosis: crate::checks::DiagnosisArgs,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub html: ReportHtmlArgs,
}

pub fn run(a: ObserveCmd) -> Result<ExitCode> {
    let inputs = [a.model.inputs(), a.data.inputs()].concat();
    let mut outputs = Outputs::plan(&inputs, &a.html.target().into_iter().collect::<Vec<_>>())?;
    let (model, _) = a.model.load()?;
    let (loaded, conventions) = a.data.load_with_conventions(&model)?;
    let before = crate::checks::BeforeFit::run(&model, &loaded, conventions, &a.diagnosis)?;
    let layout = Layout::new(&loaded.data, model.free_indices());
    let problem = Problem::new(&model, &loaded.data, &layout)?;
    let est = Estimate::initial(&model, &loaded.data);
    let mut analysis = analyze(&problem, &est, &a.analysis.options())?;
    price_length_fixes(&model, &loaded.data, &mut analysis)?;
    let full = ObservationReport::new(&model, &loaded, analysis, before.json(&loaded), a.html.inputs(&inputs)?);
    if let Some(path) = &a.html.report_html {
        outputs.add(path.clone(), full.to_html());
        outputs.write()?;
    }
    let report = &full.report;
    if a.json {
        println!("{}", output::json(&serde_json::to_value(&full).expect("report types serialise")));
    } else {
        println!("{}", output::model_line(&model));
        print!("{}", output::data_lines(&loaded));
        println!("\nobservability at the model's current values:");
        for l in report.summary().lines() {
            println!("  {l}");
        }
        before.print(&model, &loaded);
        println!("\nverdict: {}", full.verdict.headline);
    }
    Ok(ExitCode::SUCCESS)
}
