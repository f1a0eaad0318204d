//! Numerical inverse kinematics: damped least squares on the tool point and, optionally, the
//! direction of the tool axis (the tool frame's z axis), within joint limits, from several starts.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use rand::Rng;

use crate::error::{Error, Result};
use crate::model::Model;

/// What the tool should do: be at `point`, with its z axis along `axis` if given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkTarget {
    /// Tool point (m).
    pub point: Vector3<f64>,
    /// Unit direction of the tool's z axis, if constrained.
    pub axis: Option<Vector3<f64>>,
}

/// Largest deviation from unit length accepted for a target axis (a direction read from a
/// file with a few decimals is not exactly unit; a vector this far off is not a direction).
pub(crate) const AXIS_NORM_TOLERANCE: f64 = 1e-3;

impl IkTarget {
    /// Checks that the target can be solved for: a finite point and, if given, a finite unit
    /// axis. A NaN target would make every comparison of the solver false and end at the
    /// seed, reported as a solution. Errors name the field (`x`…`az`) and say why.
    pub fn validate(&self) -> std::result::Result<(), (&'static str, String)> {
        for (field, v) in ["x", "y", "z"].into_iter().zip(self.point.iter()) {
            if !v.is_finite() {
                return Err((field, format!("the target point is not finite ({v})")));
            }
        }
        if let Some(a) = self.axis {
            for (field, v) in ["ax", "ay", "az"].into_iter().zip(a.iter()) {
                if !v.is_finite() {
                    return Err((field, format!("the target axis is not finite ({v})")));
                }
            }
            if (a.norm() - 1.0).abs() > AXIS_NORM_TOLERANCE {
                return Err(("ax", format!("the target axis is not a unit vector (norm {:.6})", a.norm())));
            }
        }
        Ok(())
    }
}

/// Settings of the solver.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkOptions {
    /// Iterations per start.
    pub max_iterations: usize,
    /// Position tolerance (m); the axis tolerance is the same number in radians.
    pub tolerance: f64,
    /// Random starts tried after the seed.
    pub restarts: usize,
    /// Reject solutions whose joint Jacobian has a smallest singular value below this (the
    /// rows of the axis constraint count in rad, the position rows in m).
    pub min_singular_value: f64,
}

impl Default for IkOptions {
    fn default() -> Self {
        IkOptions { max_iterations: 200, tolerance: 1e-11, restarts: 12, min_singular_value: 0.02 }
    }
}

impl IkOptions {
    /// Refuses settings that switch a test off silently: a NaN tolerance or singular-value
    /// floor compares false with everything (a NaN floor would accept singular solutions), a
    /// zero or negative tolerance can never be met, zero iterations never move.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, v: f64, rule: &str| {
            Error::Data(format!("invalid IK option `{field}` = {v}: it must be {rule}"))
        };
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(bad("tolerance", self.tolerance, "a positive finite number (m)"));
        }
        if !(self.min_singular_value.is_finite() && self.min_singular_value >= 0.0) {
            return Err(bad("min_singular_value", self.min_singular_value, "a finite number ≥ 0"));
        }
        if self.max_iterations == 0 {
            return Err(bad("max_iterations", 0.0, "at least 1"));
        }
        Ok(())
    }
}

/// A converged solution.
#[derive(Clone, Debug, PartialEq)]
pub struct IkSolution {
    /// Joint values.
    pub joints: Vec<f64>,
    /// Remaining position error (m).
    pub position_error: f64,
    /// Smallest singular value of the constrained joint Jacobian at the solution.
    pub min_singular_value: f64,
}

/// Largest joint change of one iteration (rad or m).
const MAX_JOINT_STEP: f64 = 0.4;

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    v.cross_matrix()
}

/// Constraint error and its Jacobian at `q`. A `q` the kinematics refuses (a step gone
/// non-finite) gives a NaN error, which no convergence test accepts.
fn linearize(model: &Model, values: &[f64], target: &IkTarget, q: &[f64]) -> (DVector<f64>, DMatrix<f64>) {
    let n = q.len();
    let rows = if target.axis.is_some() { 6 } else { 3 };
    let Ok((pose, jac)) = crate::kinematics::joint_jacobian(model, values, q) else {
        return (DVector::from_element(rows, f64::NAN), DMatrix::from_element(rows, n, f64::NAN));
    };
    let mut e = DVector::zeros(rows);
    let mut a = DMatrix::zeros(rows, n);
    e.fixed_rows_mut::<3>(0).copy_from(&(target.point - pose.translation));
    a.view_mut((0, 0), (3, n)).copy_from(&jac.view((0, 0), (3, n)));
    if let Some(axis) = target.axis {
        let z = pose.rotation.column(2).into_owned();
        // f = z × a → 0; ḟ = (ω × z) × a = [a]×[z]× ω.
        e.fixed_rows_mut::<3>(3).copy_from(&(-z.cross(&axis)));
        let m = skew(&axis) * skew(&z);
        a.view_mut((3, 0), (3, n)).copy_from(&(m * jac.view((3, 0), (3, n))));
    }
    (e, a)
}

/// Solves from `seed` only. `values` are the model's parameter values to use.
pub fn solve_from(
    model: &Model,
    values: &[f64],
    target: &IkTarget,
    seed: &[f64],
    options: &IkOptions,
) -> Option<IkSolution> {
    solve_from_cancellable(model, values, target, seed, options, &|| false).unwrap_or(None)
}

/// [`solve_from`] that asks `cancelled` before every iteration and stops with
/// [`Error::Cancelled`] when it says yes.
fn solve_from_cancellable(
    model: &Model,
    values: &[f64],
    target: &IkTarget,
    seed: &[f64],
    options: &IkOptions,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<IkSolution>> {
    let limits: Vec<(f64, f64)> = model.joints().iter().map(|j| j.limits).collect();
    let clamp = |q: &mut [f64]| q.iter_mut().zip(&limits).for_each(|(v, l)| *v = v.clamp(l.0, l.1));
    let mut q = seed.to_vec();
    clamp(&mut q);
    let (mut e, mut a) = linearize(model, values, target, &q);
    let mut lambda = 1e-3;
    for _ in 0..options.max_iterations {
        if cancelled() {
            return Err(Error::Cancelled);
        }
        if e.amax() < options.tolerance {
            break;
        }
        let n = q.len();
        let lhs = a.transpose() * &a + DMatrix::identity(n, n) * (lambda * lambda);
        let Some(chol) = lhs.cholesky() else { return Ok(None) };
        let step = chol.solve(&(a.transpose() * &e));
        // Far from the solution the linear model is poor: cap the largest joint move.
        let shrink = (MAX_JOINT_STEP / step.amax()).min(1.0);
        let mut trial: Vec<f64> = q.iter().zip(step.iter()).map(|(x, d)| x + shrink * d).collect();
        clamp(&mut trial);
        let (e2, a2) = linearize(model, values, target, &trial);
        if e2.norm() < e.norm() {
            (q, e, a) = (trial, e2, a2);
            lambda = (lambda / 3.0).max(1e-9);
        } else {
            lambda *= 4.0;
            if lambda > 1e6 {
                break;
            }
        }
    }
    // Written so that a NaN error (a non-finite target or model) fails the test too.
    let accept = options.tolerance.max(1e-14) * 10.0;
    if !e.iter().all(|x| x.abs() < accept) {
        return Ok(None);
    }
    // The axis rows constrain two directions only (a spin about the axis leaves z × a alone),
    // so the smallest structurally possible singular value is the one to judge by.
    let mut sv: Vec<f64> = a.clone().singular_values().iter().copied().collect();
    sv.sort_by(|x, y| y.total_cmp(x));
    let constraints = if target.axis.is_some() { 5 } else { 3 };
    let smin = sv.get(constraints.min(q.len()).saturating_sub(1)).copied().unwrap_or(0.0);
    if smin < options.min_singular_value {
        return Ok(None);
    }
    Ok(Some(IkSolution { position_error: e.fixed_rows::<3>(0).norm(), joints: q, min_singular_value: smin }))
}

/// Solves from `seed`, then from random starts within the limits (±π for unlimited joints),
/// returning the first converged, non-singular solution.
pub fn solve(
    model: &Model,
    values: &[f64],
    target: &IkTarget,
    seed: &[f64],
    options: &IkOptions,
    rng: &mut impl Rng,
) -> Option<IkSolution> {
    // Never cancelled, so the only error cannot occur.
    solve_cancellable(model, values, target, seed, options, rng, &|| false).unwrap_or(None)
}

/// [`solve`] that asks `cancelled` before every iteration of every start (a long search —
/// many restarts or iterations — stays interruptible) and stops with [`Error::Cancelled`].
pub fn solve_cancellable(
    model: &Model,
    values: &[f64],
    target: &IkTarget,
    seed: &[f64],
    options: &IkOptions,
    rng: &mut impl Rng,
    cancelled: &dyn Fn() -> bool,
) -> Result<Option<IkSolution>> {
    if let Some(s) = solve_from_cancellable(model, values, target, seed, options, cancelled)? {
        return Ok(Some(s));
    }
    for _ in 0..options.restarts {
        let start: Vec<f64> = model
            .joints()
            .iter()
            .map(|j| {
                let (lo, hi) = (j.limits.0.max(-std::f64::consts::PI), j.limits.1.min(std::f64::consts::PI));
                if lo < hi { rng.random_range(lo..hi) } else { lo }
            })
            .collect();
        if let Some(s) = solve_from_cancellable(model, values, target, &start, options, cancelled)? {
            return Ok(Some(s));
        }
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use std::cell::Cell;

    use super::*;

    #[test]
    fn a_nan_target_has_no_solution() {
        let m = crate::model::scara_rrp().unwrap();
        let t = IkTarget { point: Vector3::new(f64::NAN, 0.1, 0.2), axis: None };
        assert_eq!(solve_from(&m, m.values(), &t, &[0.3, 0.5, 0.1], &IkOptions::default()), None);
    }

    #[test]
    fn a_cancelled_search_stops_at_the_next_iteration() {
        let m = crate::model::puma560(crate::model::PumaOptions::default()).unwrap();
        // Out of reach: every restart would run.
        let t = IkTarget { point: Vector3::new(5.0, 0.0, 0.0), axis: None };
        let options = IkOptions { restarts: 1_000_000, ..IkOptions::default() };
        let calls = Cell::new(0usize);
        let cancelled = || {
            calls.set(calls.get() + 1);
            calls.get() > 50
        };
        let mut rng = crate::simulate::stream_rng(0, &[]);
        let r = solve_cancellable(&m, m.values(), &t, &[0.0; 6], &options, &mut rng, &cancelled);
        assert!(matches!(r, Err(Error::Cancelled)), "{r:?}");
        assert_eq!(calls.get(), 51);
    }

    #[test]
    fn nan_or_non_positive_options_are_refused() {
        for o in [
            IkOptions { tolerance: f64::NAN, ..IkOptions::default() },
            IkOptions { tolerance: 0.0, ..IkOptions::default() },
            IkOptions { min_singular_value: f64::NAN, ..IkOptions::default() },
            IkOptions { min_singular_value: -1.0, ..IkOptions::default() },
            IkOptions { max_iterations: 0, ..IkOptions::default() },
        ] {
            assert!(o.validate().is_err(), "{o:?}");
        }
        assert!(IkOptions::default().validate().is_ok());
    }
}
