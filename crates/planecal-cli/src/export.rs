//! `planecal export`: a calibrated URDF (joint origins corrected, joint offsets folded in) and
//! the parameters as JSON (nominal, calibrated, change; SI units).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use planecal_core::io::load_model_file;
use planecal_core::{Error, Model, Result};
use serde_json::json;

use crate::calibrate::urdf_text;
use crate::model_args::ModelArgs;
use crate::output::{self, Outputs, Target};

/// Arguments of `planecal export`.
#[derive(Args, Debug)]
pub struct ExportCmd {
    /// The nominal model (for a URDF export: the URDF to rewrite, with --base and --tip).
    #[command(flatten)]
    pub model: ModelArgs,
    /// Calibrated model file (from `planecal calibrate --out`) whose values replace the
    /// nominal ones, matched by parameter name. Without it the nominal model is exported.
    #[arg(long, value_name = "FILE", help_heading = "Input")]
    pub calibrated: Option<PathBuf>,
    /// Write the calibrated URDF here (needs --urdf).
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub urdf_out: Option<PathBuf>,
    /// Write the parameters as JSON here.
    #[arg(long, value_name = "FILE", help_heading = "Output")]
    pub params_out: Option<PathBuf>,
    /// Print the parameter JSON to stdout instead of the table.
    #[arg(long, help_heading = "Output")]
    pub json: bool,
}

pub fn run(a: ExportCmd) -> Result<ExitCode> {
    let mut inputs = a.model.inputs();
    inputs.extend(a.calibrated.as_deref().map(|p| ("--calibrated", p)));
    let targets: Vec<Target<'_>> = [("--urdf-out", &a.urdf_out), ("--params-out", &a.params_out)]
        .into_iter()
        .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
        .collect();
    let mut outputs = Outputs::plan(&inputs, &targets)?;
    let (nominal, urdf) = a.model.load()?;
    if a.urdf_out.is_some() && urdf.is_none() {
        return Err(Error::Data(
            "--urdf-out needs the nominal model given with --urdf FILE --base LINK --tip LINK".into(),
        ));
    }
    let calibrated = match &a.calibrated {
        Some(path) => apply_values(&nominal, &load_model_file(path)?, path)?,
        None => nominal.clone(),
    };
    let mut params = params_json(&nominal, &calibrated);
    params["run_id"] = json!(outputs.run_id());
    if let (Some(out), Some(src)) = (&a.urdf_out, &urdf) {
        outputs.add(out.clone(), output::stamp_comment(&urdf_text(&calibrated, src)?, outputs.run_id(), true));
    }
    if let Some(out) = &a.params_out {
        outputs.add(out.clone(), output::json(&params) + "\n");
    }
    outputs.write()?;
    if a.json {
        println!("{}", output::json(&params));
    } else {
        println!("{}", output::model_line(&calibrated));
        let changed: Vec<_> =
            nominal.parameters().iter().zip(calibrated.parameters()).filter(|(n, c)| n.value != c.value).collect();
        if changed.is_empty() {
            println!("no parameter differs from the nominal model");
        } else {
            println!("{} parameters differ from the nominal model:", changed.len());
            println!("  {:<24} {:>18} {:>18} {:>18}", "parameter", "nominal", "calibrated", "change");
            for (n, c) in changed {
                println!(
                    "  {:<24} {:>18} {:>18} {:>18}",
                    n.name,
                    output::value(n.kind, n.value),
                    output::value(n.kind, c.value),
                    output::delta(n.kind, c.value - n.value)
                );
            }
        }
        if !outputs.is_empty() {
            println!("wrote {}", outputs.paths().join(", "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The nominal model with the calibrated file's values, which must have the same parameters.
pub(crate) fn apply_values(nominal: &Model, calibrated: &Model, path: &std::path::Path) -> Result<Model> {
    let a: Vec<&str> = nominal.parameters().iter().map(|p| p.name.as_str()).collect();
    let b: Vec<&str> = calibrated.parameters().iter().map(|p| p.name.as_str()).collect();
    if a != b {
        let missing = a.iter().find(|n| !b.contains(n)).or_else(|| b.iter().find(|n| !a.contains(n)));
        return Err(Error::Input {
            path: path.to_path_buf(),
            line: 0,
            field: missing.map_or("link".to_string(), |n| n.to_string()),
            message: format!(
                "the calibrated model `{}` does not have the parameters of the nominal model `{}` ({} vs {} parameters{})",
                calibrated.name(),
                nominal.name(),
                b.len(),
                a.len(),
                missing.map_or(String::new(), |n| format!("; `{n}` is in only one of them"))
            ),
        });
    }
    nominal.with_values(calibrated.values())
}

fn params_json(nominal: &Model, calibrated: &Model) -> serde_json::Value {
    let params: Vec<_> = nominal
        .parameters()
        .iter()
        .zip(calibrated.parameters())
        .map(|(n, c)| {
            json!({
                "name": n.name,
                "kind": n.kind,
                "unit": match n.kind { planecal_core::ParamKind::Length => "m", planecal_core::ParamKind::Angle => "rad" },
                "nominal": n.value,
                "calibrated": c.value,
                "change": c.value - n.value,
                "free": c.free,
            })
        })
        .collect();
    json!({ "model": calibrated.name(), "units": "SI (m, rad)", "parameters": params })
}
