//! The reports of a run, one source for every front: `--json`, `--report-out` and the HTML
//! file render the same structs. [`CalibrationReport`] (calibrate, with or without the model
//! selection), [`ObservationReport`] (observe) and [`VerificationReport`] (verify) hold the
//! numbers; [`html`] lays them out as one self-contained page; `svg` draws its plots.
//!
//! The per-touch residuals and the workspace samples feed the plots only: they are left out of
//! the JSON, whose keys stay those of earlier releases.

pub mod digest;
pub mod html;
mod svg;
mod verify;

use std::path::Path;

use serde::Serialize;
use serde_json::Value;

pub use verify::{BaseFit, PointStats, VerificationReport, VerifiedPoint, VerifiedTouch};

use crate::identify::{Calibration, Termination};
use crate::io::{LoadedData, RowOrigin};
use crate::measure::{DataSet, PlaneEntry};
use crate::named::Named;
use crate::observe::ObservabilityReport;
use crate::select::{Selection, workspace_samples};
use crate::{Error, Model, ParamKind, Result};

/// Configurations sampled over the joint limits for the predicted-accuracy plot.
pub const WORKSPACE_SAMPLES: usize = 400;
/// Seed of those samples: the same configurations in every report of a model.
const WORKSPACE_SEED: u64 = 0x2E_5EED;

/// One input file: what the run read, with a digest a reader can check (`sha256sum FILE`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct InputFile {
    /// The command-line option that named it (`--touches`, `--model`, …).
    pub role: String,
    /// The path as given.
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256, lowercase hex.
    pub sha256: String,
}

impl InputFile {
    /// Reads `path` and digests it.
    pub fn read(role: &str, path: &Path) -> Result<InputFile> {
        let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        Ok(InputFile {
            role: role.into(),
            path: path.display().to_string(),
            bytes: bytes.len() as u64,
            sha256: digest::sha256_hex(&bytes),
        })
    }
}

/// What the run was given, for the report's "Inputs" section.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Inputs {
    /// The files read, in the order given.
    pub files: Vec<InputFile>,
    /// The command line, as typed (for the record).
    pub command: String,
    /// planecal's version.
    pub version: String,
}

impl Inputs {
    /// Digests `files` (`(option, path)` pairs) and records the command line.
    pub fn read(files: &[(&str, &Path)], command: String) -> Result<Inputs> {
        let files = files.iter().map(|(role, path)| InputFile::read(role, path)).collect::<Result<_>>()?;
        Ok(Inputs { files, command, version: env!("CARGO_PKG_VERSION").into() })
    }
}

/// The verdict at the top of a report, in plain words.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// Whether the result can be used as it is (a calibration to ship, complete observability,
    /// a verification without failure).
    pub accepted: bool,
    /// One line: what happened.
    pub headline: String,
    /// Why, with the numbers or the finding; empty when nothing needs saying.
    pub reason: String,
}

/// A free parameter before and after the fit (SI).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ParameterChange {
    /// Parameter name.
    pub name: String,
    /// Length or angle.
    pub kind: ParamKind,
    /// Value at the start.
    pub nominal: f64,
    /// Value after the fit.
    pub calibrated: f64,
    /// `calibrated − nominal`.
    pub change: f64,
}

/// A down-weighted or dropped touch with its `file:line`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct OutlierSource {
    /// Touch index in the data set.
    pub touch: usize,
    /// `file:line` of the touch.
    pub source: String,
    /// Residual (m).
    pub residual: f64,
    /// Final IRLS weight.
    pub weight: f64,
    /// Dropped before the final fit.
    pub dropped: bool,
}

/// Signed distance of one touch to its plane before and after the fit (m).
#[derive(Clone, Debug, PartialEq)]
pub struct TouchResidual {
    /// Plane index in the data set.
    pub plane: usize,
    /// With the start model and planes.
    pub before: f64,
    /// With the calibrated model and planes.
    pub after: f64,
}

/// Predicted tool-point standard deviation (√trace of its covariance) at configurations
/// sampled over the joint limits, beside the tool point's distance from the base axis.
#[derive(Clone, Debug, PartialEq)]
pub struct WorkspaceAccuracy {
    /// `(horizontal reach (m), predicted 1σ (m))` per sampled configuration.
    pub samples: Vec<(f64, f64)>,
}

/// Everything `planecal calibrate` reports (also with `--select`). Serialises to the `--json`
/// document of the CLI; the HTML renders the same fields.
#[derive(Clone, Debug, Serialize)]
pub struct CalibrationReport {
    /// Model name.
    pub model: String,
    /// Units of every number in the document.
    pub units: &'static str,
    /// Touch count.
    pub touches: usize,
    /// Point-measurement count.
    pub points: usize,
    /// The log reader's remarks.
    pub notes: Vec<String>,
    /// Whether this is a calibration to use.
    pub is_calibration: bool,
    /// Free parameters before and after.
    pub parameters: Vec<ParameterChange>,
    /// Outliers with their `file:line`.
    pub outlier_sources: Vec<OutlierSource>,
    /// The fit itself.
    pub calibration: Calibration,
    /// Identifier stamped into every output of the run.
    pub run_id: String,
    /// The model selection, when it ran.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub selection: Option<Selection>,
    /// Checks before the fit (conventions, diagnosis, data checks), as the CLI words them.
    pub checks_before_fit: Value,
    /// Checks after the fit (large residuals, near-degenerate directions).
    pub checks_after_fit: Value,
    /// The verdict at the top of the HTML.
    #[serde(skip)]
    pub verdict: Verdict,
    /// Files read, with digests.
    #[serde(skip)]
    pub inputs: Inputs,
    /// The planes as given (names, known or estimated).
    #[serde(skip)]
    pub planes: Vec<PlaneEntry>,
    /// Per-touch residuals, for the plots.
    #[serde(skip)]
    pub touch_residuals: Vec<TouchResidual>,
    /// `file:line` of each touch, for the outlier table.
    #[serde(skip)]
    pub touch_sources: Vec<String>,
    /// Point error norms before and after (m).
    #[serde(skip)]
    pub point_residuals: Vec<(f64, f64)>,
    /// Predicted accuracy over the workspace (absent without an uncertainty).
    #[serde(skip)]
    pub workspace: Option<WorkspaceAccuracy>,
}

/// Whether the run's model files were written and why not; decided by the front.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shipping {
    /// The model files were written (or would be, when any was asked for); `None` outside a
    /// command run (the Python layer writes no model file by itself).
    pub written: Option<bool>,
    /// `--force` overrode the guard.
    pub forced: bool,
}

impl CalibrationReport {
    /// Assembles the report of a finished fit. `model` is the model at the start, `cal` the
    /// fit (the chosen one under `selection`); the checks come as the front words them.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &Model,
        loaded: &LoadedData,
        cal: &Calibration,
        selection: Option<&Selection>,
        run_id: &str,
        checks_before_fit: Value,
        checks_after_fit: Value,
        inputs: Inputs,
        shipping: Shipping,
    ) -> Result<CalibrationReport> {
        let calibrated = cal.calibrated_model();
        let parameters = model
            .parameters()
            .iter()
            .zip(calibrated.parameters())
            .filter(|(a, _)| a.free)
            .map(|(a, b)| ParameterChange {
                name: a.name.clone(),
                kind: a.kind,
                nominal: a.value,
                calibrated: b.value,
                change: b.value - a.value,
            })
            .collect();
        let outlier_sources = cal
            .outliers
            .iter()
            .map(|o| OutlierSource {
                touch: o.touch,
                source: loaded.touch_source(o.touch),
                residual: o.residual,
                weight: o.weight,
                dropped: o.dropped,
            })
            .collect();
        let data = &loaded.data;
        let touch_residuals = (0..data.n_touches())
            .map(|i| {
                let (s, q) = data.touch(i);
                Ok(TouchResidual {
                    plane: s,
                    before: data.planes()[s]
                        .plane
                        .signed_distance(&crate::kinematics::tool_pose(model, model.values(), q)?.translation),
                    after: cal.planes[s].plane.signed_distance(
                        &crate::kinematics::tool_pose(calibrated, calibrated.values(), q)?.translation,
                    ),
                })
            })
            .collect::<Result<_>>()?;
        let point_residuals = (0..data.n_points())
            .map(|j| {
                let (q, t) = data.point(j);
                Ok((
                    (crate::kinematics::tool_pose(model, model.values(), q)?.translation - t).norm(),
                    (crate::kinematics::tool_pose(calibrated, calibrated.values(), q)?.translation - t).norm(),
                ))
            })
            .collect::<Result<_>>()?;
        Ok(CalibrationReport {
            model: model.name().to_string(),
            units: "SI (m, rad)",
            touches: data.n_touches(),
            points: data.n_points(),
            notes: loaded.notes.clone(),
            is_calibration: cal.is_calibration(),
            parameters,
            outlier_sources,
            calibration: cal.clone(),
            run_id: run_id.into(),
            selection: selection.cloned(),
            checks_before_fit,
            checks_after_fit,
            verdict: calibration_verdict(cal, selection.and_then(|s| s.guard.as_deref()), shipping),
            inputs,
            planes: data.planes().to_vec(),
            touch_residuals,
            touch_sources: (0..data.n_touches()).map(|i| loaded.touch_source(i)).collect(),
            point_residuals,
            workspace: workspace_accuracy(cal)?,
        })
    }

    /// The report of `cal`, fitted to `data` from `model`, without a command line's files and
    /// checks: what the Python layer renders (`Calibration.to_html`, `_repr_html_`).
    pub fn of_fit(model: &Model, data: &DataSet, cal: &Calibration) -> Result<CalibrationReport> {
        Self::new(
            model,
            &unfiled(data),
            cal,
            None,
            "",
            Value::Null,
            Value::Null,
            Inputs::default(),
            Shipping { written: None, forced: false },
        )
    }

    /// The report of a model selection (its chosen fit, the scores and the guard), as
    /// [`CalibrationReport::of_fit`]. Fails for a selection without a chosen fit.
    pub fn of_selection(model: &Model, data: &DataSet, selection: &Selection) -> Result<CalibrationReport> {
        let cal = selection
            .calibration
            .as_ref()
            .ok_or_else(|| Error::Data("the selection holds no chosen fit to report".into()))?;
        Self::new(
            model,
            &unfiled(data),
            cal,
            Some(selection),
            "",
            Value::Null,
            Value::Null,
            Inputs::default(),
            Shipping { written: None, forced: false },
        )
    }

    /// The page: one self-contained HTML file.
    pub fn to_html(&self) -> String {
        html::calibration(self)
    }
}

/// `data` as read from no file: rows are named `row:N` (1-based, touches and points apart).
fn unfiled(data: &DataSet) -> LoadedData {
    let origins = |n: usize| (0..n).map(|i| RowOrigin { file: 0, line: i + 1, pose: None }).collect();
    LoadedData {
        data: data.clone(),
        notes: vec![],
        files: vec!["row".into()],
        touch_origins: origins(data.n_touches()),
        point_origins: origins(data.n_points()),
    }
}

/// The predicted tool-point 1σ at [`WORKSPACE_SAMPLES`] configurations within the joint limits
/// ([`Calibration::predicted_point_covariance`]); `None` when the fit has no uncertainty.
pub(crate) fn workspace_accuracy(cal: &Calibration) -> Result<Option<WorkspaceAccuracy>> {
    if cal.uncertainty.is_none() {
        return Ok(None);
    }
    let model = cal.calibrated_model();
    let samples = workspace_samples(model, WORKSPACE_SAMPLES, WORKSPACE_SEED)
        .iter()
        .map(|q| {
            let p = crate::kinematics::tool_pose(model, model.values(), q)?.translation;
            Ok((p.x.hypot(p.y), cal.predicted_point_covariance(q)?.trace().max(0.0).sqrt()))
        })
        .collect::<Result<_>>()?;
    Ok(Some(WorkspaceAccuracy { samples }))
}

/// The verdict of a fit: the termination, then the model-selection guard.
pub(crate) fn calibration_verdict(cal: &Calibration, guard: Option<&str>, shipping: Shipping) -> Verdict {
    let not_written = if shipping.written == Some(false) { " No model file was written." } else { "" };
    let (accepted, headline, reason) = match (&cal.termination, guard) {
        (Termination::Diverged(w), _) => {
            (false, "Calibration refused: the fit diverged".to_string(), format!("{}{not_written}", sentence(w)))
        }
        (Termination::IterationCap, _) => (
            false,
            "Not a calibration: the fit stopped at the iteration cap".into(),
            format!("It did not converge within the iteration cap.{not_written}"),
        ),
        (Termination::RankDeficient(w), _) => (
            false,
            "Incomplete calibration: the data cannot determine some motion of the tool".into(),
            format!("{}{not_written}", sentence(w)),
        ),
        (Termination::Converged(_), Some(g)) if shipping.forced => (
            false,
            "Written against the guard: the calibrated model does not beat the nominal one".into(),
            format!("{} Written because --force was given.", sentence(g)),
        ),
        (Termination::Converged(_), Some(g)) => {
            (false, "Calibration refused by the model-selection guard".into(), format!("{}{not_written}", sentence(g)))
        }
        (Termination::Converged(w), None) => (
            true,
            "Calibration accepted".into(),
            format!("The fit converged ({w}) and every free unknown that moves the tool was identified."),
        ),
    };
    Verdict { accepted, headline, reason }
}

/// `s` as a sentence: capital first letter, final full stop.
fn sentence(s: &str) -> String {
    let mut c = s.trim().chars();
    let mut out: String = c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default();
    if !out.ends_with('.') {
        out.push('.');
    }
    out
}

/// Everything `planecal observe` reports. Serialises to its `--json` document.
#[derive(Clone, Debug, Serialize)]
pub struct ObservationReport {
    /// Model name.
    pub model: String,
    /// Names of the free parameters.
    pub free: Vec<String>,
    /// Touch count.
    pub touches: usize,
    /// Point-measurement count.
    pub points: usize,
    /// The planes.
    pub planes: Vec<PlaneEntry>,
    /// The log reader's remarks.
    pub notes: Vec<String>,
    /// The analysis.
    pub report: ObservabilityReport,
    /// Checks before any fit, as the CLI words them.
    pub checks_before_fit: Value,
    /// The verdict at the top of the HTML.
    #[serde(skip)]
    pub verdict: Verdict,
    /// Files read, with digests.
    #[serde(skip)]
    pub inputs: Inputs,
    /// Touches per plane.
    #[serde(skip)]
    pub touches_per_plane: Vec<usize>,
}

impl ObservationReport {
    /// Assembles the report of an observability analysis.
    pub fn new(
        model: &Model,
        loaded: &LoadedData,
        report: ObservabilityReport,
        checks_before_fit: Value,
        inputs: Inputs,
    ) -> ObservationReport {
        ObservationReport {
            model: model.name().to_string(),
            free: model.free_indices().iter().map(|&i| model.parameters()[i].name.clone()).collect(),
            touches: loaded.data.n_touches(),
            points: loaded.data.n_points(),
            planes: loaded.data.planes().to_vec(),
            notes: loaded.notes.clone(),
            touches_per_plane: loaded.data.touches_per_plane(),
            verdict: observability_verdict(&report),
            report,
            checks_before_fit,
            inputs,
        }
    }

    /// The report of an analysis of `data` at `model` without a command line's files and
    /// checks: what the Python layer renders (`ObservabilityReport.to_html`).
    pub fn of_analysis(model: &Model, data: &DataSet, report: ObservabilityReport) -> ObservationReport {
        Self::new(model, &unfiled(data), report, Value::Null, Inputs::default())
    }

    /// The page: one self-contained HTML file.
    pub fn to_html(&self) -> String {
        html::observation(self)
    }
}

/// What an observability analysis means for a calibration, in words (the CLI prints the
/// headline as its `verdict:` line).
pub(crate) fn observability_verdict(report: &ObservabilityReport) -> Verdict {
    if report.has_unobservable() {
        let kinds: Vec<String> = report
            .lost
            .iter()
            .filter(|l| l.kind.is_incomplete())
            .map(|l| format!("{} ({})", l.parameter, l.kind.as_str().replace('_', " ")))
            .collect();
        Verdict {
            accepted: false,
            headline: format!(
                "the calibration would be incomplete with these data: {} (see `not identifiable`).",
                kinds.join(", ")
            ),
            reason: String::new(),
        }
    } else if report.full_rank() {
        Verdict {
            accepted: true,
            headline: "every free unknown is identifiable from these data.".into(),
            reason: String::new(),
        }
    } else {
        Verdict {
            accepted: true,
            headline: "the identifiable set is complete up to redundancies/gauge (held fixed without loss).".into(),
            reason: String::new(),
        }
    }
}
