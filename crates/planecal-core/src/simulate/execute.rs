//! Running a touch program on a simulated robot: what the log of a real run would hold.
//!
//! The program's targets were planned with the nominal model; the actual robot, sent to a
//! target's joints, has its tool a little off the planned point. It then moves the tool in a
//! straight line along the approach direction until it touches the real, rough plate, and the
//! controller records the joints at contact (with reading noise). The contact point is where
//! the approach line through the actual tool point meets the plate; the joints there are found
//! by IK on the actual robot from the target joints (the tool keeps its orientation, as on a
//! straight approach move).

use nalgebra::Vector3;
use rand::Rng;

use super::sample::JointNoise;
use crate::error::{Error, Result};
use crate::ik::{self, IkOptions, IkTarget};
use crate::measure::Candidate;
use crate::measure::{DataSet, PlaneEntry};
use crate::model::Model;

/// Smallest cosine between the approach direction and the plate normal: a move closer to
/// parallel than about 85° slides along the plate instead of meeting it.
const MIN_APPROACH_COSINE: f64 = 0.087;

/// How the simulated robot runs a program.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Execution {
    /// Joint reading noise added to each recorded touch.
    pub noise: JointNoise,
    /// Roughness of the plates: the contact is uniform ± this along the normal (m).
    pub roughness: f64,
    /// Longest move along the approach, either way from the target (m): the stand-off a real
    /// program approaches from and the overshoot it allows before it stops without contact.
    pub max_travel: f64,
}

impl Default for Execution {
    /// The study's noise (50 µrad, uniform) and roughness (10 µm), and a 20 mm stand-off: far
    /// beyond the millimetres an uncalibrated arm is off its planned tool point.
    fn default() -> Self {
        Execution {
            noise: JointNoise { shape: super::sample::NoiseShape::UniformStd, intensity: 50e-6 },
            roughness: 10e-6,
            max_travel: 20e-3,
        }
    }
}

/// What a run of a program recorded.
#[derive(Clone, Debug, PartialEq)]
pub struct Executed {
    /// The touches as the controller recorded them (noisy joints), over the given planes.
    pub data: DataSet,
    /// The true joints at each contact (before reading noise).
    pub joints: Vec<Vec<f64>>,
    /// The true contact points (m), on the rough plates.
    pub contacts: Vec<Vector3<f64>>,
}

/// Runs `touches` (in program order; planes indexed into `planes`, the plates as they really
/// are) on the `actual` robot. Fails naming the target (1-based, the program's `target`
/// column) and its plane when the approach misses the plate, meets it beyond
/// [`Execution::max_travel`] or the contact pose cannot be reached.
pub fn execute(
    actual: &Model,
    planes: &[PlaneEntry],
    touches: &[Candidate],
    execution: &Execution,
    rng: &mut impl Rng,
) -> Result<Executed> {
    execution.noise.validate()?;
    if !(execution.roughness.is_finite() && execution.roughness >= 0.0) {
        return Err(Error::Data(format!("plate roughness {} must be finite and ≥ 0", execution.roughness)));
    }
    if !(execution.max_travel.is_finite() && execution.max_travel > 0.0) {
        return Err(Error::Data(format!("approach travel {} must be finite and > 0", execution.max_travel)));
    }
    // The contact pose is next to the target: solved from it alone (a random start could jump
    // to another branch of the arm), without the singularity test the plan made at the target.
    let options = IkOptions { min_singular_value: 0.0, ..IkOptions::default() };
    let keep_axis = actual.n_joints() >= 5;
    let mut out = Executed { data: DataSet::new(actual.n_joints(), planes.to_vec()), joints: vec![], contacts: vec![] };
    for (k, t) in touches.iter().enumerate() {
        let entry = planes.get(t.plane).ok_or_else(|| {
            Error::Data(format!("target {}: plane index {} but {} planes are given", k + 1, t.plane, planes.len()))
        })?;
        let fail = |why: String| Error::Data(format!("target {} on plane `{}`: {why}", k + 1, entry.name));
        let pose = crate::kinematics::tool_pose(actual, actual.values(), &t.joints)?;
        let plane = &entry.plane;
        let cosine = plane.normal().dot(&t.approach);
        if !(cosine.abs() >= MIN_APPROACH_COSINE) {
            return Err(fail(format!(
                "the approach {:?} runs along the plate (cosine {cosine:.3} with its normal): no contact",
                t.approach.as_slice()
            )));
        }
        let rough = if execution.roughness > 0.0 { rng.random_range(-1.0..1.0) * execution.roughness } else { 0.0 };
        let travel = (rough - plane.signed_distance(&pose.translation)) / cosine;
        if !(travel.abs() <= execution.max_travel) {
            return Err(fail(format!(
                "the tool meets the plate {:.2} mm along the approach, beyond the ±{:.2} mm travel: no contact",
                travel * 1e3,
                execution.max_travel * 1e3
            )));
        }
        let contact = pose.translation + t.approach * travel;
        let axis = keep_axis.then(|| pose.rotation.column(2).into_owned());
        let target = IkTarget { point: contact, axis };
        let solution = ik::solve_from(actual, actual.values(), &target, &t.joints, &options)
            .ok_or_else(|| fail("the arm cannot reach the contact point (joint limits)".into()))?;
        let reading = execution.noise.apply(&solution.joints, rng);
        out.data.add_touch(t.plane, &reading).map_err(|e| fail(e.to_string()))?;
        out.joints.push(solution.joints);
        out.contacts.push(contact);
    }
    Ok(out)
}
