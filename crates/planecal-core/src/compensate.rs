//! Compensation: use a calibrated model to reach targets accurately.
//!
//! - Joint space: joints that put the calibrated model's tool on the target, found by IK of the
//!   calibrated model seeded with the nominal model's solution, so the branch stays the same.
//! - Cartesian: for controllers that convert targets with their own nominal model, the corrected
//!   target is where the *nominal* model puts the tool at the calibrated joints; the controller's
//!   nominal IK of it then returns those joints. Each correction is checked by running that
//!   nominal IK; targets that cannot be corrected are reported, never passed through.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::ik::{self, IkOptions, IkTarget};
use crate::model::Model;

/// How close (m) the calibrated tool must come to the target when the controller's nominal IK
/// converts a corrected target, for the correction to count as safe.
pub const CARTESIAN_TOLERANCE: f64 = 1e-6;

/// Result for one target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Compensation {
    /// Index of the target.
    pub target: usize,
    /// Joints to command (joint-space compensation), if found.
    pub joints: Option<Vec<f64>>,
    /// Joints the nominal model would have used.
    pub nominal_joints: Option<Vec<f64>>,
    /// Corrected tool point for a controller using the nominal model (Cartesian compensation).
    pub corrected_point: Option<Vector3<f64>>,
    /// Corrected tool axis, when the target constrains it.
    pub corrected_axis: Option<Vector3<f64>>,
    /// Remaining position error of the calibrated model at `joints` (m).
    pub residual: f64,
    /// Why the target could not be compensated.
    pub problem: Option<String>,
}

/// Compensates every target, in order. The nominal IK of each target starts from the previous
/// target's nominal solution (as a controller moving along the targets would), the first from
/// `seed` (e.g. the robot's home pose).
pub fn compensate(nominal: &Model, calibrated: &Model, targets: &[IkTarget], seed: &[f64], options: &IkOptions) -> Result<Vec<Compensation>> {
    options.validate()?;
    nominal.check_joints(0, seed)?;
    calibrated.check_joints(0, seed)?;
    // A target the solver cannot use is an error, never a row of seed joints.
    for (i, t) in targets.iter().enumerate() {
        t.validate().map_err(|(field, why)| Error::Data(format!("target {i} ({field}): {why}")))?;
    }
    let (vn, vc) = (nominal.values(), calibrated.values());
    let mut rng = crate::simulate::stream_rng(0, &[0xC0]);
    let strict = IkOptions { restarts: 0, ..*options };
    let mut out = Vec::with_capacity(targets.len());
    let mut start = seed.to_vec();
    for (i, t) in targets.iter().enumerate() {
        let mut c = Compensation { target: i, joints: None, nominal_joints: None, corrected_point: None, corrected_axis: None, residual: f64::NAN, problem: None };
        let Some(nom) = ik::solve(nominal, vn, t, &start, options, &mut rng) else {
            c.problem = Some("out of reach of the nominal model, or only near a singularity".into());
            out.push(c);
            continue;
        };
        start.clone_from(&nom.joints);
        // Same branch: the calibrated IK starts from the nominal solution, without restarts.
        let Some(cal) = ik::solve_from(calibrated, vc, t, &nom.joints, &strict) else {
            c.nominal_joints = Some(nom.joints);
            c.problem = Some("the calibrated model cannot reach the target on the nominal branch (out of reach, at a joint limit or near a singularity)".into());
            out.push(c);
            continue;
        };
        let pose = crate::kinematics::tool_pose(nominal, vn, &cal.joints)?;
        let corrected = IkTarget { point: pose.translation, axis: t.axis.map(|_| pose.rotation.column(2).into_owned()) };
        // What the controller will do with the corrected target: its nominal IK must bring the
        // calibrated tool onto the true target (a redundant arm may pick other joints).
        match ik::solve_from(nominal, vn, &corrected, &nom.joints, &strict) {
            Some(check) if (crate::kinematics::tool_pose(calibrated, vc, &check.joints)?.translation - t.point).norm() < CARTESIAN_TOLERANCE => {
                c.corrected_point = Some(corrected.point);
                c.corrected_axis = corrected.axis;
            }
            _ => c.problem = Some("the nominal model's IK of the corrected target leaves the branch: Cartesian correction unsafe here".into()),
        }
        c.residual = cal.position_error;
        c.joints = Some(cal.joints);
        c.nominal_joints = Some(nom.joints);
        out.push(c);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_target_is_an_error_naming_it_never_seed_joints() {
        let m = crate::model::scara_rrp().unwrap();
        let ok = IkTarget { point: Vector3::new(0.5, 0.1, 0.2), axis: None };
        for bad in [
            IkTarget { point: Vector3::new(f64::NAN, 0.1, 0.2), axis: None },
            IkTarget { point: Vector3::new(0.5, f64::INFINITY, 0.2), axis: None },
            IkTarget { point: Vector3::new(0.5, 0.1, 0.2), axis: Some(Vector3::new(0.0, f64::NAN, 1.0)) },
            IkTarget { point: Vector3::new(0.5, 0.1, 0.2), axis: Some(Vector3::new(0.0, 0.0, 2.0)) },
        ] {
            let err = compensate(&m, &m, &[ok, bad], &[0.3, 0.5, 0.1], &IkOptions::default()).unwrap_err().to_string();
            assert!(err.contains("target 1"), "{err}");
        }
        let nan_options = IkOptions { min_singular_value: f64::NAN, ..IkOptions::default() };
        assert!(compensate(&m, &m, &[ok], &[0.3, 0.5, 0.1], &nan_options).is_err());
    }
}
