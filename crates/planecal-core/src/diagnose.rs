//! Diagnosis before the fit: does the log follow the model's joint conventions?
//!
//! A log recorded in another convention than the model's (a joint turning the other way, a zero
//! 90° away, a column in degrees declared radians) cannot be calibrated: the errors it makes are
//! metres, not millimetres, and a fit either diverges or "converges" to nonsense. Each cheap
//! hypothesis is tested by re-reading the joint values under it and scoring the residual RMS
//! after the best **base registration** ([`register_base`]: only `base.*` free, the planes and
//! the rest of the model as given). The base registration is there because a log's frame is
//! rarely the model's: what a rigid motion of the base explains is not a convention error.
//!
//! **Rule.** A hypothesis is reported as a finding only when its RMS is at most
//! 1/[`FINDING_FACTOR`] of the RMS of the log as declared, lower by at least
//! [`FINDING_MIN_DROP`], and at most 1/[`FINDING_FACTOR`] of every other hypothesis's (else it is
//! *ambiguous* and nothing is named). A hypothesis is never applied: the finding carries the
//! conventions-file line that would declare it, for the user to add.
//!
//! **Equivalent hypotheses.** Some pairs re-read the log into the same data up to a rigid motion
//! (on an arm whose second joint sits on the first joint's axis, `q_1` reversed and `q_2` + 180°
//! differ only by a half turn of the base): they give the same RMS within [`ABSORBED_RELATIVE`].
//! The first of them in test order (joint order; reversal, then offsets, then units) is named and
//! the others are listed as equivalent — either declaration gives the same calibration.
//!
//! **Plausible units only.** Re-reading a column as degrees divides it by 57: tested on a log
//! that is in radians, it shrinks the motion until every touch sits near one point, which any
//! base registration fits. A unit hypothesis is therefore tested only when the declared values
//! cannot be in the declared unit: an angle beyond a full turn, a length beyond
//! [`PLAUSIBLE_LENGTH`] or beyond the joint's limits.
//!
//! **Indistinguishable hypotheses.** A zero offset of the first joint is a rotation of the whole
//! arm about that joint's axis — a rigid motion, which the base registration absorbs exactly,
//! whatever the data; it is listed as indistinguishable without a fit. Any other hypothesis whose
//! RMS equals the declared one within [`ABSORBED_RELATIVE`] (e.g. every hypothesis on a last
//! joint whose axis passes through the tool point) is listed as indistinguishable too.

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::identify::{FitOptions, ResidualStats};
use crate::io::conventions::{ColumnUnit, JointConvention};
use crate::measure::{DataSet, Plane, PlaneEntry};
use crate::model::{JointType, Model};
use crate::register::register_base;

/// A finding must lower the residual RMS at least this many times (against the declared log and
/// against every other hypothesis): a convention error changes the residuals by orders of
/// magnitude, a calibration error by less than this.
pub const FINDING_FACTOR: f64 = 3.0;
/// …and by at least this much (m): below a millimetre a better RMS is what a calibration fixes.
pub const FINDING_MIN_DROP: f64 = 1e-3;
/// Relative RMS difference below which a hypothesis is absorbed (indistinguishable from the log
/// as declared): the LM tolerances reach well below 1 %.
pub const ABSORBED_RELATIVE: f64 = 0.01;
/// Absolute part of the absorbed test (m): RMS values this close are the same fit.
const ABSORBED_ABSOLUTE: f64 = 1e-6;
/// Largest length (m) a joint reading or a measured point can plausibly have in metres: a
/// reading beyond it is millimetres declared metres.
pub const PLAUSIBLE_LENGTH: f64 = 10.0;
/// Largest angle (rad) a joint reading can plausibly have in radians: one full turn (2π) — the
/// widest limits of common arms; a reading beyond it is degrees declared radians.
pub const PLAUSIBLE_ANGLE: f64 = std::f64::consts::TAU;
/// The zero offsets tried: a frame convention differs from another by quarter turns.
const ZERO_OFFSETS_DEG: [f64; 3] = [90.0, -90.0, 180.0];
/// Readings scored per hypothesis (a spread sample beyond this): a convention error moves the
/// residuals by millimetres to metres, which a few thousand readings resolve as well as a
/// million, and every hypothesis costs a base registration over them (a full diagnosis of a
/// 10⁶-touch log takes far longer than its fit: docs/benchmarks.md).
pub const DIAGNOSIS_READINGS: usize = 2000;
/// Touches of each plane always kept in the sample, so that an estimated plane keeps enough
/// touches for its guess to be refitted under each hypothesis.
const SAMPLE_MIN_PER_PLANE: usize = 20;

/// One cheap hypothesis about the log's conventions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Hypothesis {
    /// The joint turns (or slides) the other way: `q_model = −q_log`.
    Reversed {
        /// The joint's name.
        joint: String,
    },
    /// The model's zero is `offset` (rad or m) away: `q_model = q_log + offset`.
    ZeroOffset {
        /// The joint's name.
        joint: String,
        /// The shift of the zero (rad or m).
        offset: f64,
    },
    /// The column is in degrees but was read as radians (`None`: every revolute column).
    DegreesDeclaredRadians {
        /// The joint's name, `None` for every revolute column.
        joint: Option<String>,
    },
    /// The column is in millimetres but was read as metres (`None`: every prismatic column).
    MillimetresDeclaredMetres {
        /// The joint's name, `None` for every prismatic column.
        joint: Option<String>,
    },
    /// The point log's `x, y, z` are in millimetres but were read as metres.
    PointsMillimetresDeclaredMetres,
}

/// How a hypothesis maps a logged joint value to the model's.
type JointMap = Box<dyn Fn(f64) -> f64>;

impl Hypothesis {
    /// In words, e.g. "`q_1` reversed".
    pub fn describe(&self) -> String {
        match self {
            Hypothesis::Reversed { joint } => format!("`{joint}` reversed (the log turns the other way)"),
            Hypothesis::ZeroOffset { joint, offset } => {
                format!("`{joint}` zero offset {:+} deg", (offset.to_degrees() * 1e6).round() / 1e6)
            }
            Hypothesis::DegreesDeclaredRadians { joint: Some(j) } => format!("`{j}` logged in degrees, declared rad"),
            Hypothesis::DegreesDeclaredRadians { joint: None } => {
                "every angle column logged in degrees, declared rad".into()
            }
            Hypothesis::MillimetresDeclaredMetres { joint: Some(j) } => format!("`{j}` logged in mm, declared m"),
            Hypothesis::MillimetresDeclaredMetres { joint: None } => {
                "every prismatic column logged in mm, declared m".into()
            }
            Hypothesis::PointsMillimetresDeclaredMetres => "the points' x, y, z logged in mm, declared m".into(),
        }
    }

    /// The conventions-file lines that declare this hypothesis (for a log declared in SI units);
    /// empty for the points' unit, which the log's `# units:` line declares.
    pub fn declaration(&self, model: &Model) -> Vec<String> {
        let prismatic = |j: &str| model.joints().iter().any(|x| x.name == j && x.kind == JointType::Prismatic);
        let with = |joint: &str, f: &dyn Fn(&mut JointConvention)| {
            let mut c = JointConvention::identity(joint, prismatic(joint));
            f(&mut c);
            c.to_string()
        };
        let unit_lines = |kind: JointType, unit: ColumnUnit| -> Vec<String> {
            model.joints().iter().filter(|j| j.kind == kind).map(|j| with(&j.name, &|c| c.unit = Some(unit))).collect()
        };
        match self {
            Hypothesis::Reversed { joint } => vec![with(joint, &|c| c.sign = -1.0)],
            Hypothesis::ZeroOffset { joint, offset } => vec![with(joint, &|c| c.offset = *offset)],
            Hypothesis::DegreesDeclaredRadians { joint: Some(j) } => vec![with(j, &|c| c.unit = Some(ColumnUnit::Deg))],
            Hypothesis::DegreesDeclaredRadians { joint: None } => unit_lines(JointType::Revolute, ColumnUnit::Deg),
            Hypothesis::MillimetresDeclaredMetres { joint: Some(j) } => {
                vec![with(j, &|c| c.unit = Some(ColumnUnit::Mm))]
            }
            Hypothesis::MillimetresDeclaredMetres { joint: None } => unit_lines(JointType::Prismatic, ColumnUnit::Mm),
            Hypothesis::PointsMillimetresDeclaredMetres => vec![],
        }
    }

    /// The log re-read under this hypothesis.
    pub fn apply(&self, model: &Model, data: &DataSet) -> DataSet {
        let index = |j: &str| model.joints().iter().position(|x| x.name == j);
        let of_kind =
            |k: JointType| -> Vec<usize> { (0..model.n_joints()).filter(|&j| model.joints()[j].kind == k).collect() };
        let (joints, map, points_scale): (Vec<usize>, JointMap, f64) = match self {
            Hypothesis::Reversed { joint } => (index(joint).into_iter().collect(), Box::new(|q| -q), 1.0),
            Hypothesis::ZeroOffset { joint, offset } => {
                let o = *offset;
                (index(joint).into_iter().collect(), Box::new(move |q| q + o), 1.0)
            }
            Hypothesis::DegreesDeclaredRadians { joint } => {
                let js =
                    joint.as_deref().map_or_else(|| of_kind(JointType::Revolute), |j| index(j).into_iter().collect());
                (js, Box::new(|q: f64| q.to_radians()), 1.0)
            }
            Hypothesis::MillimetresDeclaredMetres { joint } => {
                let js =
                    joint.as_deref().map_or_else(|| of_kind(JointType::Prismatic), |j| index(j).into_iter().collect());
                (js, Box::new(|q| q * 1e-3), 1.0)
            }
            Hypothesis::PointsMillimetresDeclaredMetres => (vec![], Box::new(|q| q), 1e-3),
        };
        let reread = |q: &[f64]| -> Vec<f64> {
            let mut q = q.to_vec();
            for &j in &joints {
                q[j] = map(q[j]);
            }
            q
        };
        let mut out = DataSet::new(data.n_joints(), data.planes().to_vec());
        out.copy_gauges_from(data);
        for i in 0..data.n_touches() {
            let (s, q) = data.touch(i);
            out.add_touch(s, &reread(q)).expect("same planes, finite joints");
        }
        for i in 0..data.n_points() {
            let (q, p) = data.point(i);
            out.add_point(&reread(q), p * points_scale).expect("finite joints and point");
        }
        out
    }
}

/// The cheap hypotheses for `model` and `data`: per joint reversed and ±90°/180° zero offsets;
/// per revolute column (and all of them) degrees declared rad; per prismatic column (and all)
/// mm declared m; the points' unit when there are points.
pub fn hypotheses(model: &Model, data: &DataSet) -> Vec<Hypothesis> {
    hypotheses_and_skipped(model, data).0
}

/// Largest |reading| of joint `j` in the data, and whether any reading is outside its limits.
fn joint_range(data: &DataSet, j: usize, limits: (f64, f64)) -> (f64, bool) {
    let readings =
        (0..data.n_touches()).map(|i| data.touch(i).1[j]).chain((0..data.n_points()).map(|i| data.point(i).0[j]));
    readings.fold((0.0, false), |(m, out), v| (f64::max(m, v.abs()), out || v < limits.0 || v > limits.1))
}

/// [`hypotheses`], and the unit hypotheses left out as implausible (in words).
fn hypotheses_and_skipped(model: &Model, data: &DataSet) -> (Vec<Hypothesis>, Vec<String>) {
    let mut out = vec![];
    let mut skipped = vec![];
    let (mut revolute, mut prismatic) = (0, 0);
    for (k, j) in model.joints().iter().enumerate() {
        let (largest, outside) = joint_range(data, k, j.limits);
        let joint = j.name.clone();
        out.push(Hypothesis::Reversed { joint: joint.clone() });
        let offsets: Vec<f64> = match j.kind {
            JointType::Prismatic => vec![],
            _ => ZERO_OFFSETS_DEG.iter().map(|d| d.to_radians()).collect(),
        };
        for offset in offsets {
            out.push(Hypothesis::ZeroOffset { joint: joint.clone(), offset });
        }
        let (h, plausible) = match j.kind {
            JointType::Prismatic => {
                (Hypothesis::MillimetresDeclaredMetres { joint: Some(joint) }, largest > PLAUSIBLE_LENGTH || outside)
            }
            _ => (Hypothesis::DegreesDeclaredRadians { joint: Some(joint) }, largest > PLAUSIBLE_ANGLE),
        };
        if plausible {
            match j.kind {
                JointType::Prismatic => prismatic += 1,
                _ => revolute += 1,
            }
            out.push(h);
        } else {
            skipped.push(format!("{}: the readings are plausible as declared", h.describe()));
        }
    }
    if revolute > 1 {
        out.push(Hypothesis::DegreesDeclaredRadians { joint: None });
    }
    if prismatic > 1 {
        out.push(Hypothesis::MillimetresDeclaredMetres { joint: None });
    }
    let largest_point = (0..data.n_points()).map(|i| data.point(i).1.amax()).fold(0.0, f64::max);
    if largest_point > PLAUSIBLE_LENGTH {
        out.push(Hypothesis::PointsMillimetresDeclaredMetres);
    } else if data.n_points() > 0 {
        skipped.push(format!(
            "{}: the points are plausible as declared",
            Hypothesis::PointsMillimetresDeclaredMetres.describe()
        ));
    }
    (out, skipped)
}

/// What the test of one hypothesis found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// It explains the data far better than the log as declared and every other hypothesis.
    Finding,
    /// It passes the rule against the declared log, but another hypothesis explains the data
    /// about as well: nothing is named.
    Ambiguous,
    /// The base registration (or the tool) absorbs it: the data cannot tell.
    Indistinguishable,
    /// It explains the data exactly as well as the finding (the same data up to a rigid motion).
    Equivalent,
    /// It does not explain the data better.
    Rejected,
}

/// One tested hypothesis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trial {
    /// The hypothesis.
    pub hypothesis: Hypothesis,
    /// In words.
    pub description: String,
    /// Residual RMS after the base registration (m); `None` when absorbed without a fit.
    pub rms: Option<f64>,
    /// Per plane (and points) after the registration.
    pub residuals: Vec<ResidualStats>,
    /// The verdict.
    pub verdict: Verdict,
    /// Why, in words (e.g. what absorbs it).
    pub reason: String,
    /// The conventions-file lines that would declare it.
    pub declaration: Vec<String>,
}

/// The diagnosis of a log's conventions.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnosis {
    /// The rule, in words.
    pub rule: String,
    /// Readings (touches and points) the hypotheses were scored on: all of them, or a spread
    /// sample of a large log.
    pub readings: usize,
    /// Residual RMS of the log as declared after the base registration (m).
    pub declared_rms: f64,
    /// Per plane (and points), the log as declared.
    pub declared_residuals: Vec<ResidualStats>,
    /// Every hypothesis tested, in test order.
    pub trials: Vec<Trial>,
    /// Index into `trials` of the finding, if one passed the rule.
    pub finding: Option<usize>,
    /// Unit hypotheses not tested because the declared values are plausible in the declared unit.
    pub not_tested: Vec<String>,
}

impl Diagnosis {
    /// The finding, if any.
    pub fn finding(&self) -> Option<&Trial> {
        self.finding.map(|i| &self.trials[i])
    }

    /// The trials with the given verdict.
    pub fn with_verdict(&self, v: Verdict) -> impl Iterator<Item = &Trial> {
        self.trials.iter().filter(move |t| t.verdict == v)
    }
}

/// The rule in words (printed in every report).
pub(crate) fn rule_text() -> String {
    format!(
        "a hypothesis is named only when, after the best base registration, its residual RMS is ≤ 1/{FINDING_FACTOR} of the log as declared, lower by ≥ {} mm, and ≤ 1/{FINDING_FACTOR} of every other hypothesis's; nothing is applied",
        FINDING_MIN_DROP * 1e3
    )
}

/// Overall RMS of residual statistics (touch distances and point error norms together).
pub(crate) fn overall_rms(stats: &[ResidualStats]) -> f64 {
    let n: usize = stats.iter().map(|s| s.count).sum();
    if n == 0 {
        return 0.0;
    }
    (stats.iter().map(|s| s.count as f64 * s.rms * s.rms).sum::<f64>() / n as f64).sqrt()
}

/// Run-away limits of the registration: far beyond any robot cell (a log's frame may be metres
/// and turns away from the model's), yet finite, as `FitOptions::validate` demands of a guard.
const REGISTRATION_MAX_LENGTH_CHANGE: f64 = 1e3;
const REGISTRATION_MAX_ANGLE_CHANGE: f64 = 1e3;

/// Residuals after the best base registration of `data` with `model` (only `base.*` free,
/// practically no run-away limit).
fn registered(model: &Model, data: &DataSet) -> Result<Vec<ResidualStats>> {
    let mut options = FitOptions::default();
    options.lm.max_length_change = REGISTRATION_MAX_LENGTH_CHANGE;
    options.lm.max_angle_change = REGISTRATION_MAX_ANGLE_CHANGE;
    let data = with_fresh_plane_guesses(model, data);
    Ok(register_base(model, &data, &options)?.residuals_after)
}

/// An estimated plane's initial guess from the log as declared is no guess for the log re-read
/// under a hypothesis: each is re-fitted through its touches (kept when that is impossible).
/// Gauge blocks are let go: under a wrong hypothesis their faces are not parallel, and the
/// registration that scores it needs no length reference.
fn with_fresh_plane_guesses(model: &Model, data: &DataSet) -> DataSet {
    if !data.planes().iter().any(|p| p.estimated) {
        return data.clone();
    }
    let planes: Vec<PlaneEntry> = data
        .planes()
        .iter()
        .enumerate()
        .map(|(s, p)| {
            if !p.estimated {
                return p.clone();
            }
            let tips: Vec<_> = (0..data.n_touches())
                .filter(|&i| data.touch(i).0 == s)
                .filter_map(|i| {
                    crate::kinematics::tool_pose(model, model.values(), data.touch(i).1).map(|p| p.translation).ok()
                })
                .collect();
            let plane: Plane = Plane::fit(&tips).map_or(p.plane, |(fit, _)| fit);
            PlaneEntry { plane, ..p.clone() }
        })
        .collect();
    let mut out = data.clone();
    out.drop_gauges();
    out.set_planes(planes).expect("same number of planes");
    out
}

/// Every k-th touch of each plane (its first [`SAMPLE_MIN_PER_PLANE`] always) and every k-th
/// point, with k chosen so that about [`DIAGNOSIS_READINGS`] readings remain; `data` itself when
/// it is no larger.
fn spread_sample(data: &DataSet) -> std::borrow::Cow<'_, DataSet> {
    let n = data.n_touches() + data.n_points();
    if n <= DIAGNOSIS_READINGS {
        return std::borrow::Cow::Borrowed(data);
    }
    let step = n.div_ceil(DIAGNOSIS_READINGS);
    let mut out = DataSet::new(data.n_joints(), data.planes().to_vec());
    let mut seen = vec![0usize; data.planes().len()];
    for i in 0..data.n_touches() {
        let (s, q) = data.touch(i);
        if seen[s] < SAMPLE_MIN_PER_PLANE || seen[s].is_multiple_of(step) {
            out.add_touch(s, q).expect("a touch of a valid data set");
        }
        seen[s] += 1;
    }
    for i in (0..data.n_points()).step_by(step) {
        let (q, p) = data.point(i);
        out.add_point(q, p).expect("a point of a valid data set");
    }
    std::borrow::Cow::Owned(out)
}

/// Tests every cheap hypothesis on `data` (see the [module docs](self) for the rule), scored on
/// a spread sample of at most about [`DIAGNOSIS_READINGS`] readings.
pub fn diagnose(model: &Model, data: &DataSet) -> Result<Diagnosis> {
    // Which unit hypotheses are plausible is read off every reading; the scores off the sample.
    let (hypotheses, not_tested) = hypotheses_and_skipped(model, data);
    let sample = spread_sample(data);
    let data = sample.as_ref();
    let declared_residuals = registered(model, data)?;
    let declared_rms = overall_rms(&declared_residuals);
    let first_joint = model.joints().first().map(|j| j.name.clone());
    let mut trials = vec![];
    for h in hypotheses {
        let declaration = h.declaration(model);
        let description = h.describe();
        if matches!(&h, Hypothesis::ZeroOffset { joint, .. } if Some(joint) == first_joint.as_ref()) {
            trials.push(Trial {
                hypothesis: h,
                description,
                rms: None,
                residuals: vec![],
                verdict: Verdict::Indistinguishable,
                reason: "a zero offset of the first joint turns the whole arm about that joint's axis: the base registration absorbs it exactly".into(),
                declaration,
            });
            continue;
        }
        let residuals = registered(model, &h.apply(model, data))?;
        let rms = overall_rms(&residuals);
        let absorbed = (rms - declared_rms).abs() <= ABSORBED_RELATIVE * declared_rms + ABSORBED_ABSOLUTE;
        let (verdict, reason) = if absorbed {
            (
                Verdict::Indistinguishable,
                format!(
                    "the residual RMS is the same as the log's as declared ({} mm): the base registration or the tool absorbs it",
                    fmt_mm(rms)
                ),
            )
        } else if rms * FINDING_FACTOR <= declared_rms && declared_rms - rms >= FINDING_MIN_DROP {
            (Verdict::Ambiguous, String::new())
        } else {
            (Verdict::Rejected, format!("{} mm against {} mm as declared", fmt_mm(rms), fmt_mm(declared_rms)))
        };
        trials.push(Trial { hypothesis: h, description, rms: Some(rms), residuals, verdict, reason, declaration });
    }
    let finding = decide(&mut trials, declared_rms);
    Ok(Diagnosis {
        rule: rule_text(),
        readings: data.n_touches() + data.n_points(),
        declared_rms,
        declared_residuals,
        trials,
        finding,
        not_tested,
    })
}

/// Among the trials that pass the rule against the declared log (marked `Ambiguous` so far),
/// names the best — the first in test order among those equivalent to it — when it also beats
/// every other, non-equivalent hypothesis by the factor.
fn decide(trials: &mut [Trial], declared_rms: f64) -> Option<usize> {
    let rms = |t: &Trial| t.rms.unwrap_or(f64::INFINITY);
    let best = (0..trials.len())
        .filter(|&i| trials[i].verdict == Verdict::Ambiguous)
        .min_by(|&a, &b| rms(&trials[a]).total_cmp(&rms(&trials[b])))?;
    let best_rms = rms(&trials[best]);
    let same = |r: f64| (r - best_rms).abs() <= ABSORBED_RELATIVE * best_rms + ABSORBED_ABSOLUTE;
    let class: Vec<usize> =
        (0..trials.len()).filter(|&i| trials[i].verdict == Verdict::Ambiguous && same(rms(&trials[i]))).collect();
    let named = class[0];
    let runner_up = (0..trials.len())
        .filter(|&i| !class.contains(&i) && trials[i].verdict != Verdict::Indistinguishable)
        .min_by(|&a, &b| rms(&trials[a]).total_cmp(&rms(&trials[b])));
    let clear = runner_up.is_none_or(|i| rms(&trials[i]) >= FINDING_FACTOR * best_rms);
    let before_after = format!("{} mm as declared → {} mm", fmt_mm(declared_rms), fmt_mm(rms(&trials[named])));
    if clear {
        let named_description = trials[named].description.clone();
        for (i, t) in trials.iter_mut().enumerate().filter(|(_, t)| t.verdict == Verdict::Ambiguous) {
            if class.contains(&i) {
                t.verdict = Verdict::Equivalent;
                t.reason = format!(
                    "{} mm, the same as {named_description}: the same data up to a rigid motion of the base",
                    fmt_mm(rms(t))
                );
            } else {
                t.verdict = Verdict::Rejected;
                t.reason = format!(
                    "{} mm: better than as declared, but {FINDING_FACTOR}× worse than the finding",
                    fmt_mm(rms(t))
                );
            }
        }
        trials[named].verdict = Verdict::Finding;
        trials[named].reason = before_after;
        Some(named)
    } else {
        let other = runner_up.expect("not clear only with a runner-up");
        let why = format!(
            "{before_after}, but {} gives {} mm: the data cannot tell them apart",
            trials[other].description,
            fmt_mm(rms(&trials[other]))
        );
        for t in trials.iter_mut().filter(|t| t.verdict == Verdict::Ambiguous) {
            t.reason.clone_from(&why);
        }
        None
    }
}

fn fmt_mm(m: f64) -> String {
    format!("{:.3}", m * 1e3)
}
