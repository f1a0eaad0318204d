//! Arguments shared by the data subcommands: where the model comes from, which parameters are
//! free, and which logs to read.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use planecal_core::io::conventions::Conventions;
use planecal_core::io::{LoadedData, load_data_with_conventions, load_model_file, load_urdf};
use planecal_core::model::{PumaOptions, puma560, scara_rrp};
use planecal_core::{Model, ParamKind, Result};

use crate::output::Target;

/// A built-in model.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum Builtin {
    /// The PUMA 560 of the reference study (its 24 study parameters free).
    Puma560,
    /// A 3-DOF SCARA (RRP), joint offsets free.
    #[value(name = "scara_rrp", alias = "scara-rrp")]
    ScaraRrp,
}

/// Where the model comes from (exactly one) and which parameters are free.
#[derive(Args, Debug, Clone)]
#[group(skip)]
#[command(group = clap::ArgGroup::new("model_source").required(true).multiple(false))]
pub struct ModelArgs {
    /// A built-in model.
    #[arg(long, value_enum, group = "model_source", help_heading = "Model")]
    pub builtin: Option<Builtin>,
    /// A URDF file; needs --base and --tip. Joint offsets (`<joint>.offset`) are free by default.
    #[arg(long, value_name = "FILE", group = "model_source", requires_all = ["base", "tip"], help_heading = "Model")]
    pub urdf: Option<PathBuf>,
    /// A planecal model file (.toml or .json), e.g. one written by `planecal calibrate --out`.
    #[arg(long, value_name = "FILE", group = "model_source", help_heading = "Model")]
    pub model: Option<PathBuf>,
    /// URDF base link (the reference frame).
    #[arg(long, value_name = "LINK", requires = "urdf", help_heading = "Model")]
    pub base: Option<String>,
    /// URDF tip link.
    #[arg(long, value_name = "LINK", requires = "urdf", help_heading = "Model")]
    pub tip: Option<String>,
    /// Measured point in the tip link / last frame, `x,y,z` in metres (sets tool.x, tool.y, tool.z).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true, help_heading = "Model")]
    pub tool_point: Option<[f64; 3]>,
    /// Set a parameter before anything else, `NAME=VALUE` with an optional unit suffix
    /// (`mm`, `m`, `deg`, `rad`; none = SI), e.g. `--set base.yaw=90deg` (repeatable). Use it to
    /// give the fit a starting point, e.g. the base pose in the planes' frame.
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment, allow_hyphen_values = true, help_heading = "Model")]
    pub set: Vec<(String, f64, Option<ParamKind>)>,
    /// Free exactly the parameters matching PATTERN (`*` wildcards, repeatable), e.g.
    /// `--free 'base.*' --free '*.offset'`. Default: the model's own free set.
    #[arg(long, value_name = "PATTERN", help_heading = "Model")]
    pub free: Vec<String>,
    /// Then fix the parameters matching PATTERN (repeatable).
    #[arg(long, value_name = "PATTERN", help_heading = "Model")]
    pub fix: Vec<String>,
}

/// The URDF a model was loaded from (needed to export a calibrated URDF).
#[derive(Clone, Debug)]
pub struct UrdfSource {
    pub path: PathBuf,
    pub base: String,
    pub tip: String,
}

impl ModelArgs {
    /// The files this model is read from (for [`crate::output::Outputs::plan`]).
    pub fn inputs(&self) -> Vec<Target<'_>> {
        [("--urdf", &self.urdf), ("--model", &self.model)]
            .into_iter()
            .filter_map(|(f, p)| p.as_deref().map(|p| (f, p)))
            .collect()
    }

    /// Loads the model and applies `--tool-point`, `--free` and `--fix`.
    pub fn load(&self) -> Result<(Model, Option<UrdfSource>)> {
        let tool = self.tool_point;
        let (mut model, urdf) = if let Some(path) = &self.urdf {
            let base = self.base.clone().unwrap_or_default();
            let tip = self.tip.clone().unwrap_or_default();
            let m = load_urdf(path, &base, &tip, tool.unwrap_or([0.0; 3]))?;
            (m, Some(UrdfSource { path: path.clone(), base, tip }))
        } else if let Some(path) = &self.model {
            (load_model_file(path)?, None)
        } else {
            let m = match self.builtin {
                Some(Builtin::Puma560) => puma560(PumaOptions::default())?,
                Some(Builtin::ScaraRrp) => scara_rrp()?,
                None => return Err(planecal_core::Error::Data("no model: give --builtin, --urdf or --model".into())),
            };
            (m, None)
        };
        if let (Some(t), None) = (tool, &urdf) {
            for (name, v) in ["tool.x", "tool.y", "tool.z"].iter().zip(t) {
                model = model.with_value(name, v)?;
            }
        }
        for (name, v, unit_kind) in &self.set {
            let i = model.param_index(name)?;
            let kind = model.parameters()[i].kind;
            if unit_kind.is_some_and(|k| k != kind) {
                return Err(planecal_core::Error::Data(format!(
                    "--set {name}: `{name}` is {}, the value's unit is not",
                    if kind == ParamKind::Length { "a length (mm or m)" } else { "an angle (deg or rad)" }
                )));
            }
            model = model.with_value(name, *v)?;
        }
        if !self.free.is_empty() {
            let pats: Vec<&str> = self.free.iter().map(String::as_str).collect();
            model = model.with_free_only(&pats)?;
        }
        if !self.fix.is_empty() {
            let pats: Vec<&str> = self.fix.iter().map(String::as_str).collect();
            model = model.with_free(&pats, false)?;
        }
        Ok((model, urdf))
    }
}

/// The measurement files.
#[derive(Args, Debug, Clone)]
#[group(skip)]
pub struct DataArgs {
    /// Planes file (TOML): known planes, or estimated ones with an optional initial guess.
    #[arg(long, value_name = "FILE", help_heading = "Data")]
    pub planes: Option<PathBuf>,
    /// Touch log (CSV: `plane` + one column per joint; `# units:` line). Repeatable.
    #[arg(long = "touches", value_name = "FILE", help_heading = "Data")]
    pub touches: Vec<PathBuf>,
    /// Point log (CSV: joint columns + `x,y,z`; `# units:` line), e.g. laser-tracker readings. Repeatable.
    #[arg(long = "points", value_name = "FILE", help_heading = "Data")]
    pub points: Vec<PathBuf>,
    /// Joint conventions of the logs (TOML: per joint `sign`, `scale`, `offset`, `unit`; see
    /// docs/cli.md): q_model = sign·scale·q_log + offset, applied to every log.
    #[arg(long, value_name = "FILE", help_heading = "Data")]
    pub joints: Option<PathBuf>,
    #[command(flatten)]
    pub bag: crate::bag::BagArgs,
}

impl DataArgs {
    /// The files read (for [`crate::output::Outputs::plan`]).
    pub fn inputs(&self) -> Vec<Target<'_>> {
        let mut v: Vec<Target<'_>> = self.planes.as_deref().map(|p| ("--planes", p)).into_iter().collect();
        v.extend(self.touches.iter().map(|p| ("--touches", p.as_path())));
        v.extend(self.points.iter().map(|p| ("--points", p.as_path())));
        v.extend(self.joints.as_deref().map(|p| ("--joints", p)));
        v.extend(self.bag.bag.as_deref().map(|p| ("--bag", p)));
        v
    }

    /// Reads everything into a data set for `model`.
    pub fn load(&self, model: &Model) -> Result<LoadedData> {
        Ok(self.load_with_conventions(model)?.0)
    }

    /// [`DataArgs::load`], and the `--joints` conventions it applied (for the report).
    pub fn load_with_conventions(&self, model: &Model) -> Result<(LoadedData, Option<Conventions>)> {
        if self.touches.is_empty() && self.points.is_empty() && self.bag.bag.is_none() {
            return Err(planecal_core::Error::Data(
                "no measurements: give --touches FILE and/or --points FILE, or --bag BAG".into(),
            ));
        }
        let conventions = self.joints.as_deref().map(|p| Conventions::load(p, model)).transpose()?;
        if let Some(loaded) = self.bag.load(model, self.planes.as_deref(), conventions.as_ref())? {
            return Ok((loaded, conventions));
        }
        let loaded = load_data_with_conventions(
            model,
            self.planes.as_deref(),
            &self.touches,
            &self.points,
            conventions.as_ref(),
        )?;
        Ok((loaded, conventions))
    }
}

/// `x,y,z` → three finite numbers.
pub fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected three comma-separated numbers `x,y,z`, got `{s}`"));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        let v: f64 = p.parse().map_err(|_| format!("`{p}` is not a number"))?;
        if !v.is_finite() {
            return Err(format!("`{p}` is not finite"));
        }
        *o = v;
    }
    Ok(out)
}

/// `NAME=VALUE[unit]` → name, SI value, kind implied by the unit (if any).
pub fn parse_assignment(s: &str) -> std::result::Result<(String, f64, Option<ParamKind>), String> {
    let (name, v) = s.split_once('=').ok_or_else(|| format!("expected NAME=VALUE, got `{s}`"))?;
    let v = v.trim();
    let (num, factor, kind) = if let Some(x) = v.strip_suffix("mm") {
        (x, 1e-3, Some(ParamKind::Length))
    } else if let Some(x) = v.strip_suffix("deg") {
        (x, std::f64::consts::PI / 180.0, Some(ParamKind::Angle))
    } else if let Some(x) = v.strip_suffix("rad") {
        (x, 1.0, Some(ParamKind::Angle))
    } else if let Some(x) = v.strip_suffix('m') {
        (x, 1.0, Some(ParamKind::Length))
    } else {
        (v, 1.0, None)
    };
    let x: f64 =
        num.trim().parse().map_err(|_| format!("`{v}` is not a number with an optional unit (mm, m, deg, rad)"))?;
    if !x.is_finite() {
        return Err(format!("`{v}` is not finite"));
    }
    Ok((name.trim().to_string(), x * factor, kind))
}
