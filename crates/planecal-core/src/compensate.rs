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
pub(crate) const CARTESIAN_TOLERANCE: f64 = 1e-6;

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
/// use planecal_core::{calibrate, compensate, tool_point, FitOptions, IkOptions, IkTarget, Workspace};
///
/// let calibrated = calibrate(&nominal, &data, &FitOptions::default())?.calibrated_model().clone();
/// let home = vec![0.1, -0.5, 0.4, 0.2, 0.6, 0.3];
/// let point = tool_point(&nominal, nominal.values(), &mut Workspace::new(&nominal), &home);
/// let out = compensate(&nominal, &calibrated, &[IkTarget { point, axis: None }], &home, &IkOptions::default())?;
/// // The compensated joints put the actual robot much nearer the point the program meant.
/// let joints = out[0].joints.as_ref().expect("the target is reachable");
/// let error = |q: &[f64]| (tool_point(&actual, actual.values(), &mut Workspace::new(&actual), q) - point).norm();
/// assert!(error(joints) < 0.2 * error(&home), "{:e} m vs {:e} m uncompensated", error(joints), error(&home));
/// # Ok(())
/// # }
/// ```
pub fn compensate(
    nominal: &Model,
    calibrated: &Model,
    targets: &[IkTarget],
    seed: &[f64],
    options: &IkOptions,
) -> Result<Vec<Compensation>> {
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
        let mut c = Compensation {
            target: i,
            joints: None,
            nominal_joints: None,
            corrected_point: None,
            corrected_axis: None,
            residual: f64::NAN,
            problem: None,
        };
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
        let corrected =
            IkTarget { point: pose.translation, axis: t.axis.map(|_| pose.rotation.column(2).into_owned()) };
        // What the controller will do with the corrected target: its nominal IK must bring the
        // calibrated tool onto the true target (a redundant arm may pick other joints).
        match ik::solve_from(nominal, vn, &corrected, &nom.joints, &strict) {
            Some(check)
                if (crate::kinematics::tool_pose(calibrated, vc, &check.joints)?.translation - t.point).norm()
                    < CARTESIAN_TOLERANCE =>
            {
                c.corrected_point = Some(corrected.point);
                c.corrected_axis = corrected.axis;
            }
            _ => c.problem = Some(
                "the nominal model's IK of the corrected target leaves the branch: Cartesian correction unsafe here"
                    .into(),
            ),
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
