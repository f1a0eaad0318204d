//! Model selection that never makes a robot worse: candidate parameter sets from small to
//! large, held-out validation (k-fold over touches or leave-one-plane-out), an automatic choice
//! with a tie rule that prefers the smaller set, predicted accuracy, and a guard.
//!
//! The nominal model is candidate zero (no robot parameter free; estimated planes are still
//! fitted), so "beats the nominal model on held-out data" is measured the same way as every
//! other comparison.

use nalgebra::Vector3;
use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::identify::{calibrate, Calibration, FitOptions, Termination};
use crate::measure::{DataSet, Plane};
use crate::model::{KinematicModel, ParamKind};
use crate::simulate::stream_rng;

/// How touches are held out.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Folds {
    /// k folds over the touches, stratified by plane, shuffled with `seed`.
    KFold { k: usize, seed: u64 },
    /// Each plane in turn is held out; an estimated held-out plane is refitted to the
    /// calibrated tool points (robot fixed), so its figure measures flatness.
    LeaveOnePlaneOut,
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
    /// Held-out residual RMS (m).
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
    /// In-sample residual RMS over all touches (m).
    pub in_sample_rms: f64,
    /// In-sample residual standard error √(SSR / (touches − identified)) (m): the noise level
    /// the held-out RMS should match when the model is right (the raw RMS is biased low).
    pub in_sample_sigma: f64,
    /// Held-out residual RMS over all touches (m).
    pub held_out_rms: f64,
    /// Largest held-out residual (m).
    pub held_out_max: f64,
    /// Per plane.
    pub planes: Vec<PlaneScore>,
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
    /// The nominal model's error that the held-out touches attest (m), set by
    /// [`select_model`]: [`NORMAL_TO_SPACE`] × √(h₀² − h²) with h₀, h the held-out RMS of the
    /// nominal and the chosen model. `None` when only the correction is known.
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
    /// How touches were held out.
    pub folds: Folds,
    /// Scores, nominal first, then the candidates in the given order.
    pub scores: Vec<CandidateScore>,
    /// Index into `scores` of the chosen candidate (0 = nominal).
    pub chosen: usize,
    /// Predicted accuracy of the chosen calibration (workspace or user points).
    pub predicted: Option<PredictedAccuracy>,
    /// Set when the guard fired: why no calibrated model should be shipped.
    pub guard: Option<String>,
    /// The choice in a few lines.
    pub explanation: Vec<String>,
    /// The chosen candidate fitted on all data.
    #[serde(skip)]
    pub calibration: Option<Calibration>,
}

/// Default candidates, each a superset of the previous, all within the model's free set:
/// joint offsets → + tool point → + link lengths → the full free set.
pub fn default_candidates(model: &KinematicModel) -> Vec<Candidate> {
    let free = model.free_indices();
    let params = model.parameters();
    let offsets: Vec<usize> = model.joint_offset_indices().into_iter().filter(|i| free.contains(i)).collect();
    let last_link = model.segments().iter().rev().find(|s| s.link.joint != crate::model::JointType::Fixed).map(|s| s.name.clone());
    let is_tool = |i: usize| {
        let seg = &model.segment_of(i).name;
        (seg == "tool" || Some(seg) == last_link.as_ref()) && params[i].kind == ParamKind::Length
    };
    let tool: Vec<usize> = free.iter().copied().filter(|&i| offsets.contains(&i) || is_tool(i)).collect();
    let lengths: Vec<usize> = free.iter().copied().filter(|&i| tool.contains(&i) || params[i].kind == ParamKind::Length).collect();
    let mut out: Vec<Candidate> = vec![];
    for (name, set) in [("joint offsets", offsets), ("+ tool point", tool), ("+ link lengths", lengths), ("full", free)] {
        if set.is_empty() || out.last().is_some_and(|c| c.parameters.len() == set.len()) {
            continue;
        }
        out.push(Candidate { name: name.into(), parameters: set.iter().map(|&i| params[i].name.clone()).collect() });
    }
    out
}

/// The data set restricted to `touches`, keeping only planes that still have touches;
/// returns the new data and, per kept plane, its index in the original.
fn training_set(data: &DataSet, touches: &[usize]) -> Result<(DataSet, Vec<usize>)> {
    let mut used: Vec<usize> = touches.iter().map(|&i| data.touch(i).0).collect();
    used.sort_unstable();
    used.dedup();
    let planes = used.iter().map(|&s| data.planes()[s].clone()).collect();
    let mut out = DataSet::new(data.n_joints(), planes);
    for &i in touches {
        let (s, q) = data.touch(i);
        out.add_touch(used.binary_search(&s).expect("plane kept"), q)?;
    }
    for i in 0..data.n_points() {
        let (q, t) = data.point(i);
        out.add_point(q, t)?;
    }
    Ok((out, used))
}

fn with_free(model: &KinematicModel, names: &[String]) -> Result<KinematicModel> {
    let mut m = model.clone();
    let pats: Vec<&str> = names.iter().map(String::as_str).collect();
    m.set_free_only(&pats)?;
    Ok(m)
}

fn fold_assignment(data: &DataSet, folds: Folds) -> Result<Vec<Vec<usize>>> {
    let nt = data.n_touches();
    match folds {
        Folds::KFold { k, seed } => {
            if k < 2 || k > nt {
                return Err(Error::Data(format!("{k} folds for {nt} touches: need 2 ≤ k ≤ touches")));
            }
            let mut rng = stream_rng(seed, &[0xF01D]);
            let mut out = vec![vec![]; k];
            let mut next = 0;
            for s in 0..data.planes().len() {
                let mut idx: Vec<usize> = (0..nt).filter(|&i| data.touch(i).0 == s).collect();
                idx.shuffle(&mut rng);
                for i in idx {
                    out[next % k].push(i);
                    next += 1;
                }
            }
            Ok(out)
        }
        Folds::LeaveOnePlaneOut => {
            let out: Vec<Vec<usize>> = (0..data.planes().len()).map(|s| (0..nt).filter(|&i| data.touch(i).0 == s).collect()).filter(|v: &Vec<usize>| !v.is_empty()).collect();
            if out.len() < 2 {
                return Err(Error::Data("leave-one-plane-out needs touches on at least two planes".into()));
            }
            Ok(out)
        }
    }
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() { 0.0 } else { (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() }
}

/// Held-out residuals of every touch for the model with `names` free.
fn held_out_residuals(model: &KinematicModel, data: &DataSet, names: &[String], folds: &[Vec<usize>], lopo: bool, fit: &FitOptions) -> Result<(Vec<f64>, Option<String>)> {
    let mut resid = vec![f64::NAN; data.n_touches()];
    let m = with_free(model, names)?;
    let mut problem = None;
    for held in folds {
        let train: Vec<usize> = (0..data.n_touches()).filter(|i| !held.contains(i)).collect();
        let (train_data, kept) = training_set(data, &train)?;
        let cal = calibrate(&m, &train_data, fit)?;
        if !cal.is_calibration() && problem.is_none() {
            problem = Some(termination_words(&cal.termination));
        }
        let fitted = cal.calibrated_model();
        let plane_of = |s: usize| kept.iter().position(|&k| k == s).map(|j| cal.planes[j].plane);
        if lopo {
            // One plane held out: known → its given pose; estimated → refit to the tool points.
            let s = data.touch(held[0]).0;
            let tips: Vec<Vector3<f64>> = held.iter().map(|&i| fitted.tool_point(data.touch(i).1)).collect::<Result<_>>()?;
            let plane = if data.planes()[s].estimated { Plane::fit(&tips)?.0 } else { data.planes()[s].plane };
            for (&i, p) in held.iter().zip(&tips) {
                resid[i] = plane.signed_distance(p);
            }
        } else {
            for &i in held {
                let (s, q) = data.touch(i);
                let plane = plane_of(s).unwrap_or(data.planes()[s].plane);
                resid[i] = plane.signed_distance(&fitted.tool_point(q)?);
            }
        }
    }
    Ok((resid, problem))
}

fn termination_words(t: &Termination) -> String {
    match t {
        Termination::Converged(_) => "converged".into(),
        Termination::IterationCap => "iteration cap reached".into(),
        Termination::RankDeficient(why) => format!("rank-deficient: {why}"),
        Termination::Diverged(why) => format!("diverged: {why}"),
    }
}

/// Predicted accuracy of `cal` at joint configurations `joints`.
pub fn predicted_accuracy(nominal: &KinematicModel, cal: &Calibration, joints: &[Vec<f64>]) -> Result<PredictedAccuracy> {
    let mut stds = vec![];
    let mut corr = vec![];
    for q in joints {
        let c = cal.predicted_point_covariance(q)?;
        stds.push(c.trace().max(0.0).sqrt());
        corr.push((cal.calibrated_model().tool_point(q)? - nominal.tool_point(q)?).norm());
    }
    Ok(PredictedAccuracy { points: joints.len(), rms_std: rms(&stds), max_std: stds.iter().copied().fold(0.0, f64::max), rms_correction: rms(&corr), attested_nominal_error: None })
}

/// `n` configurations drawn uniformly within the joint limits (±π where unlimited).
pub fn workspace_samples(model: &KinematicModel, n: usize, seed: u64) -> Vec<Vec<f64>> {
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

/// Scores the nominal model and every candidate, chooses one, predicts its accuracy at
/// `predict_at` (or over 500 workspace samples) and applies the guard.
pub fn select_model(
    model: &KinematicModel,
    data: &DataSet,
    candidates: &[Candidate],
    folds: Folds,
    fit: &FitOptions,
    predict_at: Option<&[Vec<f64>]>,
) -> Result<Selection> {
    data.validate(model)?;
    for c in candidates {
        for p in &c.parameters {
            model.param_index(p)?;
        }
    }
    let assignment = fold_assignment(data, folds)?;
    let lopo = matches!(folds, Folds::LeaveOnePlaneOut);
    let mut all = vec![Candidate { name: "nominal".into(), parameters: vec![] }];
    all.extend(candidates.iter().cloned());
    let mut scores = vec![];
    let mut fits = vec![];
    for cand in &all {
        let m = with_free(model, &cand.parameters)?;
        let full = calibrate(&m, data, fit)?;
        let in_r: Vec<f64> = {
            let fitted = full.calibrated_model();
            (0..data.n_touches())
                .map(|i| {
                    let (s, q) = data.touch(i);
                    fitted.tool_point(q).map(|p| full.planes[s].plane.signed_distance(&p))
                })
                .collect::<Result<_>>()?
        };
        let (held, fold_problem) = held_out_residuals(model, data, &cand.parameters, &assignment, lopo, fit)?;
        let problem = if full.is_calibration() { fold_problem } else { Some(termination_words(&full.termination)) };
        let planes = data
            .planes()
            .iter()
            .enumerate()
            .map(|(s, p)| {
                let sel = |v: &[f64]| (0..data.n_touches()).filter(|&i| data.touch(i).0 == s).map(|i| v[i]).collect::<Vec<f64>>();
                let h = sel(&held);
                PlaneScore { plane: p.name.clone(), in_sample_rms: rms(&sel(&in_r)), held_out_rms: rms(&h), held_out_max: h.iter().fold(0.0, |m, x| f64::max(m, x.abs())) }
            })
            .collect();
        scores.push(CandidateScore {
            candidate: cand.clone(),
            identified: full.estimated.len(),
            usable: problem.is_none() || cand.parameters.is_empty(),
            problem,
            in_sample_rms: rms(&in_r),
            in_sample_sigma: {
                let dof = in_r.len().saturating_sub(full.estimated.len()).max(1);
                (in_r.iter().map(|x| x * x).sum::<f64>() / dof as f64).sqrt()
            },
            held_out_rms: rms(&held),
            held_out_max: held.iter().fold(0.0, |m, x| f64::max(m, x.abs())),
            planes,
        });
        fits.push(full);
    }
    let mut chosen = 0;
    let mut explanation = vec![format!("nominal model: held-out RMS {:.4} mm", scores[0].held_out_rms * 1e3)];
    for (i, s) in scores.iter().enumerate().skip(1) {
        let line = format!(
            "{} ({} parameters, {} identified): in-sample RMS {:.4} mm (σ̂ {:.4} mm), held-out {:.4} mm{}",
            s.candidate.name,
            s.candidate.parameters.len(),
            s.identified,
            s.in_sample_rms * 1e3,
            s.in_sample_sigma * 1e3,
            s.held_out_rms * 1e3,
            s.problem.as_ref().map_or(String::new(), |p| format!(" — not usable: {p}"))
        );
        explanation.push(line);
        if s.usable && s.held_out_rms < scores[chosen].held_out_rms * (1.0 - TIE_MARGIN) - TIE_FLOOR {
            chosen = i;
        }
    }
    let mut guard = None;
    let mut predicted = None;
    if chosen == 0 {
        // Say when better-scoring candidates were passed over because their fits were not
        // calibrations (on the CTU data at --rank-tolerance 1e-4 every candidate beats the
        // nominal model's held-out RMS, but each is rank-deficient or diverged).
        let better_unusable: Vec<&str> =
            scores.iter().skip(1).filter(|s| !s.usable && s.held_out_rms < scores[0].held_out_rms * (1.0 - TIE_MARGIN) - TIE_FLOOR).map(|s| s.candidate.name.as_str()).collect();
        guard = Some(if better_unusable.is_empty() {
            "no candidate beats the nominal model on held-out touches by more than 5 %".into()
        } else {
            format!(
                "no usable candidate beats the nominal model on held-out touches by more than 5 % ({} did, but {} not a calibration: see above)",
                better_unusable.join(", "),
                if better_unusable.len() == 1 { "its fit is" } else { "their fits are" }
            )
        });
    } else {
        let samples;
        let at = match predict_at {
            Some(p) => p,
            None => {
                samples = workspace_samples(model, 500, 0);
                &samples
            }
        };
        let mut p = predicted_accuracy(model, &fits[chosen], at)?;
        // The nominal model's error as the held-out touches see it (see `predicts_improvement`).
        let (h0, h) = (scores[0].held_out_rms, scores[chosen].held_out_rms);
        let attested = NORMAL_TO_SPACE * (h0 * h0 - h * h).max(0.0).sqrt();
        p.attested_nominal_error = Some(attested);
        if p.rms_std >= p.rms_correction {
            guard = Some(format!(
                "the chosen model's predicted error ({:.4} mm RMS) is not below the correction it makes ({:.4} mm RMS): it is not predicted to be more accurate than the nominal model",
                p.rms_std * 1e3,
                p.rms_correction * 1e3
            ));
        } else if p.rms_std >= attested {
            guard = Some(format!(
                "the chosen model's predicted error ({:.4} mm RMS) is not below the nominal model's error that the held-out touches attest ({:.4} mm RMS = √3 × √({:.4}² − {:.4}²) mm): its correction of {:.4} mm RMS is not supported by the touches, so it is not predicted to be more accurate than the nominal model",
                p.rms_std * 1e3,
                attested * 1e3,
                h0 * 1e3,
                h * 1e3,
                p.rms_correction * 1e3
            ));
        }
        explanation.push(format!(
            "predicted error of {}: {:.4} mm RMS over {} configurations; correction from nominal {:.4} mm RMS; nominal error attested by the held-out touches {:.4} mm RMS",
            scores[chosen].candidate.name,
            p.rms_std * 1e3,
            p.points,
            p.rms_correction * 1e3,
            attested * 1e3
        ));
        predicted = Some(p);
    }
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
    Ok(Selection { folds, scores, chosen, predicted, guard, explanation, calibration })
}
