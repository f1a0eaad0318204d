//! What `calibrate` and `observe` say about the log before and after the fit: the declared joint
//! conventions, the diagnosis of convention errors, and the sanity checks (text and JSON).

use clap::Args;
use planecal_core::diagnose::{Diagnosis, Verdict, diagnose};
use planecal_core::io::LoadedData;
use planecal_core::io::conventions::Conventions;
use planecal_core::sanity::{DataChecks, Degenerate, FitChecks, Reading, check_data};
use planecal_core::{Model, Result};
use serde_json::{Value, json};

use crate::output;

/// Diagnosis options shared by `observe` and `calibrate`.
#[derive(Args, Debug, Clone)]
#[group(skip)]
pub struct DiagnosisArgs {
    /// Skip the diagnosis of joint conventions (reversed joints, ±90°/180° zeros, degrees
    /// declared rad) that runs before the fit.
    #[arg(long, help_heading = "Analysis")]
    pub no_diagnosis: bool,
}

/// Everything checked before the fit.
pub struct BeforeFit {
    pub conventions: Option<Conventions>,
    pub diagnosis: Option<Diagnosis>,
    pub data: DataChecks,
}

impl BeforeFit {
    pub fn run(
        model: &Model,
        loaded: &LoadedData,
        conventions: Option<Conventions>,
        args: &DiagnosisArgs,
    ) -> Result<Self> {
        let diagnosis = if args.no_diagnosis { None } else { Some(diagnose(model, &loaded.data)?) };
        Ok(BeforeFit { conventions, diagnosis, data: check_data(model, &loaded.data) })
    }

    pub fn json(&self, loaded: &LoadedData) -> Value {
        json!({
            "joint_conventions": self.conventions.as_ref().map(|c| json!({
                "file": c.path,
                "formula": "q_model = sign * scale * unit_to_si * q_log + offset (offset in SI)",
                "joints": c.joints,
            })),
            "diagnosis": self.diagnosis.as_ref().map(|d| json!({
                "finding": d.finding().map(|t| json!({
                    "hypothesis": t.hypothesis, "description": t.description,
                    "declare": t.declaration, "rms_declared": d.declared_rms, "rms_under_hypothesis": t.rms,
                })),
                "details": d,
            })),
            "data_checks": {
                "outside_limits": self.data.outside_limits.iter().map(|o| json!({
                    "source": source(loaded, o.reading), "joint": o.joint, "value": o.value, "limits": [o.limits.0, o.limits.1],
                })).collect::<Vec<_>>(),
                "duplicates": self.data.duplicates.iter().map(|d| json!({
                    "source": source(loaded, d.repeated), "first": source(loaded, d.first),
                })).collect::<Vec<_>>(),
            },
        })
    }

    pub fn print(&self, model: &Model, loaded: &LoadedData) {
        if let Some(c) = &self.conventions {
            println!("\njoint conventions from {} (q_model = sign·scale·q_log[SI] + offset):", c.path.display());
            let declared: Vec<_> = c.declared().collect();
            if declared.is_empty() {
                println!("  none differ from the identity");
            }
            for j in declared {
                println!("  line {}: {j}", j.line);
            }
        }
        if let Some(d) = &self.diagnosis {
            print_diagnosis(d);
        }
        if !self.data.outside_limits.is_empty() {
            println!(
                "\n[!] {} reading(s) outside the model's joint limits (deg for revolute joints):",
                self.data.outside_limits.len()
            );
            for o in self.data.outside_limits.iter().take(LISTED) {
                let kind = model.joints().iter().find(|j| j.name == o.joint).map(|j| j.kind);
                let f = |v: f64| {
                    if kind == Some(planecal_core::JointType::Prismatic) {
                        format!("{} mm", output::mm(v))
                    } else {
                        format!("{:.3}°", v.to_degrees())
                    }
                };
                println!(
                    "  {}: {} = {} outside [{}, {}]",
                    source(loaded, o.reading),
                    o.joint,
                    f(o.value),
                    f(o.limits.0),
                    f(o.limits.1)
                );
            }
            more(self.data.outside_limits.len());
        }
        if !self.data.duplicates.is_empty() {
            println!(
                "\n[!] {} duplicated row(s) (identical to an earlier one; each counts as a measurement):",
                self.data.duplicates.len()
            );
            for d in self.data.duplicates.iter().take(LISTED) {
                println!("  {} repeats {}", source(loaded, d.repeated), source(loaded, d.first));
            }
            more(self.data.duplicates.len());
        }
    }
}

/// Rows listed per check in the text report (all of them are in `--json`).
const LISTED: usize = 10;

fn more(n: usize) {
    if n > LISTED {
        println!("  … and {} more (see --json)", n - LISTED);
    }
}

fn source(loaded: &LoadedData, r: Reading) -> String {
    match r {
        Reading::Touch(i) => loaded.touch_source(i),
        Reading::Point(i) => loaded.point_source(i),
    }
}

fn print_diagnosis(d: &Diagnosis) {
    println!(
        "\ndiagnosis of the joint conventions (residual RMS after the best base registration: {} mm as declared, over {} readings):",
        output::mm(d.declared_rms),
        d.readings
    );
    match d.finding() {
        Some(t) => {
            println!("  [!!] FINDING: {} — {}", t.description, t.reason);
            println!("       not applied; to declare it, add to a --joints file:");
            for l in &t.declaration {
                println!("         {l}");
            }
            for e in d.with_verdict(Verdict::Equivalent) {
                println!("       equivalent (the same residuals): {} — {}", e.description, e.declaration.join("; "));
            }
        }
        None => {
            let ambiguous: Vec<_> = d.with_verdict(Verdict::Ambiguous).collect();
            if let Some(t) = ambiguous.first() {
                println!("  [!] ambiguous, nothing named: {} — {}", t.description, t.reason);
            } else {
                println!("  no convention error found");
            }
        }
    }
    let absorbed: Vec<&str> = d.with_verdict(Verdict::Indistinguishable).map(|t| t.description.as_str()).collect();
    if !absorbed.is_empty() {
        println!("  indistinguishable with a free base (absorbed, not a finding): {}", absorbed.join("; "));
    }
    println!("  rule: {}", d.rule);
}

/// The checks after the fit.
pub fn after_fit_json(loaded: &LoadedData, c: &FitChecks) -> Value {
    json!({
        "k": c.k,
        "large_residuals": c.large_residuals.iter().map(|r| json!({
            "source": loaded.touch_source(r.touch), "touch": r.touch, "residual": r.residual, "standardized": r.standardized,
        })).collect::<Vec<_>>(),
        "hint": (!c.large_residuals.is_empty()).then_some(FitChecks::ROBUST_HINT),
        "degenerate": c.degenerate,
    })
}

pub fn print_after_fit(loaded: &LoadedData, c: &FitChecks) {
    if !c.large_residuals.is_empty() {
        println!("\n[!] {} touch(es) beyond {}·σ̂ under the squared loss:", c.large_residuals.len(), c.k);
        for r in c.large_residuals.iter().take(LISTED) {
            println!("  {}: {} mm ({:.1} σ̂)", loaded.touch_source(r.touch), output::mm(r.residual), r.standardized);
        }
        more(c.large_residuals.len());
        println!("  hint: {}", FitChecks::ROBUST_HINT);
    }
    if !c.degenerate.is_empty() {
        println!(
            "\n[!] near-degenerate estimated directions (the data barely determine them, whatever they converged to):"
        );
        for d in &c.degenerate {
            match d {
                Degenerate::Correlated { a, b, correlation } => println!("  {a} ~ {b}: correlation {correlation:+.4}"),
                Degenerate::LargeStdDev { name, std_dev, is_angle: true } => {
                    println!("  {name}: 1σ = {:.3}° (≥ 0.1°)", std_dev.to_degrees())
                }
                Degenerate::LargeStdDev { name, std_dev, .. } => {
                    println!("  {name}: 1σ = {} mm (≥ 1 mm)", output::mm(*std_dev))
                }
            }
        }
    }
}
