//! `planecal observe`: what a log (or a plan of touches) can identify, before any fit.

use std::process::ExitCode;

use clap::Args;
use planecal_core::measure::{Estimate, Layout, Problem};
use planecal_core::observe::{analyze, LossKind, ObserveOptions, Scaling};
use planecal_core::Result;
use serde_json::json;

use crate::model_args::{DataArgs, ModelArgs};
use crate::output;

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
}

pub fn run(a: ObserveCmd) -> Result<ExitCode> {
    let (model, _) = a.model.load()?;
    let (loaded, conventions) = a.data.load_with_conventions(&model)?;
    let before = crate::checks::BeforeFit::run(&model, &loaded, conventions, &a.diagnosis)?;
    let layout = Layout::new(&loaded.data, model.free_indices());
    let problem = Problem::new(&model, &loaded.data, &layout)?;
    let est = Estimate::initial(&model, &loaded.data);
    let report = analyze(&problem, &est, &a.analysis.options())?;
    if a.json {
        let v = json!({
            "model": model.name(),
            "free": model.free_indices().iter().map(|&i| model.parameters()[i].name.clone()).collect::<Vec<_>>(),
            "touches": loaded.data.n_touches(),
            "points": loaded.data.n_points(),
            "planes": loaded.data.planes(),
            "notes": loaded.notes,
            "report": report,
            "checks_before_fit": before.json(&loaded),
        });
        println!("{}", output::json(&v));
    } else {
        println!("{}", output::model_line(&model));
        print!("{}", output::data_lines(&loaded));
        println!("\nobservability at the model's current values:");
        for l in report.summary().lines() {
            println!("  {l}");
        }
        before.print(&model, &loaded);
        if report.has_unobservable() {
            let kinds: Vec<String> = report.lost.iter().filter(|l| l.kind.is_incomplete()).map(|l| format!("{} ({})", l.parameter, kind_name(l.kind))).collect();
            println!("\nverdict: the calibration would be incomplete with these data: {} (see `not identifiable`).", kinds.join(", "));
        } else if report.full_rank() {
            println!("\nverdict: every free unknown is identifiable from these data.");
        } else {
            println!("\nverdict: the identifiable set is complete up to redundancies/gauge (held fixed without loss).");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Short name of a kind of loss, as in the JSON.
fn kind_name(kind: LossKind) -> &'static str {
    match kind {
        LossKind::Redundant => "redundant",
        LossKind::Gauge => "gauge",
        LossKind::Scale => "scale",
        LossKind::MissingReference => "missing reference",
        LossKind::Unobservable => "unobservable",
    }
}
