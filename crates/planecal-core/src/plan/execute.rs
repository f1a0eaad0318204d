//! Running a touch program in simulation: the actual robot goes to each planned joint target,
//! then moves along the approach direction until it meets the (rough) plane, and the joints are
//! read with noise. This is how a planned program behaves on a robot whose geometry differs
//! from the nominal one it was planned on.

use rand::Rng;

use super::pool::Candidate;
use crate::error::{Error, Result};
use crate::ik::{self, IkOptions, IkTarget};
use crate::kinematics::tool_pose;
use crate::measure::{DataSet, PlaneEntry};
use crate::model::Model;
use crate::simulate::JointNoise;

/// The data set an `actual` robot records when it runs `touches` (planned on any model) on
/// `planes`: for each touch the tool starts at the joint targets, moves straight along its
/// approach keeping its orientation until it meets the plane offset by a uniform draw within
/// ±`roughness`, and the joints at contact are read with `noise`. Fails, naming the touch, when
/// an approach runs parallel to its plane or the actual robot cannot reach the contact.
pub fn execute(
    actual: &Model,
    planes: &[PlaneEntry],
    touches: &[Candidate],
    noise: &JointNoise,
    roughness: f64,
    rng: &mut impl Rng,
) -> Result<DataSet> {
    noise.validate()?;
    let mut data = DataSet::new(actual.n_joints(), planes.to_vec());
    let options = IkOptions { restarts: 0, min_singular_value: 0.0, ..IkOptions::default() };
    let constrain = actual.n_joints() >= 5;
    for (i, t) in touches.iter().enumerate() {
        let plane = &planes
            .get(t.plane)
            .ok_or_else(|| Error::Data(format!("touch {i} names plane {}, there are {}", t.plane, planes.len())))?
            .plane;
        let start = tool_pose(actual, actual.values(), &t.joints)?;
        let rough = if roughness > 0.0 { rng.random_range(-1.0..1.0) * roughness } else { 0.0 };
        let along = plane.normal().dot(&t.approach);
        if !(along.abs() > 1e-6) {
            return Err(Error::Data(format!(
                "touch {i}: its approach runs parallel to plane `{}`",
                planes[t.plane].name
            )));
        }
        let travel = (rough - plane.signed_distance(&start.translation)) / along;
        let target = IkTarget {
            point: start.translation + t.approach * travel,
            axis: constrain.then(|| start.rotation.column(2).into_owned()),
        };
        let sol = ik::solve(actual, actual.values(), &target, &t.joints, &options, rng).ok_or_else(|| {
            Error::Data(format!(
                "touch {i}: the actual robot cannot reach its contact on plane `{}`",
                planes[t.plane].name
            ))
        })?;
        data.add_touch(t.plane, &noise.apply(&sol.joints, rng))?;
    }
    Ok(data)
}
