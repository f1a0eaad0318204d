//! Where every joint's axis lies in the world at a configuration.

use nalgebra::Vector3;

use super::forward::{check, walk};
use crate::error::Result;
use crate::model::Model;

/// World direction and a point of every joint's axis (`(axis, point)`, chain order) at joints
/// `q` with parameter vector `params` (checked).
pub fn joint_axes(model: &Model, params: &[f64], q: &[f64]) -> Result<Vec<(Vector3<f64>, Vector3<f64>)>> {
    check(model, params, q)?;
    let mut out = Vec::with_capacity(model.n_joints());
    walk(model, params, q, |k, pose| {
        let m = &model.motions[k];
        if m.joint.is_some() {
            out.push((pose.world_axis(m.axis), pose.translation));
        }
    });
    Ok(out)
}
