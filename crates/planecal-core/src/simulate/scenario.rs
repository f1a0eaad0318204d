//! Scenario files (TOML): robot, parameters to calibrate, planes, sampling, noise, perturbation,
//! verification and repetitions. Units are in the key names (`_mm`, `_deg`, `_urad`, `_um`).

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::sample::{NoiseShape, Sampling};
use crate::error::{Error, Result};
use crate::io::{echo, exact};
use crate::measure::Plane;
use crate::model::{self, Model, PumaRow0};

/// The built-in reference study (docs/theory.md#the-reference-study), as shipped.
pub const PAPER_STUDY: &str = include_str!("paper_study.toml");

/// The robot of a scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// `puma560` or `scara_rrp`.
    pub builtin: String,
    /// Reading of the PUMA's row 0.
    #[serde(default)]
    pub row0: PumaRow0,
    /// PUMA tool offset along joint 6 (mm).
    #[serde(default = "default_tool_d")]
    pub tool_d_mm: f64,
    /// PUMA tool offset off joint 6 (mm).
    #[serde(default = "default_tool_a")]
    pub tool_a_mm: f64,
    /// Parameters to calibrate (patterns); default: the model's own free set.
    #[serde(default)]
    pub calibrate: Option<Vec<String>>,
}

fn default_tool_d() -> f64 {
    100.0
}
fn default_tool_a() -> f64 {
    50.0
}
fn default_touches() -> usize {
    40
}

/// A plane as the study writes it: the `z = 0` plane of `Tz(h) · Rx(ax) · Ry(ay)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// Name in reports.
    pub name: String,
    /// Height h (mm).
    #[serde(default)]
    pub height_mm: f64,
    /// Tilt about x (deg).
    #[serde(default)]
    pub rx_deg: f64,
    /// Tilt about y (deg).
    #[serde(default)]
    pub ry_deg: f64,
    /// Touches on this plane.
    #[serde(default = "default_touches")]
    pub touches: usize,
    /// Estimated with the robot (unknown pose) instead of known.
    #[serde(default)]
    pub estimated: bool,
}

impl PlaneSpec {
    /// The plane in SI.
    pub fn plane(&self) -> Plane {
        Plane::from_height_and_tilts(self.height_mm * 1e-3, self.rx_deg.to_radians(), self.ry_deg.to_radians())
    }
}

/// A set-up: the calibration planes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetupSpec {
    /// Name (`I`, `II`, …).
    pub name: String,
    /// What the set-up is about, in words.
    #[serde(default)]
    pub note: String,
    /// Calibration planes.
    pub planes: Vec<PlaneSpec>,
}

/// A joint-noise type.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// Name (`I`, `II`, …).
    pub name: String,
    /// Intensity (µrad).
    pub joint_urad: f64,
    /// Shape of the distribution.
    #[serde(default)]
    pub shape: NoiseShape,
}

/// Perturbation of the calibrated parameters that makes the "actual" robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerturbationSpec {
    /// Uniform ± this on lengths (mm).
    pub length_mm: f64,
    /// Uniform ± this on angles (deg).
    pub angle_deg: f64,
}

/// Sampling of touches.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SamplingSpec {
    /// Patch size (mm × mm).
    #[serde(deserialize_with = "exact::array")]
    pub patch_mm: [f64; 2],
    /// Largest tool tilt from the normal (deg).
    pub max_tilt_deg: f64,
    /// Plane roughness, uniform ± (µm).
    pub roughness_um: f64,
    /// Draws allowed per touch.
    #[serde(default = "default_attempts")]
    pub attempts_per_touch: usize,
}

fn default_attempts() -> usize {
    40
}

/// The paper's figures to print beside ours.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperValues {
    /// Table 4: mean verification error per set-up at the first noise type (mm).
    #[serde(default)]
    pub table4_mm: BTreeMap<String, f64>,
    /// Set-ups the paper reports as diverging.
    #[serde(default)]
    pub diverges: Vec<String>,
    /// Mean verification error per noise type for the figure set-up (mm).
    #[serde(default)]
    pub noise_mm: BTreeMap<String, f64>,
    /// Range of the reported condition numbers.
    #[serde(default, deserialize_with = "exact::optional")]
    pub condition_number: Option<[f64; 2]>,
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name in reports.
    pub name: String,
    /// Repetitions (seeds) per set-up.
    pub repetitions: usize,
    /// Base seed.
    pub seed: u64,
    /// The robot.
    pub robot: RobotSpec,
    /// Perturbation.
    pub perturbation: PerturbationSpec,
    /// Sampling.
    pub sampling: SamplingSpec,
    /// Set-ups.
    pub setups: Vec<SetupSpec>,
    /// Noise types.
    pub noise: Vec<NoiseSpec>,
    /// Verification plane.
    pub verification: PlaneSpec,
    /// Total touch counts for the error-against-touches figure (empty: none).
    #[serde(default)]
    pub touch_counts: Vec<usize>,
    /// Set-up of that figure (default: the first).
    #[serde(default)]
    pub figure_setup: Option<String>,
    /// The paper's values, if this scenario reproduces it.
    #[serde(default)]
    pub paper: Option<PaperValues>,
    /// Where the scenario was read from and its text, to point errors at lines.
    #[serde(skip)]
    pub origin: Option<(std::path::PathBuf, String)>,
}

/// The index and name of the first name that repeats an earlier one.
fn first_repeat<'a>(names: impl Iterator<Item = &'a str>) -> Option<(usize, &'a str)> {
    let mut seen = std::collections::HashSet::new();
    names.enumerate().find(|(_, n)| !seen.insert(*n))
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].bytes().filter(|&b| b == b'\n').count() + 1
}

impl Scenario {
    /// Parses a scenario; errors name `source`, the line and the key.
    pub fn from_toml(text: &str, source: &Path) -> Result<Scenario> {
        let mut scenario: Scenario = toml::from_str(text).map_err(|e| {
            let line = e.span().map_or(0, |s| line_of(text, s.start));
            let msg = crate::io::cut(e.message(), crate::io::MESSAGE_CHARS);
            let field = msg.split('`').nth(1).unwrap_or("").to_string();
            Error::Input { path: source.into(), line, field, message: msg }
        })?;
        scenario.validate(text, source)?;
        scenario.origin = Some((source.into(), text.into()));
        Ok(scenario)
    }

    /// An input error about plane `plane` of set-up `setup` (`None`: the verification plane),
    /// pointing at its line in the scenario file.
    pub(crate) fn plane_error(&self, setup: Option<usize>, plane: &str, message: String) -> Error {
        let Some((path, text)) = &self.origin else { return Error::Data(message) };
        let from = match setup {
            Some(si) => text.match_indices("[[setups]]").nth(si).map_or(0, |(at, _)| at),
            None => text.find("[verification]").unwrap_or(0),
        };
        let needle = format!("name = \"{plane}\"");
        let at = text[from..].find(&needle).map(|i| from + i);
        let (line, field) = match setup {
            Some(si) => (at.map_or(0, |a| line_of(text, a)), format!("setups[{si}].planes.{plane}")),
            None => (at.map_or(0, |a| line_of(text, a)), "verification".to_string()),
        };
        Error::Input { path: path.clone(), line, field, message }
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.into(), source })?;
        Scenario::from_toml(&text, path)
    }

    fn validate(&self, text: &str, source: &Path) -> Result<()> {
        let bad = |key: &str, message: String| {
            let line = text.find(key).map_or(0, |at| line_of(text, at));
            Err(Error::Input { path: source.into(), line, field: key.into(), message })
        };
        if self.repetitions == 0 {
            return bad("repetitions", "must be at least 1".into());
        }
        for n in &self.noise {
            if !(n.joint_urad.is_finite() && n.joint_urad >= 0.0 && n.joint_urad < 1e5) {
                return bad(
                    "joint_urad",
                    format!(
                        "noise type {}: {} µrad is not a possible joint noise (0 ≤ noise < 0.1 rad)",
                        n.name, n.joint_urad
                    ),
                );
            }
        }
        let s = &self.sampling;
        if !(s.roughness_um.is_finite() && s.roughness_um >= 0.0) {
            return bad("roughness_um", format!("{} µm is not a possible roughness", s.roughness_um));
        }
        if !(s.max_tilt_deg.is_finite() && (0.0..90.0).contains(&s.max_tilt_deg)) {
            return bad("max_tilt_deg", format!("{} deg must lie in [0, 90)", s.max_tilt_deg));
        }
        if !s.patch_mm.iter().all(|x| x.is_finite() && *x >= 0.0) {
            return bad("patch_mm", "patch sizes must be finite and ≥ 0".into());
        }
        let p = &self.perturbation;
        if !(p.length_mm.is_finite() && p.angle_deg.is_finite() && p.length_mm >= 0.0 && p.angle_deg >= 0.0) {
            return bad("length_mm", "perturbation sizes must be finite and ≥ 0".into());
        }
        if self.setups.is_empty() {
            return bad("setups", "at least one set-up is needed".into());
        }
        if self.noise.is_empty() {
            return bad("noise", "at least one noise type is needed".into());
        }
        // Results are keyed by these names: two alike would merge two cells into one.
        if let Some((k, name)) = first_repeat(self.setups.iter().map(|s| s.name.as_str())) {
            let line = text.match_indices("[[setups]]").nth(k).map_or(0, |(at, _)| line_of(text, at));
            return Err(Error::Input {
                path: source.into(),
                line,
                field: format!("setups[{k}].name"),
                message: format!("two set-ups are named `{}`; give each its own name", echo(name)),
            });
        }
        if let Some((k, name)) = first_repeat(self.noise.iter().map(|n| n.name.as_str())) {
            let line = text.match_indices("[[noise]]").nth(k).map_or(0, |(at, _)| line_of(text, at));
            return Err(Error::Input {
                path: source.into(),
                line,
                field: format!("noise[{k}].name"),
                message: format!("two noise types are named `{}`; give each its own name", echo(name)),
            });
        }
        for (si, setup) in self.setups.iter().enumerate() {
            if let Some((_, name)) = first_repeat(setup.planes.iter().map(|p| p.name.as_str())) {
                return Err(self.located(text, source).plane_error(
                    Some(si),
                    name,
                    format!("set-up {} has two planes named `{}`", echo(&setup.name), echo(name)),
                ));
            }
        }
        if self.verification.touches == 0 {
            return bad(
                "touches",
                "the verification plane needs at least one touch (with none, every run would pass with an error of 0)"
                    .into(),
            );
        }
        for setup in &self.setups {
            if setup.planes.is_empty() {
                return bad("planes", format!("set-up {} has no plane", setup.name));
            }
            for pl in &setup.planes {
                if ![pl.height_mm, pl.rx_deg, pl.ry_deg].iter().all(|x| x.is_finite()) {
                    return bad(
                        "height_mm",
                        format!("plane {} of set-up {} has a non-finite pose", pl.name, setup.name),
                    );
                }
            }
        }
        if let Some(f) = &self.figure_setup
            && !self.setups.iter().any(|s| &s.name == f)
        {
            return bad("figure_setup", format!("no set-up is named `{f}`"));
        }
        let max_touches: usize =
            self.setups.iter().map(|s| s.planes.iter().map(|p| p.touches).sum::<usize>()).min().unwrap_or(0);
        if let Some(&n) = self.touch_counts.iter().find(|&&n| n > max_touches || n == 0) {
            return bad("touch_counts", format!("{n} touches requested, the set-ups have at most {max_touches}"));
        }
        self.model()?;
        Ok(())
    }

    /// A view of `self` that points errors into `text` (before `origin` is set).
    fn located(&self, text: &str, source: &Path) -> Scenario {
        Scenario { origin: Some((source.into(), text.into())), ..self.clone() }
    }

    /// The nominal model with the parameters to calibrate set free.
    pub fn model(&self) -> Result<Model> {
        let r = &self.robot;
        let m = match r.builtin.as_str() {
            "puma560" => model::puma560(model::PumaOptions {
                row0: r.row0,
                tool_d: r.tool_d_mm * 1e-3,
                tool_a: r.tool_a_mm * 1e-3,
            })?,
            "scara_rrp" => model::scara_rrp()?,
            other => return Err(Error::Data(format!("unknown built-in robot `{other}` (known: puma560, scara_rrp)"))),
        };
        if let Some(pats) = &r.calibrate {
            let pats: Vec<&str> = pats.iter().map(String::as_str).collect();
            return m.with_free_only(&pats);
        }
        Ok(m)
    }

    /// Sampling settings in SI.
    pub fn sampling(&self) -> Sampling {
        let s = &self.sampling;
        Sampling {
            patch: [s.patch_mm[0] * 1e-3, s.patch_mm[1] * 1e-3],
            max_tilt: s.max_tilt_deg.to_radians(),
            constrain_axis: true,
            attempts_per_touch: s.attempts_per_touch,
            roughness: s.roughness_um * 1e-6,
        }
    }
}
