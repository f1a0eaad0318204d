//! Touch data from an "actual" robot: sampling on plane patches with reachability and
//! singularity rejection, tool tilt, plane roughness, joint noise and parameter perturbation.

use nalgebra::{Rotation3, Unit, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::ik::{self, IkOptions, IkTarget};
use crate::measure::Plane;
use crate::model::{Model, ParamKind};

/// Shape of the joint-reading noise.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NoiseShape {
    /// Uniform with standard deviation = intensity (on ±√3·intensity): matches the paper best.
    #[default]
    UniformStd,
    /// Uniform on ±intensity.
    UniformHalfWidth,
    /// Gaussian with standard deviation = intensity.
    Gaussian,
}

/// Joint-reading noise.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointNoise {
    /// Shape.
    pub shape: NoiseShape,
    /// Intensity (rad for revolute, m for prismatic joints).
    pub intensity: f64,
}

impl JointNoise {
    /// Checks that the intensity is a finite non-negative number.
    pub fn validate(&self) -> Result<()> {
        if !(self.intensity.is_finite() && self.intensity >= 0.0) {
            return Err(Error::Data(format!("joint noise intensity {} must be finite and ≥ 0", self.intensity)));
        }
        Ok(())
    }

    /// One noise draw.
    pub fn draw(&self, rng: &mut impl Rng) -> f64 {
        let s = self.intensity;
        if s == 0.0 {
            return 0.0;
        }
        match self.shape {
            NoiseShape::UniformStd => rng.random_range(-1.0..1.0) * 3f64.sqrt() * s,
            NoiseShape::UniformHalfWidth => rng.random_range(-1.0..1.0) * s,
            NoiseShape::Gaussian => Normal::new(0.0, s).expect("finite σ").sample(rng),
        }
    }

    /// A noisy copy of a joint reading.
    pub fn apply(&self, q: &[f64], rng: &mut impl Rng) -> Vec<f64> {
        q.iter().map(|v| v + self.draw(rng)).collect()
    }
}

/// How touches are placed on a plane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sampling {
    /// Patch size along the plane's two tangent directions (m), centred where the first joint's
    /// axis meets the plane when that is within the arm's reach, else on the point of the plane
    /// nearest the first axis's origin (see [`patch_centre`]).
    pub patch: [f64; 2],
    /// Largest tilt of the tool axis from the plane normal (rad); random spin about it.
    pub max_tilt: f64,
    /// Whether to constrain the tool axis at all (arms with fewer than 5 joints cannot).
    pub constrain_axis: bool,
    /// Draws allowed per requested touch before giving up.
    pub attempts_per_touch: usize,
    /// Roughness of the plane: uniform ± this along the normal (m).
    pub roughness: f64,
}

impl Default for Sampling {
    fn default() -> Self {
        Sampling {
            patch: [0.8, 1.0],
            max_tilt: 30f64.to_radians(),
            constrain_axis: true,
            attempts_per_touch: 40,
            roughness: 10e-6,
        }
    }
}

/// Touches placed on one plane: the true joint values and the true tool points.
#[derive(Clone, Debug, PartialEq)]
pub struct PlacedTouches {
    /// True joint values (before reading noise).
    pub joints: Vec<Vec<f64>>,
    /// True tool points (on the rough plane).
    pub points: Vec<Vector3<f64>>,
    /// Draws rejected because the IK could not reach them (outside the workspace, beyond a joint
    /// limit, or at a singular pose) before `n` touches were placed.
    pub rejected: usize,
}

/// Upper bound of the distance between any two points of the arm: the sum of its length
/// parameters and prismatic strokes (triangle inequality along the chain).
fn reach_bound(model: &Model) -> f64 {
    let lengths: f64 = model.parameters().iter().filter(|p| p.kind == ParamKind::Length).map(|p| p.value.abs()).sum();
    let strokes: f64 = model
        .joints()
        .iter()
        .filter(|j| j.kind == crate::model::JointType::Prismatic)
        .map(|j| j.limits.0.abs().max(j.limits.1.abs()))
        .filter(|s| s.is_finite())
        .sum();
    lengths + strokes
}

/// Default centre of the touch patch on `plane`: where the first joint's axis (at zero joints)
/// meets the plane — the study's choice, so its touches stay where they were — when that point
/// is within the arm's reach of the axis origin; otherwise (a wall tilted slightly off the axis
/// meets it metres away) the point of the plane nearest the axis origin, the reachable part of
/// the plane nearest the workspace.
pub fn patch_centre(actual: &Model, plane: &Plane) -> Result<Vector3<f64>> {
    let axes = crate::kinematics::joint_axes(actual, actual.values(), &vec![0.0; actual.n_joints()])?;
    let (w, o) = *axes.first().ok_or_else(|| Error::Data("the model has no joint".into()))?;
    let nearest = plane.project(&o);
    let denom = plane.normal().dot(&w);
    if denom.abs() > 1e-6 {
        let foot = o - w * (plane.signed_distance(&o) / denom);
        if (foot - o).norm() <= reach_bound(actual) {
            return Ok(foot);
        }
    }
    Ok(nearest)
}

/// Places `n` touches of the actual robot on `plane`, on a patch around [`patch_centre`]. Fails,
/// saying how many could be placed and why the others were rejected, when the arm cannot reach
/// enough of the patch.
pub fn place_touches(
    actual: &Model,
    plane: &Plane,
    n: usize,
    sampling: &Sampling,
    rng: &mut impl Rng,
) -> Result<PlacedTouches> {
    let centre = patch_centre(actual, plane)?;
    place_around(actual, plane, centre, n, sampling, rng)
}

/// [`place_touches`] on a patch around `centre` (projected onto the plane), given by the caller.
pub fn place_touches_at(
    actual: &Model,
    plane: &Plane,
    centre: &Vector3<f64>,
    n: usize,
    sampling: &Sampling,
    rng: &mut impl Rng,
) -> Result<PlacedTouches> {
    place_around(actual, plane, plane.project(centre), n, sampling, rng)
}

/// A touch patch on one plane, ready for drawing targets: its centre and tangent basis, the
/// side the robot stands on and the IK settings. The study and the planner's candidate pool
/// both draw through [`Patch::draw`], so a planned candidate is drawn exactly like a study touch.
pub(crate) struct Patch {
    centre: Vector3<f64>,
    normal: Vector3<f64>,
    u: Vector3<f64>,
    v: Vector3<f64>,
    /// Direction the tool points along when untilted: into the plane, away from the first axis.
    pub(crate) into_plane: Vector3<f64>,
    constrain: bool,
    options: IkOptions,
}

/// One drawn target and, when the IK reached it, the joint solution.
pub(crate) struct Draw {
    pub(crate) target: IkTarget,
    pub(crate) joints: Option<Vec<f64>>,
}

impl Patch {
    /// The patch around `centre` (a point of the plane, used as given: the study's touches depend
    /// on its last bits), solved with the IK settings `options`.
    pub(crate) fn new(
        actual: &Model,
        plane: &Plane,
        centre: Vector3<f64>,
        sampling: &Sampling,
        options: IkOptions,
    ) -> Result<Patch> {
        let zero = vec![0.0; actual.n_joints()];
        let axes = crate::kinematics::joint_axes(actual, actual.values(), &zero)?;
        let (_, o) = *axes.first().ok_or_else(|| Error::Data("the model has no joint".into()))?;
        let normal = plane.normal();
        let towards_robot = if plane.signed_distance(&o) >= 0.0 { normal } else { -normal };
        let (u, v) = plane.tangent_basis();
        let constrain = sampling.constrain_axis && actual.n_joints() >= 5;
        Ok(Patch { centre, normal, u, v, into_plane: -towards_robot, constrain, options })
    }

    /// Draws one target on the patch (position, roughness, tilt and spin, in that order from
    /// `rng`) and solves the IK from `seed`.
    pub(crate) fn draw(&self, actual: &Model, sampling: &Sampling, seed: &[f64], rng: &mut impl Rng) -> Draw {
        let (u, v) = (self.u, self.v);
        let a = rng.random_range(-0.5..0.5) * sampling.patch[0];
        let b = rng.random_range(-0.5..0.5) * sampling.patch[1];
        let rough = if sampling.roughness > 0.0 { rng.random_range(-1.0..1.0) * sampling.roughness } else { 0.0 };
        let point = self.centre + u * a + v * b + self.normal * rough;
        let axis = self.constrain.then(|| {
            let tilt = rng.random_range(0.0..=sampling.max_tilt);
            let spin = rng.random_range(0.0..std::f64::consts::TAU);
            let about = Unit::new_normalize(u * spin.cos() + v * spin.sin());
            Rotation3::from_axis_angle(&about, tilt) * self.into_plane
        });
        let target = IkTarget { point, axis };
        let joints = ik::solve(actual, actual.values(), &target, seed, &self.options, rng).map(|s| s.joints);
        Draw { target, joints }
    }
}

/// Places the touches around `centre`, a point of the plane (used as given: the study's touches
/// depend on its last bits).
fn place_around(
    actual: &Model,
    plane: &Plane,
    centre: Vector3<f64>,
    n: usize,
    sampling: &Sampling,
    rng: &mut impl Rng,
) -> Result<PlacedTouches> {
    // An unreachable draw is simply redrawn, so a few short tries per draw are enough.
    let options = IkOptions { max_iterations: 60, restarts: 3, ..IkOptions::default() };
    let patch = Patch::new(actual, plane, centre, sampling, options)?;
    let mut out = PlacedTouches { joints: vec![], points: vec![], rejected: 0 };
    let mut seed = vec![0.0; actual.n_joints()];
    let attempts = n * sampling.attempts_per_touch.max(1);
    for _ in 0..attempts {
        if out.joints.len() == n {
            break;
        }
        let draw = patch.draw(actual, sampling, &seed, rng);
        if let Some(joints) = draw.joints {
            seed.clone_from(&joints);
            out.joints.push(joints);
            out.points.push(draw.target.point);
        } else {
            out.rejected += 1;
        }
    }
    if out.joints.len() < n {
        let normal = plane.normal();
        return Err(Error::Data(format!(
            "only {} of {n} touches could be placed on the plane (n = {:?}, d = {:.4} m) in {attempts} attempts: {} draws were rejected because the IK could not reach them (outside the workspace, beyond a joint limit, or singular) on the {:.2} m × {:.2} m patch centred at ({:.1}, {:.1}, {:.1}) mm",
            out.joints.len(),
            normal.as_slice(),
            plane.offset(),
            out.rejected,
            sampling.patch[0],
            sampling.patch[1],
            centre.x * 1e3,
            centre.y * 1e3,
            centre.z * 1e3
        )));
    }
    Ok(out)
}

/// A copy of `model` with the parameters `params` moved by uniform draws within
/// ±`length` (m) or ±`angle` (rad) according to their kind: the "actual" robot.
pub fn perturb(model: &Model, params: &[usize], length: f64, angle: f64, rng: &mut impl Rng) -> Result<Model> {
    let mut values = model.values().to_vec();
    for &i in params {
        let size = match model.parameters()[i].kind {
            ParamKind::Length => length,
            ParamKind::Angle => angle,
        };
        values[i] += rng.random_range(-1.0..=1.0) * size;
    }
    model.with_values(&values)
}

/// Seeds for independent streams: the same `(seed, stream)` always gives the same numbers,
/// whatever the thread count.
pub fn stream_rng(seed: u64, stream: &[u64]) -> rand_chacha::ChaCha8Rng {
    use rand::SeedableRng;
    let mut h = seed ^ 0x9E37_79B9_7F4A_7C15;
    for &s in stream {
        h = (h ^ s).wrapping_mul(0x100_0000_01B3).rotate_left(29) ^ 0xA24B_AED4_963E_E407;
    }
    rand_chacha::ChaCha8Rng::seed_from_u64(h)
}
