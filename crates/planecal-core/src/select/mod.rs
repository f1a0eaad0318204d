//! Model selection that never makes a robot worse: candidate parameter sets from small to
//! large, held-out validation (k-fold over poses or leave-one-plane-out), an automatic choice
//! with a tie rule that prefers the smaller set, predicted accuracy, and a guard whose votes
//! come from every hold-out that can judge the choice (see docs/model-selection.md).
//!
//! The nominal model is candidate zero (no robot parameter free but the registration every
//! candidate shares; estimated planes are still fitted), so "beats the nominal model on
//! held-out data" is measured the same way as every other comparison.

mod guard;
mod holdout;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::identify::{Calibration, FitOptions, calibrate};
use crate::measure::DataSet;
use crate::model::{Model, ParamKind};
use crate::register::register_base;
use crate::simulate::stream_rng;

pub use guard::{Vote, holdout_words};
pub use holdout::pose_ids;

use guard::{clearly_below, vote, vote_line};
use holdout::{Fold, HeldOut, fit_problem, held_out, kfold_over_poses, leave_one_plane_out, n_poses};

/// The model segment whose parameters place the robot in the data's frame.
const BASE_SEGMENT: &str = "base";

/// Folds of the k-fold vote when the user chose leave-one-plane-out for the selection.
pub const GUARD_FOLDS: usize = 10;

/// How measurements are held out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Folds {
    /// k folds over poses (a pose's touches, or one point measurement, leave training
    /// together), stratified by plane, shuffled with `seed`.
    KFold {
        /// Number of folds.
        k: usize,
        /// Seed of the shuffle.
        seed: u64,
    },
    /// Each plane in turn is held out; an estimated held-out plane is refitted to the
    /// calibrated tool points (robot fixed), so its figure measures flatness.
    LeaveOnePlaneOut,
}

impl Folds {
    /// The schemes' names on input, as the CLI's `--holdout` and Python's `holdout=` spell them
    /// (serde's tags `k_fold` and `leave_one_plane_out` are read too).
    pub const NAMES: [&'static str; 2] = ["kfold", "lopo"];

    /// The scheme called `name` (any case): `kfold` with `k` folds shuffled by `seed`, or `lopo`.
    pub fn from_name(name: &str, k: usize, seed: u64) -> Result<Folds> {
        match name.trim().to_ascii_lowercase().as_str() {
            "kfold" | "k_fold" => Ok(Folds::KFold { k, seed }),
            "lopo" | "leave_one_plane_out" => Ok(Folds::LeaveOnePlaneOut),
            other => {
                Err(Error::Data(format!("unknown holdout {other:?}: expected one of {}", Folds::NAMES.join(", "))))
            }
        }
    }
}

/// A candidate parameter set (patterns over the model's parameter names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Name in reports.
    pub name: String,
    /// Parameter names (resolved).
    pub parameters: Vec<String>,
}

/// Relative margin of the tie rule: a larger set replaces the current choice only when it
/// lowers the held-out RMS by more than this fraction.
pub const TIE_MARGIN: f64 = 0.05;

/// Absolute part of the tie rule (m): held-out differences below a nanometre are round-off.
pub const TIE_FLOOR: f64 = 1e-9;

/// Held-out and in-sample figures of one plane for one candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaneScore {
    /// Plane name.
    pub plane: String,
    /// In-sample residual RMS of the fit on all data (m).
    pub in_sample_rms: f64,
    /// Held-out residual RMS (m), over every fold (leave-one-plane-out: also a fold that does
    /// not identify the candidate, so a plane's figure is always shown).
    pub held_out_rms: f64,
    /// Largest held-out residual (m).
    pub held_out_max: f64,
}

/// Scores of one candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CandidateScore {
    /// The candidate.
    pub candidate: Candidate,
    /// Unknowns the fit on all data identified.
    pub identified: usize,
    /// Whether every fit of this candidate was a calibration (converged, full information).
    pub usable: bool,
    /// Why not, when not usable.
    pub problem: Option<String>,
    /// In-sample residual RMS over all touches and point error norms (m).
    pub in_sample_rms: f64,
    /// In-sample residual standard error √(SSR / (rows − identified)) per measurement (m;
    /// a point has three rows): the noise level the held-out RMS should match when the model
    /// is right (the raw RMS is biased low).
    pub in_sample_sigma: f64,
    /// Held-out RMS under the selection's scheme (m): touch distances and point error norms,
    /// over the folds that count (all for k-fold; the identifying ones for leave-one-plane-out).
    pub held_out_rms: f64,
    /// Largest held-out residual (m).
    pub held_out_max: f64,
    /// Held-out RMS of the point measurements' error norms (m), when there are points.
    #[serde(default)]
    pub point_held_out_rms: Option<f64>,
    /// Per plane (the selection's scheme).
    pub planes: Vec<PlaneScore>,
    /// Against the nominal model under each hold-out scheme: the selection's first.
    #[serde(default)]
    pub votes: Vec<Vote>,
}

/// Predicted accuracy of a calibration over a set of configurations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PredictedAccuracy {
    /// Configurations evaluated.
    pub points: usize,
    /// RMS over the points of the predicted position standard error √trace(J C Jᵀ) (m).
    pub rms_std: f64,
    /// Largest predicted standard error (m).
    pub max_std: f64,
    /// RMS over the points of how far the calibration moves the tool from nominal (m): the
    /// nominal model's error if the calibration is right.
    pub rms_correction: f64,
    /// The nominal model's error that the held-out data attest (m), set by [`select_model`]:
    /// the smallest [`Vote::attested_nominal_error`] of the hold-outs that voted (for touches
    /// [`NORMAL_TO_SPACE`] × √(h₀² − h²) with h₀, h the held-out RMS of the nominal and the
    /// chosen model). `None` when only the correction is known.
    #[serde(default)]
    pub attested_nominal_error: Option<f64>,
}

/// A touch measures only the component of the tool-point error along its plane's normal. An
/// error with no preferred direction has √3 times that RMS in space: the factor that turns the
/// held-out residual reduction (along normals) into a spatial error comparable with
/// [`PredictedAccuracy::rms_std`] (the square root of a 3 × 3 covariance's trace).
pub const NORMAL_TO_SPACE: f64 = 1.732_050_807_568_877_2;

impl PredictedAccuracy {
    /// The calibration is predicted to help when its own uncertainty is below the nominal
    /// model's error: below the correction it makes and, when known, below the error the
    /// held-out touches attest.
    ///
    /// Why both (issue 9, CTU Motoman MA1400 with three estimated planes): the correction is
    /// the fit's own claim of how wrong the nominal model is, so a fit that moves the arm a lot
    /// in directions the touches barely see passes the first test however uncertain it is.
    /// There, "+ link lengths" lowered the held-out RMS from 1.000 to 0.394 mm but moved the
    /// tool by 39.65 mm RMS (U.d −35 mm, R.d +16 mm) with a predicted error of 7.96 mm RMS;
    /// the touches attest only √3·√(1.000² − 0.394²) = 1.59 mm, and the laser tracker found
    /// the model 11× worse than nominal (0.336 → 3.874 mm RMS on its 6×6×6 grid).
    pub fn predicts_improvement(&self) -> bool {
        self.rms_std < self.rms_correction && self.attested_nominal_error.is_none_or(|a| self.rms_std < a)
    }
}

/// The outcome of a selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// How measurements were held out for the choice.
    pub folds: Folds,
    /// Scores, nominal first, then the candidates in the given order.
    pub scores: Vec<CandidateScore>,
    /// Index into `scores` of the chosen candidate (0 = nominal).
    pub chosen: usize,
    /// Predicted accuracy of the chosen calibration (workspace or user points).
    pub predicted: Option<PredictedAccuracy>,
    /// Set when the guard fired: why no calibrated model should be shipped.
    pub guard: Option<String>,
    /// The hold-outs' votes on the chosen candidate (empty when the nominal model is chosen).
    #[serde(default)]
    pub votes: Vec<Vote>,
    /// The choice in a few lines.
    pub explanation: Vec<String>,
    /// The chosen candidate fitted on all data.
    #[serde(skip)]
    pub calibration: Option<Calibration>,
}

/// Default candidates, each a superset of the previous, all within the model's free set:
/// joint offsets → + tool point → + link lengths → the full free set. The free base-pose
/// parameters (the registration of the data's frame, e.g. a tracker's) are in every one, so
/// the nominal model is registered too and compared fairly.
pub fn default_candidates(model: &Model) -> Vec<Candidate> {
    let free = model.free_indices();
    let params = model.parameters();
    let registration: Vec<usize> = free.iter().copied().filter(|&i| model.segment_of(i).name == BASE_SEGMENT).collect();
    let offsets: Vec<usize> = registration
        .iter()
        .copied()
        .chain(model.joint_offset_indices().into_iter().filter(|i| free.contains(i)))
        .collect();
    let last_link =
        model.segments().iter().rev().find(|s| s.link.joint != crate::model::JointType::Fixed).map(|s| s.name.clone());
    let is_tool = |i: usize| {
        let seg = &model.segment_of(i).name;
        (seg == "tool" || Some(seg) == last_link.as_ref()) && params[i].kind == ParamKind::Length
    };
    let tool: Vec<usize> = free.iter().copied().filter(|&i| offsets.contains(&i) || is_tool(i)).collect();
    let lengths: Vec<usize> =
        free.iter().copied().filter(|&i| tool.contains(&i) || params[i].kind == ParamKind::Length).collect();
    let mut out: Vec<Candidate> = vec![];
    for (name, set) in [("joint offsets", offsets), ("+ tool point", tool), ("+ link lengths", lengths), ("full", free)]
    {
        if set.len() == registration.len() || out.last().is_some_and(|c| c.parameters.len() == set.len()) {
            continue;
        }
        out.push(Candidate { name: name.into(), parameters: set.iter().map(|&i| params[i].name.clone()).collect() });
    }
    out
}

/// The user's candidates: each list of parameter names or patterns resolved against the
/// model, named `candidate 1`, `candidate 2`, … in the given order (small to large).
pub fn candidates_from_patterns<S: AsRef<str>>(model: &Model, lists: &[Vec<S>]) -> Result<Vec<Candidate>> {
    lists
        .iter()
        .enumerate()
        .map(|(i, list)| {
            let pats: Vec<&str> = list.iter().map(AsRef::as_ref).collect();
            let parameters = model.select(&pats)?.into_iter().map(|k| model.parameters()[k].name.clone()).collect();
            Ok(Candidate { name: format!("candidate {}", i + 1), parameters })
        })
        .collect()
}

fn with_free(model: &Model, names: &[String]) -> Result<Model> {
    let pats: Vec<&str> = names.iter().map(String::as_str).collect();
    model.with_free_only(&pats)
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() { 0.0 } else { (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() }
}

/// Predicted accuracy of `cal` at joint configurations `joints`.
pub fn predicted_accuracy(nominal: &Model, cal: &Calibration, joints: &[Vec<f64>]) -> Result<PredictedAccuracy> {
    let mut stds = vec![];
    let mut corr = vec![];
    for q in joints {
        let c = cal.predicted_point_covariance(q)?;
        stds.push(c.trace().max(0.0).sqrt());
        corr.push(
            (crate::kinematics::tool_pose(cal.calibrated_model(), cal.calibrated_model().values(), q)?.translation
                - crate::kinematics::tool_pose(nominal, nominal.values(), q)?.translation)
                .norm(),
        );
    }
    Ok(PredictedAccuracy {
        points: joints.len(),
        rms_std: rms(&stds),
        max_std: stds.iter().copied().fold(0.0, f64::max),
        rms_correction: rms(&corr),
        attested_nominal_error: None,
    })
}

/// `n` configurations drawn uniformly within the joint limits (±π where unlimited).
pub fn workspace_samples(model: &Model, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = stream_rng(seed, &[0x5A3F]);
    (0..n)
        .map(|_| {
            model
                .joints()
                .iter()
                .map(|j| {
                    let (lo, hi) = (j.limits.0.max(-std::f64::consts::PI), j.limits.1.min(std::f64::consts::PI));
                    if lo < hi { rng.random_range(lo..hi) } else { lo }
                })
                .collect()
        })
        .collect()
}

/// The registration every candidate frees: the model's base-pose parameters that all of
/// them contain. Point measurements in a tracker's frame need it even for the nominal model
/// (the nominal arm in an unknown place is not a fair reference); with none in common
/// (touches, or ladders that free the base only later) the nominal model frees nothing.
fn shared_registration(model: &Model, candidates: &[Candidate]) -> Vec<String> {
    let Some(first) = candidates.first() else { return vec![] };
    first
        .parameters
        .iter()
        .filter(|p| model.param_index(p).is_ok_and(|i| model.segment_of(i).name == BASE_SEGMENT))
        .filter(|p| candidates.iter().all(|c| c.parameters.contains(p)))
        .cloned()
        .collect()
}

/// In-sample residuals of the fit on all data: touch distances to the fitted planes, then point
/// error norms.
fn in_sample(data: &DataSet, full: &Calibration) -> Result<(Vec<f64>, Vec<f64>)> {
    let fitted = full.calibrated_model();
    let touches = (0..data.n_touches()).map(|i| {
        let (s, q) = data.touch(i);
        crate::kinematics::tool_pose(fitted, fitted.values(), q)
            .map(|p| p.translation)
            .map(|p| full.planes[s].plane.signed_distance(&p))
    });
    let points = (0..data.n_points()).map(|j| {
        let (q, t) = data.point(j);
        crate::kinematics::tool_pose(fitted, fitted.values(), q).map(|p| p.translation).map(|p| (p - t).norm())
    });
    Ok((touches.collect::<Result<_>>()?, points.collect::<Result<_>>()?))
}

/// The hold-out schemes: the selection's own first, then the other one when it applies.
fn schemes(data: &DataSet, folds: Folds, touch_poses: Option<&[usize]>) -> Result<Vec<(Folds, Vec<Fold>)>> {
    let mut out = vec![];
    let kfold = |k, seed| kfold_over_poses(data, k, seed, touch_poses).map(|f| (Folds::KFold { k, seed }, f));
    match folds {
        Folds::KFold { k, seed } => {
            out.push(kfold(k, seed)?);
            if let Ok(f) = leave_one_plane_out(data) {
                out.push((Folds::LeaveOnePlaneOut, f));
            }
        }
        Folds::LeaveOnePlaneOut => {
            out.push((Folds::LeaveOnePlaneOut, leave_one_plane_out(data)?));
            let k = GUARD_FOLDS.min(n_poses(data, touch_poses));
            if k >= 2 {
                out.push(kfold(k, 0)?);
            }
        }
    }
    Ok(out)
}

/// Scores the nominal model and every candidate, chooses one, predicts its accuracy at
/// `predict_at` (or over 500 workspace samples) and applies the guard.
///
/// `touch_poses[i]` is the pose group of touch `i` ([`pose_ids`]): the k-fold folds keep a
/// pose's touches together. `None`: every touch is a pose of its own.
///
/// # Example
///
/// ```
/// # use planecal_core::simulate::{perturb, place_touches, stream_rng, Sampling};
/// # use planecal_core::{puma560, DataSet, Plane, PlaneEntry, PumaOptions};
/// # fn main() -> planecal_core::Result<()> {
/// # // A PUMA 560 whose 23 study parameters are off by up to 1 mm / 0.1°, touching three planes.
/// # let nominal = puma560(PumaOptions::default())?;
/// # let mut rng = stream_rng(1, &[]);
/// # let actual = perturb(&nominal, &nominal.free_indices(), 1e-3, 0.1f64.to_radians(), &mut rng)?;
/// # let planes: Vec<PlaneEntry> = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)]
/// #     .iter()
/// #     .enumerate()
/// #     .map(|(i, &(h, ax, ay))| {
/// #         let plane = Plane::from_height_and_tilts(h, f64::to_radians(ax), f64::to_radians(ay));
/// #         PlaneEntry { name: format!("P{i}"), plane, estimated: false }
/// #     })
/// #     .collect();
/// # let mut data = DataSet::new(6, planes.clone());
/// # for (s, entry) in planes.iter().enumerate() {
/// #     for q in place_touches(&actual, &entry.plane, 30, &Sampling::default(), &mut rng)?.joints {
/// #         data.add_touch(s, &q)?;
/// #     }
/// # }
/// use planecal_core::select::{default_candidates, Folds};
/// use planecal_core::{select_model, FitOptions};
///
/// let candidates = default_candidates(&nominal);
/// let folds = Folds::KFold { k: 5, seed: 1 };
/// let sel = select_model(&nominal, &data, &candidates, folds, None, &FitOptions::default(), None)?;
/// // Every study parameter is off, so the full candidate predicts best.
/// assert_eq!(sel.scores[sel.chosen].candidate.name, "full", "{:#?}", sel.explanation);
/// # Ok(())
/// # }
/// ```
pub fn select_model(
    model: &Model,
    data: &DataSet,
    candidates: &[Candidate],
    folds: Folds,
    touch_poses: Option<&[usize]>,
    fit: &FitOptions,
    predict_at: Option<&[Vec<f64>]>,
) -> Result<Selection> {
    data.validate(model)?;
    for c in candidates {
        for p in &c.parameters {
            model.param_index(p)?;
        }
    }
    let schemes = schemes(data, folds, touch_poses)?;
    let registration = shared_registration(model, candidates);
    let nominal_name = if registration.is_empty() {
        "nominal".to_string()
    } else {
        format!("nominal (registration {} free)", registration.join(", "))
    };
    // Point measurements in a tracker's frame: the nominal arm may sit metres from them,
    // farther than the run-away guard lets a fit move. Every fit starts from the closed-form
    // registration of the nominal model (a start point only: each fit moves it freely).
    let start = if !registration.is_empty() && data.n_points() >= 3 {
        register_base(model, data, fit)?.calibrated_model().clone()
    } else {
        model.clone()
    };
    let mut all = vec![Candidate { name: nominal_name, parameters: registration }];
    all.extend(candidates.iter().cloned());
    let mut scores = vec![];
    let mut fits = vec![];
    let mut nominal_held: Vec<HeldOut> = vec![];
    for (c, cand) in all.iter().enumerate() {
        let m = with_free(&start, &cand.parameters)?;
        let full = calibrate(&m, data, fit)?;
        let held: Vec<HeldOut> = schemes
            .iter()
            .map(|(f, folds)| held_out(&m, data, folds, matches!(f, Folds::LeaveOnePlaneOut), fit))
            .collect::<Result<_>>()?;
        if c == 0 {
            nominal_held = held.clone();
        }
        scores.push(score(data, cand, c == 0, &full, &schemes, &held, &nominal_held)?);
        fits.push(full);
    }
    choose(model, scores, fits, folds, predict_at)
}

/// The scores of one candidate from its fit on all data (`full`) and its held-out residuals
/// under each scheme (`held`, the nominal model's beside them): in-sample figures, the votes
/// against the nominal model, and whether it is usable.
fn score(
    data: &DataSet,
    cand: &Candidate,
    is_nominal: bool,
    full: &Calibration,
    schemes: &[(Folds, Vec<Fold>)],
    held: &[HeldOut],
    nominal_held: &[HeldOut],
) -> Result<CandidateScore> {
    let (in_t, in_p) = in_sample(data, full)?;
    let votes: Vec<Vote> = schemes
        .iter()
        .zip(held)
        .zip(nominal_held)
        .map(|(((f, folds), h), h0)| vote(*f, folds, h0, h, matches!(f, Folds::KFold { .. })))
        .collect();
    // A k-fold training set holds nearly all data: a fold that cannot identify the
    // candidate is the candidate's problem. So is a selection by leave-one-plane-out that
    // no fold can score.
    let kfold_problem = schemes
        .iter()
        .zip(held)
        .find(|((f, _), _)| matches!(f, Folds::KFold { .. }))
        .and_then(|(_, h)| h.problems.iter().flatten().next().cloned());
    let problem = fit_problem(full)
        .or(kfold_problem)
        .or_else(|| (!votes[0].voted).then(|| "no leave-one-plane-out training fold identifies it".to_string()));
    let primary = &held[0];
    let in_all: Vec<f64> = in_t.iter().chain(&in_p).copied().collect();
    let rows = data.n_rows();
    let dof = rows.saturating_sub(full.estimated.len()).max(1);
    let ssr: f64 = in_all.iter().map(|x| x * x).sum();
    let held_all: Vec<f64> = primary.touch.iter().chain(&primary.point).copied().filter(|x| !x.is_nan()).collect();
    Ok(CandidateScore {
        candidate: cand.clone(),
        identified: full.estimated.len(),
        usable: is_nominal || problem.is_none(),
        problem,
        in_sample_rms: rms(&in_all),
        in_sample_sigma: (ssr / dof as f64 * rows as f64 / in_all.len().max(1) as f64).sqrt(),
        held_out_rms: votes[0].held_out_rms,
        held_out_max: max_abs(&held_all),
        // Leave-one-plane-out never holds a point out.
        point_held_out_rms: (data.n_points() > 0 && primary.point.iter().all(|x| !x.is_nan()))
            .then(|| rms(&primary.point)),
        planes: plane_scores(data, primary, &in_t),
        votes,
    })
}

/// Held-out (`primary`) and in-sample (`in_touch`) figures per plane.
fn plane_scores(data: &DataSet, primary: &HeldOut, in_touch: &[f64]) -> Vec<PlaneScore> {
    data.planes()
        .iter()
        .enumerate()
        .map(|(s, p)| {
            let on = |i: &usize| data.touch(*i).0 == s;
            let h: Vec<f64> = (0..data.n_touches()).filter(on).map(|i| primary.touch[i]).collect();
            let ins: Vec<f64> = (0..data.n_touches()).filter(on).map(|i| in_touch[i]).collect();
            PlaneScore {
                plane: p.name.clone(),
                in_sample_rms: rms(&ins),
                held_out_rms: rms(&h),
                held_out_max: max_abs(&h),
            }
        })
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| f64::max(m, x.abs()))
}

/// Workspace configurations over which the chosen model's accuracy is predicted when the
/// caller gives none: enough for the RMS of the predicted error to settle to a few per cent.
const PREDICTION_SAMPLES: usize = 500;

/// The choice among scored candidates, the prediction and the guard.
fn choose(
    model: &Model,
    scores: Vec<CandidateScore>,
    mut fits: Vec<Calibration>,
    folds: Folds,
    predict_at: Option<&[Vec<f64>]>,
) -> Result<Selection> {
    let (chosen, mut explanation) = tie_rule(&scores, folds);
    let (guard, predicted, votes) = if chosen == 0 {
        (Some(nominal_guard(&scores)), None, vec![])
    } else {
        let votes = scores[chosen].votes.clone();
        explanation.push(format!("votes on {} (each hold-out that can judge it):", scores[chosen].candidate.name));
        for v in &votes {
            explanation.push(format!("  {}", vote_line(v)));
            for w in &v.warnings {
                explanation.push(format!("    warning: {w}"));
            }
        }
        let samples;
        let at = match predict_at {
            Some(p) => p,
            None => {
                samples = workspace_samples(model, PREDICTION_SAMPLES, 0);
                &samples
            }
        };
        // The correction is measured from the nominal model as registered (fits[0]).
        let mut p = predicted_accuracy(fits[0].calibrated_model(), &fits[chosen], at)?;
        let voting: Vec<&Vote> = votes.iter().filter(|v| v.voted).collect();
        let weakest = voting
            .iter()
            .min_by(|a, b| a.attested_nominal_error.total_cmp(&b.attested_nominal_error))
            .expect("the selection's own scheme voted");
        p.attested_nominal_error = Some(weakest.attested_nominal_error);
        let guard = prediction_guard(&voting, weakest, &p);
        explanation.push(format!(
            "predicted error of {}: {:.4} mm RMS over {} configurations; correction from nominal {:.4} mm RMS; nominal error attested by the held-out data {:.4} mm RMS (the smallest of the votes)",
            scores[chosen].candidate.name,
            p.rms_std * 1e3,
            p.points,
            p.rms_correction * 1e3,
            weakest.attested_nominal_error * 1e3
        ));
        (guard, Some(p), votes)
    };
    explanation.push(match (&guard, chosen) {
        (Some(g), _) => format!("guard: {g}"),
        (None, c) => format!(
            "chosen: {} — best held-out RMS ({:.4} mm vs in-sample σ̂ {:.4} mm); a larger set must lower it by more than {:.0} % to be preferred",
            scores[c].candidate.name,
            scores[c].held_out_rms * 1e3,
            scores[c].in_sample_sigma * 1e3,
            TIE_MARGIN * 100.0
        ),
    });
    let calibration = Some(fits.swap_remove(chosen));
    Ok(Selection { folds, scores, chosen, predicted, guard, votes, explanation, calibration })
}

/// The tie rule, candidate by candidate from small to large: a usable candidate that voted
/// replaces the current choice when it is clearly below it (held-out RMS relative to the
/// nominal model's on the same measurements). Returns the choice and a line per candidate.
fn tie_rule(scores: &[CandidateScore], folds: Folds) -> (usize, Vec<String>) {
    let mut chosen = 0;
    // Leave-one-plane-out counts only the folds that identify a candidate, so candidates may
    // differ in what counts: compare each against the nominal model on its own measurements.
    let ratio = |s: &CandidateScore| s.votes[0].held_out_rms / s.votes[0].nominal_rms.max(f64::MIN_POSITIVE);
    let mut explanation = vec![format!(
        "{}: held-out RMS {:.4} mm ({})",
        scores[0].candidate.name,
        scores[0].held_out_rms * 1e3,
        holdout_words(folds)
    )];
    for (i, s) in scores.iter().enumerate().skip(1) {
        explanation.push(format!(
            "{} ({} parameters, {} identified): in-sample RMS {:.4} mm (σ̂ {:.4} mm), held-out {:.4} mm (nominal {:.4} mm on the same data){}",
            s.candidate.name,
            s.candidate.parameters.len(),
            s.identified,
            s.in_sample_rms * 1e3,
            s.in_sample_sigma * 1e3,
            s.held_out_rms * 1e3,
            s.votes[0].nominal_rms * 1e3,
            s.problem.as_ref().map_or(String::new(), |p| format!(" — not usable: {p}"))
        ));
        let bar = if chosen == 0 { 1.0 } else { ratio(&scores[chosen]) };
        if s.usable && s.votes[0].voted && clearly_below(s.held_out_rms, bar * s.votes[0].nominal_rms) {
            chosen = i;
        }
    }
    (chosen, explanation)
}

/// Why the nominal model stays: no candidate beats it, or those that do are not calibrations.
fn nominal_guard(scores: &[CandidateScore]) -> String {
    // Say when better-scoring candidates were passed over because their fits were not
    // calibrations (on the CTU data at --rank-tolerance 1e-4 every candidate beats the
    // nominal model's held-out RMS, but each is rank-deficient or diverged).
    let better_unusable: Vec<&str> = scores
        .iter()
        .skip(1)
        .filter(|s| !s.usable && clearly_below(s.held_out_rms, s.votes[0].nominal_rms))
        .map(|s| s.candidate.name.as_str())
        .collect();
    let margin = TIE_MARGIN * 100.0;
    if better_unusable.is_empty() {
        format!("no candidate beats the nominal model on held-out data by more than {margin:.0} %")
    } else {
        format!(
            "no usable candidate beats the nominal model on held-out data by more than {margin:.0} % ({} did, but {} not a calibration: see above)",
            better_unusable.join(", "),
            if better_unusable.len() == 1 { "its fit is" } else { "their fits are" }
        )
    }
}

/// The guard on a chosen candidate: every hold-out that voted must see it beat the nominal
/// model, and its predicted error `p` must be below both the correction it makes and the
/// nominal error the weakest vote attests ([`PredictedAccuracy::predicts_improvement`]).
fn prediction_guard(voting: &[&Vote], weakest: &Vote, p: &PredictedAccuracy) -> Option<String> {
    if let Some(v) = voting.iter().find(|v| !v.beats_nominal) {
        Some(format!(
            "under {} the chosen model does not beat the nominal model by more than {:.0} % on held-out data ({:.4} mm vs {:.4} mm RMS)",
            holdout_words(v.holdout),
            TIE_MARGIN * 100.0,
            v.held_out_rms * 1e3,
            v.nominal_rms * 1e3
        ))
    } else if p.rms_std >= p.rms_correction {
        Some(format!(
            "the chosen model's predicted error ({:.4} mm RMS) is not below the correction it makes ({:.4} mm RMS): it is not predicted to be more accurate than the nominal model",
            p.rms_std * 1e3,
            p.rms_correction * 1e3
        ))
    } else if p.rms_std >= weakest.attested_nominal_error {
        Some(format!(
            "the chosen model's predicted error ({:.4} mm RMS) is not below the nominal model's error that the held-out data attest under {} ({:.4} mm RMS, from held-out {:.4} mm vs nominal {:.4} mm): its correction of {:.4} mm RMS is not supported by the data, so it is not predicted to be more accurate than the nominal model",
            p.rms_std * 1e3,
            holdout_words(weakest.holdout),
            weakest.attested_nominal_error * 1e3,
            weakest.held_out_rms * 1e3,
            weakest.nominal_rms * 1e3,
            p.rms_correction * 1e3
        ))
    } else {
        None
    }
}
