//! The guard's votes: one per hold-out scheme that can judge the chosen candidate.
//!
//! A calibrated model ships only when, under every hold-out that votes, it beats the nominal
//! model on held-out data by more than [`TIE_MARGIN`](super::TIE_MARGIN), and its predicted
//! error is below the nominal error those held-out data attest. See docs/model-selection.md.

use serde::{Deserialize, Serialize};

use super::holdout::{Fold, HeldOut};
use super::{Folds, NORMAL_TO_SPACE, TIE_FLOOR, TIE_MARGIN};

/// How one hold-out scheme judged a candidate against the nominal model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Vote {
    /// The scheme.
    pub holdout: Folds,
    /// Whether it voted: some of its folds' training fits identify the candidate.
    pub voted: bool,
    /// Folds whose measurements were counted (their training fits identify the candidate).
    pub counted_folds: usize,
    /// Folds of the scheme.
    pub total_folds: usize,
    /// Held-out RMS of the candidate over the counted folds (over all folds when none counts) (m).
    pub held_out_rms: f64,
    /// Held-out RMS of the nominal model over the same measurements (m).
    pub nominal_rms: f64,
    /// Whether the candidate beats the nominal model there by more than the tie margin.
    pub beats_nominal: bool,
    /// The nominal model's spatial error those held-out data attest (m): the mean reduction of
    /// the squared held-out residual from nominal to the candidate, a touch counted 3 times (it
    /// sees one of three directions), a point once.
    pub attested_nominal_error: f64,
    /// Folds left out of the vote and why (warnings: they do not veto).
    pub warnings: Vec<String>,
}

/// Held-out RMS over the counted measurements: touch distances and point error norms together.
fn rms_over(h: &HeldOut, touches: &[usize], points: &[usize]) -> f64 {
    let n = touches.len() + points.len();
    if n == 0 {
        return 0.0;
    }
    let ss: f64 = touches.iter().map(|&i| h.touch[i].powi(2)).sum::<f64>()
        + points.iter().map(|&j| h.point[j].powi(2)).sum::<f64>();
    (ss / n as f64).sqrt()
}

/// The nominal model's spatial error that held-out data attest: the mean reduction of the
/// squared held-out residual from nominal to the candidate, a touch's reduction counted
/// [`NORMAL_TO_SPACE`]² = 3 times (it sees one of three directions), a point's once (its error
/// norm is already spatial). √(3·(h₀² − h²)) for touches only, √(h₀² − h²) for points only.
pub(crate) fn attested_error(nominal: &HeldOut, cand: &HeldOut, touches: &[usize], points: &[usize]) -> f64 {
    let n = touches.len() + points.len();
    if n == 0 {
        return 0.0;
    }
    let t: f64 = touches.iter().map(|&i| nominal.touch[i].powi(2) - cand.touch[i].powi(2)).sum();
    let p: f64 = points.iter().map(|&j| nominal.point[j].powi(2) - cand.point[j].powi(2)).sum();
    ((NORMAL_TO_SPACE * NORMAL_TO_SPACE * t + p) / n as f64).max(0.0).sqrt()
}

/// Whether held-out RMS `h` improves on `reference` by more than the tie rule asks.
pub(crate) fn clearly_below(h: f64, reference: f64) -> bool {
    h < reference * (1.0 - TIE_MARGIN) - TIE_FLOOR
}

/// The vote of `holdout` on a candidate. With `all_must_identify` (k-fold: a training set
/// holds nearly all data, so a fold that cannot identify the candidate is the candidate's
/// problem, reported by the caller) every fold counts; otherwise (leave-one-plane-out: a
/// training set lacks a whole plane and may well not identify it) only the identifying folds
/// count and the others are warnings.
pub(crate) fn vote(holdout: Folds, folds: &[Fold], nominal: &HeldOut, cand: &HeldOut, all_must_identify: bool) -> Vote {
    let mut touches = vec![];
    let mut points = vec![];
    let mut warnings = vec![];
    for (fold, problem) in folds.iter().zip(&cand.problems) {
        match problem {
            Some(why) if !all_must_identify => warnings
                .push(format!("{}: its training fit does not identify the candidate ({why}); not counted", fold.name)),
            _ => {
                touches.extend_from_slice(&fold.touches);
                points.extend_from_slice(&fold.points);
            }
        }
    }
    let counted = folds.len() - warnings.len();
    if counted == 0 {
        // No vote; the figures over every fold still say how the candidate did.
        touches = folds.iter().flat_map(|f| f.touches.iter().copied()).collect();
        points = folds.iter().flat_map(|f| f.points.iter().copied()).collect();
    }
    let (h, h0) = (rms_over(cand, &touches, &points), rms_over(nominal, &touches, &points));
    Vote {
        holdout,
        voted: counted > 0,
        counted_folds: counted,
        total_folds: folds.len(),
        held_out_rms: h,
        nominal_rms: h0,
        beats_nominal: counted > 0 && clearly_below(h, h0),
        attested_nominal_error: if counted > 0 { attested_error(nominal, cand, &touches, &points) } else { 0.0 },
        warnings,
    }
}

/// Words for a scheme.
pub fn holdout_words(f: Folds) -> String {
    match f {
        Folds::KFold { k, .. } => format!("{k}-fold over poses"),
        Folds::LeaveOnePlaneOut => "leave one plane out".into(),
    }
}

/// One line per vote for the explanation.
pub(crate) fn vote_line(v: &Vote) -> String {
    if !v.voted {
        return format!(
            "{}: did not vote (no training fold identifies the chosen candidate)",
            holdout_words(v.holdout)
        );
    }
    format!(
        "{} ({} of {} folds counted): held-out {:.4} mm vs nominal {:.4} mm — {}; attested nominal error {:.4} mm",
        holdout_words(v.holdout),
        v.counted_folds,
        v.total_folds,
        v.held_out_rms * 1e3,
        v.nominal_rms * 1e3,
        if v.beats_nominal { "beats nominal" } else { "does NOT beat nominal" },
        v.attested_nominal_error * 1e3
    )
}
