//! The options of a plan: one type for the plan TOML file, the CLI and Python (like
//! `FitOptions`), checked once by [`PlanOptions::validate`].

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::simulate::Sampling;

/// What the selection optimises.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// I-optimal: the mean predicted tool-point variance over the task region (what a user asks
    /// about: the error where the robot will work).
    #[default]
    IOptimal,
    /// D-optimal: the log determinant of the information on the identifiable set (the volume of
    /// the parameters' confidence ellipsoid; FIGAROH's criterion).
    DOptimal,
}

impl crate::named::Named for Criterion {
    const WHAT: &'static str = "criterion";
    const ALL: &'static [Self] = &[Criterion::IOptimal, Criterion::DOptimal];

    fn as_str(self) -> &'static str {
        match self {
            Criterion::IOptimal => "i_optimal",
            Criterion::DOptimal => "d_optimal",
        }
    }

    /// The CLI's and the literature's short spellings.
    fn aliases(self) -> &'static [&'static str] {
        match self {
            Criterion::IOptimal => &["i-optimal", "i"],
            Criterion::DOptimal => &["d-optimal", "d"],
        }
    }
}
crate::named::named_str!(Criterion);

/// Where the predicted tool-point error is averaged (and, for the I-optimal criterion, minimised).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskRegion {
    /// `samples` joint configurations drawn uniformly within the joint limits (±π for an
    /// unlimited revolute joint), from the plan's seed.
    Workspace {
        /// Number of configurations.
        samples: usize,
    },
    /// Joint configurations given by the user (SI: rad, m), each within the limits.
    Joints(Vec<Vec<f64>>),
    /// Tool points given by the user (m), each reached by IK (the tool axis left free).
    Points(Vec<[f64; 3]>),
}

/// Task configurations sampled by default: the predicted error's spread over the PUMA's
/// workspace is about 20 % of its mean, so the mean over 400 samples carries a sampling error of
/// about 1 %.
pub const DEFAULT_TASK_SAMPLES: usize = 400;

impl Default for TaskRegion {
    fn default() -> Self {
        TaskRegion::Workspace { samples: DEFAULT_TASK_SAMPLES }
    }
}

/// Settings of a plan. Units are SI (rad, m) like every option type of the core; the CLI reads
/// them from a TOML file in the same units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanOptions {
    /// Touches to select, all planes together.
    pub budget: usize,
    /// Candidate touches drawn per plane (before IK rejections).
    pub pool: usize,
    /// What the selection optimises.
    pub criterion: Criterion,
    /// Joint reading noise σ (rad; the standard deviation, whatever its shape).
    pub noise: f64,
    /// Plane roughness: uniform ± this along the normal (m).
    pub roughness: f64,
    /// Where touches are drawn and how the tool may tilt (`patch`, `max_tilt`, `constrain_axis`).
    /// A plan reads only these three: the candidates are targets on the plane (the roughness of
    /// the noise model is [`PlanOptions::roughness`]) and each is drawn once.
    pub sampling: Sampling,
    /// Singularity margin: a candidate pose whose constrained joint Jacobian has a smallest
    /// singular value below this is rejected (m for position rows, rad for axis rows).
    pub min_singular_value: f64,
    /// Where the predicted error is averaged.
    pub task: TaskRegion,
    /// Exchange runs from random starts, after the one from the greedy start.
    pub restarts: usize,
    /// Seed of every random draw (pool, task region, starts, the random comparison).
    pub seed: u64,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            budget: 60,
            pool: 1000,
            criterion: Criterion::IOptimal,
            noise: 50e-6,
            roughness: 10e-6,
            sampling: Sampling::default(),
            min_singular_value: crate::ik::IkOptions::default().min_singular_value,
            task: TaskRegion::default(),
            restarts: 8,
            seed: 0,
        }
    }
}

impl PlanOptions {
    /// Refuses options that cannot give a plan or would switch a rule off silently: a zero
    /// budget, pool or task sample count, a NaN or negative noise, roughness or singularity
    /// margin, and a patch or tilt that is not a finite non-negative size. Every front calls it,
    /// and so does [`super::plan`].
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, v: String, rule: &str| {
            Err(Error::Data(format!("invalid plan option `{field}` = {v}: it must be {rule}")))
        };
        if self.budget == 0 {
            return bad("budget", "0".into(), "at least 1 touch");
        }
        if self.pool == 0 {
            return bad("pool", "0".into(), "at least 1 candidate per plane");
        }
        for (field, v, unit) in [
            ("noise", self.noise, "rad"),
            ("roughness", self.roughness, "m"),
            ("min_singular_value", self.min_singular_value, "m or rad"),
            ("sampling.max_tilt", self.sampling.max_tilt, "rad"),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v.to_string(), &format!("a finite number ≥ 0 ({unit})"));
            }
        }
        if self.noise == 0.0 && self.roughness == 0.0 {
            return bad(
                "noise",
                "0".into(),
                "positive when the roughness is 0 (noise-free touches have no variance to plan for)",
            );
        }
        for (i, p) in self.sampling.patch.iter().enumerate() {
            if !(p.is_finite() && *p >= 0.0) {
                return bad(&format!("sampling.patch[{i}]"), p.to_string(), "a finite size ≥ 0 (m)");
            }
        }
        match &self.task {
            TaskRegion::Workspace { samples: 0 } => bad("task.workspace.samples", "0".into(), "at least 1"),
            TaskRegion::Joints(q) if q.is_empty() => bad("task.joints", "[]".into(), "at least one configuration"),
            TaskRegion::Points(p) if p.is_empty() => bad("task.points", "[]".into(), "at least one point"),
            _ => Ok(()),
        }
    }

    /// Variance of one touch's residual: the joint noise through the touch's joint Jacobian
    /// along the normal (`σ²‖nᵀJ_q‖²`), plus the roughness (uniform ±r: `r²/3`).
    pub(crate) fn touch_variance(&self, normal_joint_row_norm2: f64) -> f64 {
        self.noise * self.noise * normal_joint_row_norm2 + self.roughness * self.roughness / 3.0
    }
}

impl PlanOptions {
    /// Options from a plan TOML text (the fields of [`PlanOptions`], SI units; every field
    /// optional), checked by [`PlanOptions::validate`]; `source` names the text in errors, which
    /// give its line and key.
    pub fn from_toml_str(text: &str, source: impl AsRef<std::path::Path>) -> Result<PlanOptions> {
        use crate::io::planes::key_at_line;
        use crate::io::{MESSAGE_CHARS, cut, input_err, line_of_offset};
        let path = source.as_ref();
        let options: PlanOptions = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(0, |s| line_of_offset(text, s.start));
            let field = key_at_line(text, line).unwrap_or_else(|| "toml".into());
            input_err(path, line, field, cut(e.message().trim(), MESSAGE_CHARS))
        })?;
        options.validate().map_err(|e| match e {
            Error::Data(message) => {
                // The message names the field (`sampling.max_tilt`); its key is the last part.
                let field = message.split('`').nth(1).unwrap_or("options").to_string();
                let key = field.rsplit('.').next().unwrap_or(&field);
                let line = text
                    .lines()
                    .position(|l| l.trim_start().strip_prefix(key).is_some_and(|r| r.trim_start().starts_with('=')))
                    .map_or(0, |i| i + 1);
                input_err(path, line, field, message)
            }
            other => other,
        })?;
        Ok(options)
    }

    /// [`PlanOptions::from_toml_str`] of a file.
    pub fn load(path: &std::path::Path) -> Result<PlanOptions> {
        Self::from_toml_str(&crate::io::read_text(path)?, path)
    }
}
