//! The geometric joint Jacobian, for inverse kinematics.

use nalgebra::{DMatrix, Vector3};

use super::Pose;
use super::forward::{check, walk};
use crate::error::Result;
use crate::model::Model;

/// Tool pose and the geometric joint Jacobian (6 × n_joints: linear velocity of the tool point
/// over angular velocity of the tool frame, both in the reference frame) at joints `q` with
/// parameter vector `params` (checked).
pub fn joint_jacobian(model: &Model, params: &[f64], q: &[f64]) -> Result<(Pose, DMatrix<f64>)> {
    check(model, params, q)?;
    let mut jac = DMatrix::zeros(6, model.n_joints());
    let mut at: Vec<(usize, bool, Vector3<f64>, Vector3<f64>)> = Vec::with_capacity(model.n_joints());
    let pose = walk(model, params, q, |k, pose| {
        let m = &model.motions[k];
        if let Some(j) = m.joint {
            at.push((j, m.rotation, pose.world_axis(m.axis), pose.translation));
        }
    });
    for (j, rotation, w, o) in at {
        if rotation {
            let lin = w.cross(&(pose.translation - o));
            jac.fixed_view_mut::<3, 1>(0, j).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, j).copy_from(&w);
        } else {
            jac.fixed_view_mut::<3, 1>(0, j).copy_from(&w);
        }
    }
    Ok((pose, jac))
}
