//! Forward kinematics: the tool pose from a walk along the chain, and the tool point from the
//! compiled chain of a [`Workspace`] (the residual hot path).

use nalgebra::Vector3;

use super::{Pose, Workspace};
use crate::error::{Error, Result};
use crate::model::{Elementary, Model};
use crate::trig::sin_cos;

/// Tool pose at joints `q` with parameter vector `params` (checked: a wrong length or a
/// non-finite joint is an error). Pass [`Model::values`] for the nominal model.
pub fn tool_pose(model: &Model, params: &[f64], q: &[f64]) -> Result<Pose> {
    check(model, params, q)?;
    Ok(walk(model, params, q, |_, _| {}))
}

/// Tool point at joints `q` from the chain compiled in `ws` (compiled here when `params` or the
/// model changed). Hot path of residual evaluation: unchecked beyond debug assertions.
#[inline]
pub fn tool_point(model: &Model, params: &[f64], ws: &mut Workspace, q: &[f64]) -> Vector3<f64> {
    ws.sweep(model, params, q, [])
}

/// Rejects a parameter vector of the wrong length and a joint vector that
/// [`Model::check_joints`] refuses: the checks of the public, non-hot algorithms.
pub(crate) fn check(model: &Model, params: &[f64], q: &[f64]) -> Result<()> {
    check_params(model, params)?;
    model.check_joints(0, q)
}

/// Rejects a parameter vector of the wrong length.
pub(crate) fn check_params(model: &Model, params: &[f64]) -> Result<()> {
    if params.len() != model.n_params() {
        return Err(Error::Data(format!(
            "{} parameter values given, the model has {}",
            params.len(),
            model.n_params()
        )));
    }
    Ok(())
}

/// Walks the chain with parameter vector `params` and joints `q`; `visit(k, &pose)` sees the
/// pose before motion `k`. Returns the tool pose. Inputs are assumed checked.
#[inline(always)]
pub(crate) fn walk(model: &Model, params: &[f64], q: &[f64], mut visit: impl FnMut(usize, &Pose)) -> Pose {
    let mut pose = Pose::identity();
    for (k, (m, &value)) in model.motions.iter().zip(params).enumerate() {
        visit(k, &pose);
        let Elementary { rotation, axis, joint } = *m;
        let v = match joint {
            Some(j) => value + q[j],
            None => value,
        };
        if !rotation {
            pose.translate(axis, v);
        } else {
            let (s, c) = sin_cos(v);
            pose.rotate(axis, s, c);
        }
    }
    pose
}
