//! Levenberg–Marquardt on the active columns of a calibration problem.
//!
//! Each iteration factors `[J | r]` once (QR), so `R` and `Qᵀr` come together; trial steps for
//! different damping then solve only the small `[R; √λ·D] δ = [−Qᵀr; 0]` — never `(JᵀJ)⁻¹`.
//! `D` holds running maxima of the column norms (Moré's scaling), so the damping is unit-free.
//! Damping follows Nielsen's gain-ratio rule.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::measure::{ColumnKind, Estimate, Problem, Reduced};

/// Stopping rules. All tolerances are relative.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LmOptions {
    /// Iteration cap.
    pub max_iterations: usize,
    /// Stop when both actual and predicted relative cost reductions fall below this.
    pub cost_tolerance: f64,
    /// Stop when the scaled step is below this fraction of the scaled estimate.
    pub step_tolerance: f64,
    /// Stop when the largest scaled gradient component, relative to the residual norm, is below this.
    pub gradient_tolerance: f64,
    /// A fit that moves a length further than this from the start (m) has run away.
    pub max_length_change: f64,
    /// A fit that moves an angle further than this from the start (rad) has run away.
    pub max_angle_change: f64,
}

impl Default for LmOptions {
    fn default() -> Self {
        LmOptions {
            max_iterations: 100,
            cost_tolerance: 1e-14,
            step_tolerance: 1e-12,
            gradient_tolerance: 1e-12,
            max_length_change: 0.25,
            max_angle_change: 0.7,
        }
    }
}

/// Why the iteration stopped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", content = "reason", rename_all = "snake_case")]
pub(crate) enum Stop {
    /// A stopping rule was met (which one in words).
    Converged(String),
    /// The iteration cap was reached.
    IterationCap,
    /// The estimate ran away or became non-finite.
    Diverged(String),
}

/// Starting damping λ: small against the scaled `JᵀJ` (Moré's `D` makes its diagonal ≈ 1), so
/// the first step is nearly Gauss–Newton; the gain ratio adjusts it from there.
const INITIAL_DAMPING: f64 = 1e-6;
/// Floor of a column scale `D_j`: a column of zeros (an unknown nothing moves yet) must not
/// divide by zero; any positive value far below real column norms does.
const SCALE_FLOOR: f64 = 1e-300;
/// Damping beyond which a step that cannot be solved counts as a run-away: λ·D² then swamps
/// `RᵀR` by far more than the precision of doubles, so larger λ changes nothing.
const MAX_DAMPING_UNSOLVABLE: f64 = 1e20;
/// Damping beyond which a rejected step means the minimum is reached: the step is then a
/// gradient step shorter than round-off of any real estimate.
const MAX_DAMPING: f64 = 1e16;

/// Outcome of one LM run.
#[derive(Clone, Debug)]
pub(crate) struct LmRun {
    pub estimate: Estimate,
    pub stop: Stop,
    pub iterations: usize,
    pub cost_history: Vec<f64>,
    /// A reduction whose `R` serves the covariance at `estimate`, and the cost there: the
    /// reduction at `estimate` when the run ended at the point it last reduced (gradient or
    /// step test, no further decrease, iteration cap), or the one the last step was solved from
    /// when that step met the cost tolerance (it changed the cost by less than the tolerance of
    /// the fit itself, so the Jacobian there is the same to that tolerance). Either way the
    /// covariance needs no further pass over the data. (`qtr` belongs to the reduced point.)
    pub factor: Option<Reduced>,
    /// The unweighted residuals at `estimate`, when the run evaluated them there (every accepted
    /// step does; a run that never moved did not): the report's residuals need no further pass.
    pub residuals: Option<Vec<f64>>,
}

impl LmRun {
    /// How a run ends: where it stopped, why, after how many iterations, the cost history and the
    /// reduction at the end point when it has one.
    fn ended(
        estimate: Estimate,
        stop: Stop,
        iterations: usize,
        cost_history: Vec<f64>,
        factor: Option<Reduced>,
        residuals: Option<Vec<f64>>,
    ) -> LmRun {
        LmRun { estimate, stop, iterations, cost_history, factor, residuals }
    }

    /// A run that converged at the point it last reduced, for the reason `why`: `factor` is the
    /// reduction there (gradient and step tests, no further decrease).
    fn converged_at(
        estimate: Estimate,
        why: &str,
        iterations: usize,
        cost_history: Vec<f64>,
        factor: Reduced,
        residuals: Option<Vec<f64>>,
    ) -> LmRun {
        LmRun::ended(estimate, Stop::Converged(why.into()), iterations, cost_history, Some(factor), residuals)
    }
}

/// Runs LM from `start`, moving only `active` columns, rows weighted by `sqrt_w` (or 1).
/// `first`, if given, is the reduction at `start` with these columns and weights.
pub(crate) fn run(
    problem: &Problem<'_>,
    start: &Estimate,
    active: &[usize],
    sqrt_w: Option<&[f64]>,
    first: Option<Reduced>,
    opt: &LmOptions,
) -> LmRun {
    run_speculating(problem, start, active, sqrt_w, first, opt, true)
}

/// [`run`], reducing at each trial point beside its residuals when `speculate` (see
/// [`try_step`]); without, the plain iteration, which the tests hold the speculating one to.
fn run_speculating(
    problem: &Problem<'_>,
    start: &Estimate,
    active: &[usize],
    sqrt_w: Option<&[f64]>,
    first: Option<Reduced>,
    opt: &LmOptions,
    speculate: bool,
) -> LmRun {
    let k = active.len();
    let kinds = problem.layout.column_kinds(problem.model);
    let mut est = start.clone();
    let mut dscale = vec![0.0f64; k];
    let mut lambda: f64 = INITIAL_DAMPING;
    let mut nu = 2.0;
    let mut history = vec![];

    // Total step per active column, for the run-away rule.
    let mut moved = vec![0.0f64; k];
    let mut iterations = 0;
    // The reduction at `est` when it is already made (given, or by the accepted trial).
    let mut reduced_at_est = first;
    // Residuals at `est`, once a step has been accepted.
    let mut at_est: Option<Vec<f64>> = None;
    loop {
        let reduced = reduced_at_est.take().unwrap_or_else(|| problem.reduce(&est, active, None, sqrt_w));
        let cost = reduced.cost;
        if !cost.is_finite() {
            return LmRun::ended(
                est,
                Stop::Diverged("the residuals became non-finite".into()),
                iterations,
                history,
                None,
                None,
            );
        }
        history.push(cost);
        if k == 0 {
            return LmRun::ended(
                est,
                Stop::Converged("no unknown to estimate".into()),
                iterations,
                history,
                None,
                at_est,
            );
        }
        if iterations >= opt.max_iterations {
            return LmRun::ended(est, Stop::IterationCap, iterations, history, Some(reduced), at_est);
        }
        iterations += 1;
        // R and Qᵀr of [W·J_active | W·r], streamed over row blocks.
        let (rmat, qtr) = (reduced.r, reduced.qtr);
        for (j, d) in dscale.iter_mut().enumerate().take(k) {
            *d = d.max(rmat.column(j).norm()).max(SCALE_FLOOR);
        }
        if gradient_small(&rmat, &qtr, &dscale, cost, opt.gradient_tolerance) {
            let factor = Reduced { r: rmat, qtr, cost };
            return LmRun::converged_at(est, "gradient below tolerance", iterations, history, factor, at_est);
        }
        // Inner loop: find an accepted step.
        loop {
            let Some(delta) = damped_step(&rmat, &qtr, &dscale, lambda) else {
                lambda *= nu;
                nu *= 2.0;
                if lambda > MAX_DAMPING_UNSOLVABLE {
                    return LmRun::ended(
                        est,
                        Stop::Diverged("the damped step could not be solved".into()),
                        iterations,
                        history,
                        None,
                        None,
                    );
                }
                continue;
            };
            let dnorm = (0..k).map(|j| (dscale[j] * delta[j]).powi(2)).sum::<f64>().sqrt();
            let xnorm = scaled_estimate_norm(problem, &est, active, &dscale);
            if dnorm <= opt.step_tolerance * (xnorm + opt.step_tolerance) {
                // The step would move the estimate by less than the fit's own tolerance: the
                // estimate is converged, and trying the step (a pass over the data) could only
                // accept or refuse a change below it. `R` is the one at the estimate.
                let factor = Reduced { r: rmat, qtr, cost };
                return LmRun::converged_at(est, "step below tolerance", iterations, history, factor, at_est);
            }
            let predicted = predicted_decrease(&rmat, &qtr, &delta);
            // The reduction at the trial point is probably not needed when the predicted
            // decrease is round-off: the actual one is round-off too, of either sign, so the
            // trial is as likely rejected (λ grows, a new trial) as it ends the run.
            let speculate = speculate && predicted > opt.cost_tolerance * cost;
            let (trial, cost_trial, r_trial, reduced_trial) =
                try_step(problem, &est, active, &delta, sqrt_w, speculate);
            let actual = cost - cost_trial;
            if cost_trial.is_finite() && actual > 0.0 && predicted > 0.0 {
                let rho = actual / predicted;
                for j in 0..k {
                    moved[j] += delta[j];
                }
                if let Some(why) = runaway(problem, &moved, active, &kinds, opt) {
                    return LmRun::ended(trial, Stop::Diverged(why), iterations, history, None, None);
                }
                est = trial;
                at_est = Some(r_trial);
                reduced_at_est = reduced_trial;
                lambda *= (1.0 / 3.0f64).max(1.0 - (2.0 * rho - 1.0).powi(3));
                nu = 2.0;
                if actual <= opt.cost_tolerance * cost && predicted <= opt.cost_tolerance * cost {
                    history.push(cost_trial);
                    let factor = Some(Reduced { r: rmat, qtr, cost: cost_trial });
                    let why = Stop::Converged("relative cost reduction below tolerance".into());
                    return LmRun::ended(est, why, iterations, history, factor, at_est);
                }
                break;
            }
            // A rejected step whose predicted and actual changes are both round-off: the
            // minimum is reached (MINPACK's test on every trial); raising λ further only
            // repeats it.
            let at_minimum = cost_trial.is_finite()
                && predicted.abs() <= opt.cost_tolerance * cost
                && actual.abs() <= opt.cost_tolerance * cost;
            if at_minimum || !cost_trial.is_finite() || lambda > MAX_DAMPING {
                // No decrease is possible any more: we sit at a minimum to working precision.
                let factor = Reduced { r: rmat, qtr, cost };
                let why = "no further decrease at working precision";
                return LmRun::converged_at(est, why, iterations, history, factor, at_est);
            }
            lambda *= nu;
            nu *= 2.0;
        }
    }
}

/// The gradient test: the largest scaled gradient component `|(RᵀQᵀr)_j| / D_j` is below
/// `tol` relative to the residual norm (and the largest scale, at least 1), or the residual is 0.
fn gradient_small(rmat: &DMatrix<f64>, qtr: &DVector<f64>, dscale: &[f64], cost: f64, tol: f64) -> bool {
    let grad = rmat.transpose() * qtr;
    let rnorm = (2.0 * cost).sqrt();
    let gmax = (0..dscale.len()).map(|j| (grad[j] / dscale[j]).abs()).fold(0.0, f64::max);
    rnorm == 0.0 || gmax <= tol * rnorm * dscale.iter().copied().fold(0.0, f64::max).max(1.0)
}

/// The estimate after step `delta` on the active columns, its cost ½Σwr², its (unweighted)
/// residuals and, if `reduce`, the reduction there.
///
/// The reduction is speculative: it is the next iteration's if the step is accepted, and it
/// walks the rows the residuals need anyway (the tool point is the sweep's first half), so an
/// accepted step costs one pass over the data instead of a residual pass and a reduction; a
/// rejected one wastes it. The residuals and the cost are bit for bit those of a residual pass,
/// and the reduction those of [`Problem::reduce`] at the trial point, so the run is the same
/// either way.
fn try_step(
    problem: &Problem<'_>,
    est: &Estimate,
    active: &[usize],
    delta: &DVector<f64>,
    sqrt_w: Option<&[f64]>,
    reduce: bool,
) -> (Estimate, f64, Vec<f64>, Option<Reduced>) {
    let mut full = vec![0.0; problem.n_cols()];
    for (j, &c) in active.iter().enumerate() {
        full[c] = delta[j];
    }
    let trial = est.step(problem.layout, &full);
    let mut r = vec![0.0; problem.n_rows()];
    let reduced = if reduce {
        Some(problem.reduce_with_residuals(&trial, active, sqrt_w, &mut r))
    } else {
        problem.residuals(&trial, &mut r);
        None
    };
    let cost = 0.5 * r.iter().enumerate().map(|(i, x)| sqrt_w.map_or(1.0, |w| w[i] * w[i]) * x * x).sum::<f64>();
    (trial, cost, r, reduced)
}

/// The LM step for damping `lambda`: the least-squares solution of `[R; √λ·D] δ = [−Qᵀr; 0]`
/// (an orthogonal triangularisation of the stacked matrix, never `(JᵀJ + λD²)⁻¹`); `None` when
/// it cannot be solved.
///
/// `R` is already triangular and `√λ·D` diagonal, so Givens rotations fold each damping row into
/// a copy of `R` (MINPACK's `qrsolv`): about k³ operations, where a dense QR of the 2k × k stack
/// would redo the triangle's work (docs/benchmarks.md has the profile). nalgebra and faer offer
/// only the dense factorisations.
fn damped_step(rmat: &DMatrix<f64>, qtr: &DVector<f64>, dscale: &[f64], lambda: f64) -> Option<DVector<f64>> {
    let k = dscale.len();
    // `R` row by row: each rotation updates a row of the triangle against the damping row, so
    // both are contiguous (and the updates vectorise); the values are those of a column-major
    // walk, elementwise the same operations.
    let mut tri = vec![0.0; k * k];
    for i in 0..k {
        for j in i..k {
            tri[i * k + j] = rmat[(i, j)];
        }
    }
    let mut rhs: Vec<f64> = qtr.iter().map(|x| -x).collect();
    let mut row = vec![0.0; k];
    for j in 0..k {
        row.fill(0.0);
        row[j] = lambda.sqrt() * dscale[j];
        // The damping row's right-hand side is 0; the rotations mix it with R's.
        let mut row_rhs = 0.0;
        for c in j..k {
            if row[c] == 0.0 {
                continue;
            }
            let (cos, sin) = givens(tri[c * k + c], row[c]);
            for (t, r) in tri[c * k + c..(c + 1) * k].iter_mut().zip(&mut row[c..]) {
                let (x, y) = (*t, *r);
                *t = cos * x + sin * y;
                *r = cos * y - sin * x;
            }
            let (x, y) = (rhs[c], row_rhs);
            rhs[c] = cos * x + sin * y;
            row_rhs = cos * y - sin * x;
        }
    }
    // Back substitution by columns, as nalgebra's `solve_upper_triangular` (the same sums).
    for i in (0..k).rev() {
        let diagonal = tri[i * k + i];
        if diagonal == 0.0 {
            return None;
        }
        let coeff = rhs[i] / diagonal;
        rhs[i] = coeff;
        for r in 0..i {
            rhs[r] += -coeff * tri[r * k + i];
        }
    }
    Some(DVector::from_vec(rhs))
}

/// The rotation `(cos, sin)` that maps `(a, b)` to `(√(a² + b²), 0)`.
fn givens(a: f64, b: f64) -> (f64, f64) {
    let r = a.hypot(b);
    (a / r, b / r)
}

/// ‖D·x‖ over the active robot columns of the estimate, the scale of the step test. Plane
/// columns count 0: a plane's coordinates are increments of a retraction about its current
/// pose, so they are 0 at the estimate.
fn scaled_estimate_norm(problem: &Problem<'_>, est: &Estimate, active: &[usize], dscale: &[f64]) -> f64 {
    active
        .iter()
        .enumerate()
        .map(|(j, &c)| {
            let v = if c < problem.layout.robot.len() { est.values[problem.layout.robot[c]] } else { 0.0 };
            (dscale[j] * v).powi(2)
        })
        .sum::<f64>()
        .sqrt()
}

/// Decrease of the cost ½‖J δ + r‖² predicted by the linear model, from `R` and `Qᵀr`:
/// ½‖Qᵀr‖² − ½‖Rδ + Qᵀr‖². Only the part of the residual in the columns' range can be
/// reduced; the rest of the cost is out of reach of any step and must not enter the gain ratio.
fn predicted_decrease(r: &DMatrix<f64>, qtr: &DVector<f64>, delta: &DVector<f64>) -> f64 {
    0.5 * (qtr.norm_squared() - (r * delta + qtr).norm_squared())
}

/// Why the fit has run away, naming the first active column moved beyond its limit (the names
/// are made only then: a fit that stays in bounds never needs them).
fn runaway(
    problem: &Problem<'_>,
    moved: &[f64],
    active: &[usize],
    kinds: &[ColumnKind],
    opt: &LmOptions,
) -> Option<String> {
    for (j, &c) in active.iter().enumerate() {
        let (limit, unit) = match kinds[c] {
            ColumnKind::Length | ColumnKind::PlaneOffset => (opt.max_length_change, "m"),
            ColumnKind::Angle | ColumnKind::PlaneTilt => (opt.max_angle_change, "rad"),
        };
        if !moved[j].is_finite() || moved[j].abs() > limit {
            let names = problem.layout.column_names(problem.model, problem.data);
            return Some(format!("{} moved {:.3} {unit} from its start (limit {limit} {unit})", names[c], moved[j]));
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The dense form of [`damped_step`]: the QR of the stacked `[R; √λ·D]`.
    fn dense_step(rmat: &DMatrix<f64>, qtr: &DVector<f64>, dscale: &[f64], lambda: f64) -> Option<DVector<f64>> {
        let k = dscale.len();
        let big = DMatrix::from_fn(2 * k, k, |i, j| {
            if i < k {
                rmat[(i, j)]
            } else if i - k == j {
                lambda.sqrt() * dscale[j]
            } else {
                0.0
            }
        });
        let rhs = DVector::from_fn(2 * k, |i, _| if i < k { -qtr[i] } else { 0.0 });
        let qr = big.qr();
        let mut qtb = rhs;
        qr.q_tr_mul(&mut qtb);
        qr.r().solve_upper_triangular(&qtb.rows(0, k).into_owned())
    }

    proptest! {
        /// The Givens step equals the dense QR's, for triangular factors with columns of very
        /// different sizes (and some dependent), damping from Gauss–Newton to gradient steps,
        /// and a column scale of 0 (an unknown nothing moves yet).
        #[test]
        fn the_givens_step_is_the_dense_qr_step(
            k in 1usize..12,
            entries in prop::collection::vec(-1.0..1.0f64, 144),
            sizes in prop::collection::vec(-6.0..3.0f64, 12),
            lambda_exp in -12.0..6.0f64,
            zero_scale in prop::option::of(0usize..12),
        ) {
            let rmat = DMatrix::from_fn(k, k, |i, j| if i <= j { entries[i * 12 + j] * 10f64.powf(sizes[j]) } else { 0.0 });
            let qtr = DVector::from_fn(k, |i, _| entries[140 - i]);
            let mut dscale: Vec<f64> = (0..k).map(|j| rmat.column(j).norm().max(SCALE_FLOOR)).collect();
            if let Some(z) = zero_scale.filter(|&z| z < k) {
                dscale[z] = SCALE_FLOOR;
            }
            let lambda = 10f64.powf(lambda_exp);
            let (fast, dense) = (damped_step(&rmat, &qtr, &dscale, lambda), dense_step(&rmat, &qtr, &dscale, lambda));
            prop_assert_eq!(fast.is_some(), dense.is_some());
            if let (Some(f), Some(d)) = (fast, dense) {
                // Both solve the same well-posed damped problem: compare the residuals they leave.
                let cost = |x: &DVector<f64>| (&rmat * x + &qtr).norm_squared() + lambda * (0..k).map(|j| (dscale[j] * x[j]).powi(2)).sum::<f64>();
                prop_assert!((cost(&f) - cost(&d)).abs() <= 1e-10 * qtr.norm_squared(), "{} vs {}", cost(&f), cost(&d));
                let scaled = |x: &DVector<f64>| DVector::from_fn(k, |j, _| dscale[j] * x[j]);
                prop_assert!((scaled(&f) - scaled(&d)).norm() <= 1e-8 * (1.0 + scaled(&d).norm()), "{f} vs {d}");
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(24))]
        /// The reductions made beside the trials' residuals change nothing: the run — estimate,
        /// stop, iterations, costs, final factor and residuals — is bit for bit the plain
        /// iteration's, weighted or not, over perturbed PUMAs touching three planes with some
        /// columns held (so some runs end on the step test, some on the gradient, some after
        /// rejected trials); and the factor and residuals a run hands over are those at its
        /// estimate.
        #[test]
        fn the_speculative_reductions_change_nothing(
            seed in 0u64..10_000,
            touches in 4usize..30,
            held in 0usize..6,
            weighted in any::<bool>(),
            size in prop::sample::select(vec![1e-5, 1e-3, 2e-2]),
        ) {
            use crate::measure::{DataSet, Layout};
            use crate::simulate::{Sampling, perturb, place_touches, stream_rng};
            use rand::Rng;
            let nominal = crate::model::puma560(crate::model::PumaOptions::default()).unwrap();
            let mut rng = stream_rng(seed, &[]);
            let actual = perturb(&nominal, &nominal.free_indices(), size, size, &mut rng).unwrap();
            let planes: Vec<crate::measure::PlaneEntry> = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)]
                .iter()
                .enumerate()
                .map(|(i, &(h, ax, ay))| crate::measure::PlaneEntry {
                    name: format!("P{i}"),
                    plane: crate::measure::Plane::from_height_and_tilts(h, f64::to_radians(ax), f64::to_radians(ay)),
                    estimated: false,
                })
                .collect();
            let mut data = DataSet::new(6, planes.clone());
            for (s, entry) in planes.iter().enumerate() {
                for q in place_touches(&actual, &entry.plane, touches, &Sampling::default(), &mut rng).unwrap().joints {
                    data.add_touch(s, &q).unwrap();
                }
            }
            let layout = Layout::new(&data, nominal.free_indices());
            let problem = Problem::new(&nominal, &data, &layout).unwrap();
            let start = Estimate::initial(&nominal, &data);
            let active: Vec<usize> = (0..problem.n_cols()).filter(|c| c % 6 != held).collect();
            let weights: Option<Vec<f64>> =
                weighted.then(|| (0..problem.n_rows()).map(|_| rng.random_range(0.3..1.0)).collect());
            let opt = LmOptions::default();
            let plain = run_speculating(&problem, &start, &active, weights.as_deref(), None, &opt, false);
            let speculating = run_speculating(&problem, &start, &active, weights.as_deref(), None, &opt, true);
            prop_assert_eq!(format!("{speculating:?}"), format!("{plain:?}"));
            // Every stop but the cost test hands over the reduction at the estimate itself (the
            // covariance's factor), and the residuals there when a step was accepted.
            if let (Stop::Converged(why), Some(factor)) = (&plain.stop, &plain.factor)
                && why != "relative cost reduction below tolerance"
            {
                prop_assert_eq!(factor, &problem.reduce(&plain.estimate, &active, None, weights.as_deref()), "{}", why);
                if let Some(r) = &plain.residuals {
                    let mut expected = vec![0.0; problem.n_rows()];
                    problem.residuals(&plain.estimate, &mut expected);
                    prop_assert_eq!(r, &expected);
                }
            }
        }
    }

    /// The prediction equals the exact decrease of the linear model, also when the residual has
    /// a part outside the columns' range (then ½‖r‖² − ½‖Rδ + Qᵀr‖² would overstate it).
    #[test]
    fn predicted_decrease_is_that_of_the_linear_model() {
        let j = DMatrix::from_fn(9, 3, |i, c| ((i * 7 + c * 3) % 5) as f64 - 1.7 + 0.1 * (i * c) as f64);
        let r = DVector::from_fn(9, |i, _| (i as f64 * 0.37).sin());
        let qr = j.clone().qr();
        let mut qtr = r.clone();
        qr.q_tr_mul(&mut qtr);
        let (rmat, qtr) = (qr.r(), qtr.rows(0, 3).into_owned());
        let delta = DVector::from_vec(vec![0.2, -0.1, 0.05]);
        let exact = 0.5 * (r.norm_squared() - (&j * &delta + &r).norm_squared());
        let predicted = predicted_decrease(&rmat, &qtr, &delta);
        assert!((predicted - exact).abs() <= 1e-12 * r.norm_squared(), "{predicted} vs {exact}");
        let outside = r.norm_squared() - qtr.norm_squared();
        assert!(outside > 0.1, "the residual must reach outside the range for this test to bite ({outside})");
    }
}
