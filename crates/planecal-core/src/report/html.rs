//! One self-contained HTML page per report: inline CSS and SVG, no script, no external URL, so
//! the file opens the same in any browser, offline, years later, attached to a robot's record.
//! Presentation only: every number comes from the report structs (the `--json` of the run),
//! lengths shown in mm and angles in degrees. Every user text (model, plane, parameter and file
//! names, notes) goes through `svg::escape`.

use std::collections::HashMap;
use std::fmt::Write as _;

use serde_json::Value;

use super::svg::{self, AFTER, BEFORE, Frame, MARKED, Mark, Series, escape};
use super::{CalibrationReport, Inputs, ObservationReport, Verdict, VerificationReport};
use crate::ParamKind;
use crate::identify::ResidualStats;
use crate::measure::PlaneEntry;
use crate::observe::ObservabilityReport;
use crate::select::{Selection, holdout_words};

/// The section ids of a calibration report, in page order (a test checks each is present).
pub const CALIBRATION_SECTIONS: [&str; 8] =
    ["verdict", "inputs", "observability", "residuals", "parameters", "correlations", "accuracy", "holdout"];
/// The section ids of an observability report.
pub const OBSERVATION_SECTIONS: [&str; 3] = ["verdict", "inputs", "observability"];
/// The section ids of a verification report.
pub const VERIFICATION_SECTIONS: [&str; 3] = ["verdict", "inputs", "residuals"];

/// The page's style sheet, every rule scoped under `main.planecal-report`: the same page is shown
/// inside Jupyter notebooks (`_repr_html_`), whose own elements it must not restyle.
/// Print-friendly, no web fonts (a font URL would be a network request).
const STYLE: &str = "
main.planecal-report{font:14px/1.45 system-ui,-apple-system,'Segoe UI',Helvetica,Arial,sans-serif;color:#1d232b;max-width:960px;margin:0 auto;padding:18px 22px 40px;background:#fff}
.planecal-report header.verdict{border-radius:6px;padding:14px 18px;margin-bottom:10px;color:#fff}
.planecal-report header.ok{background:#1e7d4f} .planecal-report header.fail{background:#b03a2e}
.planecal-report header h1{margin:0;font-size:22px} .planecal-report header p{margin:6px 0 0}
.planecal-report .meta{color:#5b6470;font-size:12px;margin:4px 0 14px}
.planecal-report section{border-top:1px solid #d8dce2;padding-top:6px;margin-top:18px}
.planecal-report h2{font-size:17px;margin:4px 0 8px;color:#24405f} .planecal-report h3{font-size:14px;margin:10px 0 4px}
.planecal-report table{border-collapse:collapse;margin:6px 0;font-size:13px}
.planecal-report th,.planecal-report td{border-bottom:1px solid #e3e6ea;padding:3px 9px;text-align:left;vertical-align:top}
.planecal-report th{background:#eef1f5;font-weight:600} .planecal-report td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}
.planecal-report tr.chosen td{background:#e6f2ea;font-weight:600}
.planecal-report code,.planecal-report .hash{font-family:ui-monospace,Menlo,Consolas,monospace;font-size:12px}
.planecal-report p code{overflow-wrap:anywhere}
.planecal-report .hash{word-break:break-all}
.planecal-report .plots{display:flex;flex-wrap:wrap;gap:8px}
.planecal-report svg.plot{background:#fff;border:1px solid #e3e6ea}
.planecal-report svg .frame{fill:none;stroke:#8a929c} .planecal-report svg .grid{stroke:#eceef1} .planecal-report svg .ref{stroke:#c0392b;stroke-dasharray:4 3}
.planecal-report svg .tick{font-size:10px;fill:#4a525c} .planecal-report svg .axis{font-size:11px;fill:#24405f} .planecal-report svg .ptitle{font-size:12px;font-weight:600;fill:#1d232b}
.planecal-report svg .empty{font-size:13px;fill:#8a929c}
.planecal-report .warn{color:#b03a2e} .planecal-report .muted{color:#5b6470}
.planecal-report ul{margin:4px 0;padding-left:20px}
";

/// A length in mm with `d` decimals ("—" when not finite).
fn mm(x: f64, d: usize) -> String {
    if !x.is_finite() {
        return "—".into();
    }
    let text = format!("{:.*}", d, x * 1e3);
    // A value that rounds to zero prints without a sign (`-0.000` reads as a defect).
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') { text[1..].to_string() } else { text }
}

/// A parameter value in mm or deg, with its unit.
fn value(kind: ParamKind, v: f64, signed: bool) -> String {
    let (x, unit, d) = match kind {
        ParamKind::Length => (v * 1e3, "mm", 4),
        ParamKind::Angle => (v.to_degrees(), "deg", 5),
    };
    if !x.is_finite() {
        "—".into()
    } else if signed {
        format!("{x:+.d$} {unit}")
    } else {
        format!("{x:.d$} {unit}")
    }
}

fn page(kind: &str, model: &str, verdict: &Verdict, run: &str, sections: &[String]) -> String {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><meta name=\"viewport\" content=\"width=device-width\"><title>planecal {} — {}</title><style>{STYLE}</style></head><body><main class=\"planecal-report\">",
        escape(kind),
        escape(model)
    );
    let _ = write!(
        out,
        "<header id=\"verdict\" class=\"verdict {}\"><h1>{}</h1>{}</header><p class=\"meta\">planecal {} report of model <b>{}</b>{}</p>",
        if verdict.accepted { "ok" } else { "fail" },
        escape(&verdict.headline),
        if verdict.reason.is_empty() { String::new() } else { format!("<p>{}</p>", escape(&verdict.reason)) },
        escape(kind),
        escape(model),
        escape(run)
    );
    for s in sections {
        out.push_str(s);
    }
    out.push_str("</main></body></html>\n");
    out
}

fn section(id: &str, title: &str, body: &str) -> String {
    format!("<section id=\"{id}\"><h2>{}</h2>{body}</section>", escape(title))
}

fn table(head: &[&str], rows: &[Vec<String>], numeric_from: usize) -> String {
    let mut s = String::from("<table><tr>");
    for h in head {
        let _ = write!(s, "<th>{}</th>", escape(h));
    }
    s.push_str("</tr>");
    for r in rows {
        s.push_str("<tr>");
        for (i, c) in r.iter().enumerate() {
            let _ = write!(s, "<td{}>{}</td>", if i >= numeric_from { " class=\"n\"" } else { "" }, escape(c));
        }
        s.push_str("</tr>");
    }
    s.push_str("</table>");
    s
}

fn list(items: impl IntoIterator<Item = String>) -> String {
    let items: Vec<String> = items.into_iter().map(|i| format!("<li>{}</li>", escape(&i))).collect();
    if items.is_empty() { String::new() } else { format!("<ul>{}</ul>", items.concat()) }
}

fn para(text: &str) -> String {
    format!("<p>{}</p>", escape(text))
}

fn run_line(inputs: &Inputs, run_id: Option<&str>) -> String {
    let mut s = format!(", planecal {}", inputs.version);
    if let Some(r) = run_id.filter(|r| !r.is_empty()) {
        s += &format!(", run-id {r}");
    }
    s
}

/// Inputs: files with size and SHA-256, the command, planes, conventions and the reader's notes.
fn inputs(
    inputs: &Inputs,
    planes: &[PlaneEntry],
    counts: &[usize],
    notes: &[String],
    checks: Option<&Value>,
) -> String {
    let mut b = String::new();
    if inputs.files.is_empty() {
        b += &para("No file: the data were given in memory.");
    }
    if !inputs.command.is_empty() {
        let _ = write!(b, "<p>Command: <code>{}</code></p>", escape(&inputs.command));
    }
    b += "<table><tr><th>option</th><th>file</th><th>bytes</th><th>SHA-256 (check with sha256sum)</th></tr>";
    for f in &inputs.files {
        let _ = write!(
            b,
            "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"hash\">{}</td></tr>",
            escape(&f.role),
            escape(&f.path),
            f.bytes,
            escape(&f.sha256)
        );
    }
    b += "</table>";
    if !planes.is_empty() {
        let rows: Vec<Vec<String>> = planes
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let n = p.plane.normal();
                vec![
                    p.name.clone(),
                    if p.estimated { "estimated".into() } else { "known".into() },
                    counts.get(i).map_or(String::new(), |c| c.to_string()),
                    format!("({:+.4}, {:+.4}, {:+.4})", n.x, n.y, n.z),
                    mm(p.plane.offset(), 3),
                ]
            })
            .collect();
        b += "<h3>Planes (n·x + d = 0; as given, before the fit)</h3>";
        b += &table(&["plane", "kind", "touches", "normal n", "d (mm)"], &rows, 2);
    }
    b += "<h3>Joint conventions</h3>";
    b += &conventions(checks);
    if !notes.is_empty() {
        b += "<h3>Notes of the log reader</h3>";
        b += &list(notes.iter().cloned());
    }
    section("inputs", "Inputs", &b)
}

/// The declared conventions and the diagnosis finding, from the checks' JSON.
fn conventions(checks: Option<&Value>) -> String {
    let Some(c) = checks.filter(|c| !c.is_null()) else {
        return para("Not checked here (the command line's calibrate and observe check them).");
    };
    let mut b = match c.get("joint_conventions") {
        Some(Value::Object(j)) => {
            let file = j.get("file").and_then(Value::as_str).unwrap_or("");
            let joints = j.get("joints").and_then(Value::as_array).map_or(0, Vec::len);
            let mut s = para(&format!(
                "Declared in {file} for {joints} joint(s): q_model = sign · scale · q_log[SI] + offset."
            ));
            if let Some(arr) = j.get("joints").and_then(Value::as_array) {
                let rows: Vec<Vec<String>> = arr
                    .iter()
                    .map(|x| {
                        let f = |k: &str| match x.get(k) {
                            None | Some(Value::Null) => "—".to_string(),
                            Some(v) => v.to_string().trim_matches('"').to_string(),
                        };
                        vec![f("joint"), f("sign"), f("scale"), f("offset"), f("unit")]
                    })
                    .collect();
                s += &table(&["joint", "sign", "scale", "offset (SI)", "unit"], &rows, 1);
            }
            s
        }
        _ => para("None declared: the logs' joint values are the model's (after the `# units:` line)."),
    };
    match c.pointer("/diagnosis/finding") {
        Some(Value::Object(f)) => {
            let d = f.get("description").and_then(Value::as_str).unwrap_or("");
            let _ = write!(
                b,
                "<p class=\"warn\">Diagnosis: FINDING — {} (not applied; declare it in a --joints file).</p>",
                escape(d)
            );
        }
        Some(_) => b += &para("Diagnosis of the joint conventions: no convention error found."),
        None => {}
    }
    b
}

/// Observability: the rank, the singular-value spectrum, the lost directions in words.
fn observability(r: &ObservabilityReport, title: &str) -> String {
    let mut b = para(&format!(
        "{} rows, {} unknowns, rank {} (relative tolerance {:.0e}, columns in {}); condition number of the identifiable set {:.1}.",
        r.rows,
        r.columns.len(),
        r.rank,
        r.rank_tolerance,
        r.scaling,
        r.condition_number
    ));
    let sigma: Vec<(f64, f64)> = r.singular_values.iter().enumerate().map(|(i, s)| ((i + 1) as f64, *s)).collect();
    let tol = r.singular_values.first().map(|s| s * r.rank_tolerance);
    let frame = Frame {
        title: "Singular values of the scaled identification Jacobian".into(),
        x_label: "index k".into(),
        y_label: "σ_k".into(),
        log_y: true,
        reference: tol.map(|t| (t, "rank tolerance".to_string())),
    };
    b += "<div class=\"plots\">";
    b += &svg::scatter(&frame, &[Series { label: "σ_k".into(), points: sigma, color: AFTER, mark: Mark::Line }]);
    b += "</div>";
    b += &para(&format!("Identifiable: {}.", r.identifiable_names().join(", ")));
    if r.lost.is_empty() {
        b += &para("No direction is lost: every free unknown is identifiable.");
    } else {
        b += "<h3>Not identifiable (held fixed)</h3>";
        b += &list(r.lost.iter().map(|l| format!("{} — {} ({})", l.parameter, l.description, l.kind)));
    }
    b += &length_reference(&r.length_reference);
    let failed: Vec<String> = r.checks.iter().filter(|c| !c.passed).map(|c| c.message.clone()).collect();
    if !failed.is_empty() {
        b += "<h3>Conditions not met</h3>";
        b += &list(failed);
    }
    section("observability", title, &b)
}

/// The length reference: the gauge blocks (and other references), or the fixes for a lost scale
/// with their predicted effect.
fn length_reference(lr: &crate::observe::LengthReference) -> String {
    let mut b = "<h3>Length reference</h3>".to_string();
    if lr.scale_lost {
        b += &para("None: the data lose the robot's scale. Each fix with its predicted tool-point error:");
        b += &list(lr.fixes.iter().map(|f| match f.predicted {
            Some(a) if a.mean.is_finite() => {
                format!("{} — predicted {} mm mean, {} mm 95th percentile", f.description, mm(a.mean, 3), mm(a.p95, 3))
            }
            _ => f.description.clone(),
        }));
    } else {
        b += &list(lr.references.iter().cloned());
    }
    b
}

/// Residual statistics per plane before/after.
fn residual_table(before: Option<&[ResidualStats]>, after: &[ResidualStats]) -> String {
    let rows: Vec<Vec<String>> = after
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let mut r = vec![a.name.clone(), a.count.to_string()];
            if let Some(b) = before.and_then(|b| b.get(i)) {
                r.extend([mm(b.rms, 3), mm(b.max, 3)]);
            }
            r.extend([mm(a.rms, 3), mm(a.max, 3)]);
            r
        })
        .collect();
    match before {
        Some(_) => {
            table(&["plane", "n", "RMS before (mm)", "max before (mm)", "RMS after (mm)", "max after (mm)"], &rows, 1)
        }
        None => table(&["plane", "n", "RMS (mm)", "max (mm)"], &rows, 1),
    }
}

fn residuals(rep: &CalibrationReport) -> String {
    let cal = &rep.calibration;
    let mut b = para(
        "Touches: signed distance to the plane; points: error norm. Before: the start model and planes; after: the calibrated ones.",
    );
    b += &residual_table(Some(&cal.residuals_before), &cal.residuals_after);
    let outliers: HashMap<usize, bool> = cal.outliers.iter().map(|o| (o.touch, o.dropped)).collect();
    for (s, plane) in rep.planes.iter().enumerate() {
        let idx: Vec<usize> = (0..rep.touch_residuals.len()).filter(|&i| rep.touch_residuals[i].plane == s).collect();
        if idx.is_empty() {
            continue;
        }
        let before: Vec<f64> = idx.iter().map(|&i| rep.touch_residuals[i].before * 1e3).collect();
        let after: Vec<f64> = idx.iter().map(|&i| rep.touch_residuals[i].after * 1e3).collect();
        let _ = write!(b, "<h3>Plane {}</h3><div class=\"plots\">", escape(&plane.name));
        let hist = Frame {
            title: format!("{}: residual distribution", plane.name),
            x_label: "signed distance (mm)".into(),
            y_label: "touches".into(),
            log_y: false,
            reference: None,
        };
        b += &svg::histogram(&hist, &[("before", &before, BEFORE), ("after", &after, AFTER)]);
        let along = |v: &[f64]| v.iter().enumerate().map(|(k, r)| ((k + 1) as f64, *r)).collect::<Vec<_>>();
        let marked: Vec<(f64, f64)> = idx
            .iter()
            .enumerate()
            .filter(|(_, i)| outliers.contains_key(i))
            .map(|(k, &i)| ((k + 1) as f64, rep.touch_residuals[i].after * 1e3))
            .collect();
        let frame = Frame {
            title: format!("{}: residual per touch", plane.name),
            x_label: "touch on this plane (log order)".into(),
            y_label: "signed distance (mm)".into(),
            log_y: false,
            reference: Some((0.0, String::new())),
        };
        let mut series = vec![
            Series { label: "before".into(), points: along(&before), color: BEFORE, mark: Mark::Dots },
            Series { label: "after".into(), points: along(&after), color: AFTER, mark: Mark::Dots },
        ];
        if !marked.is_empty() {
            series.push(Series { label: "outlier".into(), points: marked, color: MARKED, mark: Mark::Rings });
        }
        b += &svg::scatter(&frame, &series);
        b += "</div>";
    }
    if !rep.point_residuals.is_empty() {
        let before: Vec<f64> = rep.point_residuals.iter().map(|p| p.0 * 1e3).collect();
        let after: Vec<f64> = rep.point_residuals.iter().map(|p| p.1 * 1e3).collect();
        let hist = Frame {
            title: "Point measurements: error norm".into(),
            x_label: "|measured − model| (mm)".into(),
            y_label: "points".into(),
            log_y: false,
            reference: None,
        };
        b += "<h3>Point measurements</h3><div class=\"plots\">";
        b += &svg::histogram(&hist, &[("before", &before, BEFORE), ("after", &after, AFTER)]);
        b += "</div>";
    }
    if rep.outlier_sources.is_empty() {
        b += &para("No touch was down-weighted or dropped.");
    } else {
        b += "<h3>Outliers (standardized residual above the threshold; red rings above)</h3>";
        let rows: Vec<Vec<String>> = rep
            .outlier_sources
            .iter()
            .map(|o| {
                vec![
                    o.source.clone(),
                    if o.dropped { "dropped".into() } else { "down-weighted".into() },
                    mm(o.residual, 3),
                    format!("{:.3}", o.weight),
                ]
            })
            .collect();
        b += &table(&["touch", "treatment", "residual (mm)", "weight"], &rows, 2);
    }
    section("residuals", "Residuals per plane, before and after", &b)
}

fn parameters(rep: &CalibrationReport) -> String {
    let cal = &rep.calibration;
    let std: HashMap<&str, f64> = cal
        .uncertainty
        .as_ref()
        .map(|u| u.names.iter().map(String::as_str).zip(u.std_dev.iter().copied()).collect())
        .unwrap_or_default();
    let mut b = para(&format!(
        "Fit: {}; {} iterations. 1σ from σ̂²(JᵀJ)⁻¹ of the identified unknowns.",
        cal.termination, cal.iterations
    ));
    let rows: Vec<Vec<String>> = rep
        .parameters
        .iter()
        .filter(|p| cal.estimated.contains(&p.name))
        .map(|p| {
            let sd = std.get(p.name.as_str()).copied();
            let ratio = sd.filter(|s| *s > 0.0).map_or("—".into(), |s| format!("{:.1}", (p.change / s).abs()));
            vec![
                p.name.clone(),
                value(p.kind, p.nominal, false),
                value(p.kind, p.calibrated, false),
                value(p.kind, p.change, true),
                sd.map_or("—".into(), |s| value(p.kind, s, false)),
                ratio,
            ]
        })
        .collect();
    b += &table(&["parameter", "nominal", "calibrated", "change", "1σ", "|change| / 1σ"], &rows, 1);
    if let Some(u) = &cal.uncertainty {
        b += &para(&format!("Noise estimate σ̂ = {} mm.", mm(u.sigma, 4)));
    }
    if !cal.fixed.is_empty() {
        b += "<h3>Held fixed (not identifiable from these data)</h3>";
        b += &list(cal.fixed.iter().map(|(n, why)| format!("{n}: {why}")));
    }
    let est: Vec<Vec<String>> = cal
        .planes
        .iter()
        .filter(|p| p.estimated)
        .map(|p| {
            let n = p.plane.normal();
            vec![p.name.clone(), format!("({:+.6}, {:+.6}, {:+.6})", n.x, n.y, n.z), mm(p.plane.offset(), 3)]
        })
        .collect();
    if !est.is_empty() {
        b += "<h3>Estimated planes after the fit</h3>";
        b += &table(&["plane", "normal n", "d (mm)"], &est, 2);
    }
    section("parameters", "Estimated parameters against nominal", &b)
}

fn correlations(rep: &CalibrationReport) -> String {
    let b = match &rep.calibration.uncertainty {
        None => para("No uncertainty: the fit has no residual degrees of freedom."),
        Some(u) if u.correlated.is_empty() => para("No pair of estimated unknowns is correlated beyond |r| = 0.9."),
        Some(u) => {
            let rows: Vec<Vec<String>> =
                u.correlated.iter().map(|(a, b, r)| vec![a.clone(), b.clone(), format!("{r:+.4}")]).collect();
            para(
                "Pairs with |correlation| ≥ 0.9, strongest first: the data barely tell them apart, whatever values they converged to.",
            ) + &table(&["unknown", "unknown", "correlation"], &rows, 2)
        }
    };
    section("correlations", "Correlated pairs", &b)
}

fn accuracy(rep: &CalibrationReport) -> String {
    let mut b = String::new();
    match &rep.workspace {
        None => b += &para("Not available: the fit has no uncertainty to propagate."),
        Some(w) => {
            let stds: Vec<f64> = w.samples.iter().map(|s| s.1).collect();
            let rms = (stds.iter().map(|s| s * s).sum::<f64>() / stds.len().max(1) as f64).sqrt();
            let max = stds.iter().copied().fold(0.0, f64::max);
            b += &para(&format!(
                "Predicted tool-point 1σ (√trace of its covariance) at {} configurations drawn uniformly within the joint limits: {} mm RMS, {} mm at worst.",
                w.samples.len(),
                mm(rms, 3),
                mm(max, 3)
            ));
            let pts: Vec<(f64, f64)> = w.samples.iter().map(|(r, s)| (r * 1e3, s * 1e3)).collect();
            let frame = Frame {
                title: "Predicted 1σ per sampled configuration".into(),
                x_label: "horizontal reach of the tool point (mm)".into(),
                y_label: "predicted 1σ (mm)".into(),
                log_y: false,
                reference: None,
            };
            b += "<div class=\"plots\">";
            b += &svg::scatter(
                &frame,
                &[Series { label: "configuration".into(), points: pts, color: AFTER, mark: Mark::Dots }],
            );
            let hist = Frame {
                title: "Distribution of the predicted 1σ".into(),
                x_label: "predicted 1σ (mm)".into(),
                y_label: "configurations".into(),
                log_y: false,
                reference: None,
            };
            let mm_std: Vec<f64> = stds.iter().map(|s| s * 1e3).collect();
            b += &svg::histogram(&hist, &[("configurations", &mm_std, AFTER)]);
            b += "</div>";
        }
    }
    if let Some(p) = rep.selection.as_ref().and_then(|s| s.predicted.as_ref()) {
        b += &para(&format!(
            "Model selection: over {} configurations, {} mm RMS (max {}) against a correction of {} mm RMS from nominal{}.",
            p.points,
            mm(p.rms_std, 3),
            mm(p.max_std, 3),
            mm(p.rms_correction, 3),
            p.attested_nominal_error
                .map_or(String::new(), |a| format!(" (the data attest a nominal error of {} mm)", mm(a, 3)))
        ));
    }
    section("accuracy", "Predicted accuracy over the workspace", &b)
}

fn holdout(sel: Option<&Selection>) -> String {
    let Some(sel) = sel else {
        return section(
            "holdout",
            "Held-out validation and the guard",
            &para(
                "No held-out validation ran: calibrate with --select to choose the parameter set by held-out error and apply the guard.",
            ),
        );
    };
    let mut b = para(&format!("Held out: {}.", holdout_words(sel.folds)));
    b += &list(sel.explanation.iter().cloned());
    let mut t = String::from(
        "<table><tr><th>candidate</th><th>identified</th><th>in-sample RMS (mm)</th><th>held-out RMS (mm)</th><th>held-out max (mm)</th><th>per plane, held-out (mm)</th></tr>",
    );
    for (i, s) in sel.scores.iter().enumerate() {
        let planes: Vec<String> = s.planes.iter().map(|p| format!("{} {}", p.plane, mm(p.held_out_rms, 3))).collect();
        let name = if s.usable {
            s.candidate.name.clone()
        } else {
            format!("{} (unusable: {})", s.candidate.name, s.problem.clone().unwrap_or_default())
        };
        let _ = write!(
            t,
            "<tr{}><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td></tr>",
            if i == sel.chosen { " class=\"chosen\"" } else { "" },
            escape(&name),
            s.identified,
            mm(s.in_sample_rms, 3),
            mm(s.held_out_rms, 3),
            mm(s.held_out_max, 3),
            escape(&planes.join(", "))
        );
    }
    t.push_str("</table>");
    b += &t;
    if !sel.votes.is_empty() {
        let rows: Vec<Vec<String>> = sel
            .votes
            .iter()
            .map(|v| {
                vec![
                    holdout_words(v.holdout),
                    if !v.voted {
                        "did not vote".into()
                    } else if v.beats_nominal {
                        "beats nominal".into()
                    } else {
                        "does not beat nominal".into()
                    },
                    format!("{}/{}", v.counted_folds, v.total_folds),
                    mm(v.held_out_rms, 3),
                    mm(v.nominal_rms, 3),
                ]
            })
            .collect();
        b += "<h3>The guard's votes</h3>";
        b += &table(&["hold-out", "vote", "folds counted", "chosen RMS (mm)", "nominal RMS (mm)"], &rows, 2);
    }
    b += &match &sel.guard {
        Some(g) => format!("<p class=\"warn\"><b>Guard: fired.</b> {}</p>", escape(g)),
        None => para("Guard: passed — the chosen calibration beats the nominal model on held-out data."),
    };
    section("holdout", "Held-out validation and the guard", &b)
}

/// The page of a calibration (`planecal calibrate`, also with `--select`).
pub fn calibration(rep: &CalibrationReport) -> String {
    let counts: Vec<usize> =
        (0..rep.planes.len()).map(|s| rep.touch_residuals.iter().filter(|t| t.plane == s).count()).collect();
    let sections = [
        inputs(&rep.inputs, &rep.planes, &counts, &rep.notes, Some(&rep.checks_before_fit)),
        observability(&rep.calibration.observability, "Observability at the start"),
        residuals(rep),
        parameters(rep),
        correlations(rep),
        accuracy(rep),
        holdout(rep.selection.as_ref()),
    ];
    page("calibration", &rep.model, &rep.verdict, &run_line(&rep.inputs, Some(&rep.run_id)), &sections)
}

/// The page of an observability analysis (`planecal observe`).
pub fn observation(rep: &ObservationReport) -> String {
    let verdict = Verdict { headline: format!("Observability: {}", rep.verdict.headline), ..rep.verdict.clone() };
    let sections = [
        inputs(&rep.inputs, &rep.planes, &rep.touches_per_plane, &rep.notes, Some(&rep.checks_before_fit)),
        observability(&rep.report, "Observability at the model's current values"),
    ];
    page("observability", &rep.model, &verdict, &run_line(&rep.inputs, None), &sections)
}

/// The page of a verification (`planecal verify`).
pub fn verification(rep: &VerificationReport) -> String {
    let mut b = String::new();
    if let Some(f) = &rep.fit_base {
        b += &para(&format!(
            "Base frame fitted to the measurements ({}, {} iterations): x {} mm, y {} mm, z {} mm, roll {:.4} deg, pitch {:.4} deg, yaw {:.4} deg.",
            f.termination,
            f.iterations,
            mm(f.base[0], 3),
            mm(f.base[1], 3),
            mm(f.base[2], 3),
            f.base[3].to_degrees(),
            f.base[4].to_degrees(),
            f.base[5].to_degrees()
        ));
    }
    if !rep.plane_residuals.is_empty() {
        b += &para(
            "Signed distance of each held-out touch to its plane (estimated planes re-fitted through these touches).",
        );
        b += &residual_table(None, &rep.plane_residuals);
    }
    b += "<div class=\"plots\">";
    for p in &rep.plane_residuals {
        let v: Vec<f64> = rep.touches.iter().filter(|t| t.plane == p.name).map(|t| t.residual * 1e3).collect();
        let hist = Frame {
            title: format!("{}: held-out residuals", p.name),
            x_label: "signed distance (mm)".into(),
            y_label: "touches".into(),
            log_y: false,
            reference: None,
        };
        b += &svg::histogram(&hist, &[("held out", &v, AFTER)]);
    }
    if let Some(s) = &rep.point_errors {
        let v: Vec<f64> = rep.points.iter().map(|p| p.norm * 1e3).collect();
        let hist = Frame {
            title: "Point errors".into(),
            x_label: "|measured − model| (mm)".into(),
            y_label: "points".into(),
            log_y: false,
            reference: None,
        };
        b += &svg::histogram(&hist, &[("held out", &v, AFTER)]);
        b += "</div>";
        b += &para(&format!(
            "{} points: RMS {} mm, mean {}, median {}, max {} mm ({}); RMS per axis x {} y {} z {} mm.",
            s.count,
            mm(s.rms, 3),
            mm(s.mean, 3),
            mm(s.median, 3),
            mm(s.max, 3),
            s.max_source,
            mm(s.rms_per_axis[0], 3),
            mm(s.rms_per_axis[1], 3),
            mm(s.rms_per_axis[2], 3)
        ));
    } else {
        b += "</div>";
    }
    let sections = [
        inputs(&rep.inputs, &rep.planes, &[], &rep.notes, None),
        section("residuals", "Residuals on the held-out data", &b),
    ];
    page("verification", &rep.model, &rep.verdict, &run_line(&rep.inputs, None), &sections)
}

#[cfg(test)]
mod tests {
    use super::STYLE;

    #[test]
    fn every_style_rule_is_scoped_to_the_report() {
        for rule in STYLE.split('}').map(str::trim).filter(|r| !r.is_empty()) {
            let selectors = rule.split('{').next().unwrap();
            for sel in selectors.split(',') {
                let sel = sel.trim();
                assert!(sel.starts_with(".planecal-report ") || sel == "main.planecal-report", "unscoped rule `{sel}`");
            }
        }
    }
}
