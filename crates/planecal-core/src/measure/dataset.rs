//! Calibration data: planes (known or estimated), touches on them, and point measurements.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use super::plane::Plane;
use crate::error::{Error, Result};
use crate::model::Model;

/// A plane of the data set: known (its pose is given) or estimated with the robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlaneEntry {
    /// Name used in reports and logs.
    pub name: String,
    /// The plane, or the initial guess of an estimated plane.
    pub plane: Plane,
    /// Whether the plane's pose is estimated together with the robot.
    pub estimated: bool,
}

/// Touches (joint reading + plane) and point measurements (joint reading + measured point),
/// joint vectors stored row-major so large sets stay compact.
#[derive(Clone, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct DataSet {
    n_joints: usize,
    planes: Vec<PlaneEntry>,
    touch_joints: Vec<f64>,
    touch_planes: Vec<usize>,
    point_joints: Vec<f64>,
    point_targets: Vec<Vector3<f64>>,
}

impl DataSet {
    /// An empty data set for arms with `n_joints` joints over the given planes.
    pub fn new(n_joints: usize, planes: Vec<PlaneEntry>) -> Self {
        DataSet { n_joints, planes, ..Default::default() }
    }

    /// Joints per reading.
    pub fn n_joints(&self) -> usize {
        self.n_joints
    }

    /// The planes.
    pub fn planes(&self) -> &[PlaneEntry] {
        &self.planes
    }

    /// Replaces the planes (e.g. with estimated ones after a fit); the count must not change.
    pub fn set_planes(&mut self, planes: Vec<PlaneEntry>) -> Result<()> {
        if planes.len() != self.planes.len() {
            return Err(Error::Data(format!("{} planes given, the data set has {}", planes.len(), self.planes.len())));
        }
        self.planes = planes;
        Ok(())
    }

    /// Index of the plane called `name`.
    pub fn plane_index(&self, name: &str) -> Option<usize> {
        self.planes.iter().position(|p| p.name == name)
    }

    fn check_reading(&self, what: &str, index: usize, q: &[f64]) -> Result<()> {
        if q.len() != self.n_joints {
            return Err(Error::JointCount { index, expected: self.n_joints, got: q.len() });
        }
        for (j, &v) in q.iter().enumerate() {
            crate::error::finite(|| format!("joint {j} of {what} {index}"), v)?;
        }
        Ok(())
    }

    /// Adds a touch of plane `plane` at joint reading `q`.
    pub fn add_touch(&mut self, plane: usize, q: &[f64]) -> Result<()> {
        let index = self.n_touches();
        if plane >= self.planes.len() {
            return Err(Error::Data(format!(
                "touch {index} names plane {plane}, but there are only {} planes",
                self.planes.len()
            )));
        }
        self.check_reading("touch", index, q)?;
        self.touch_joints.extend_from_slice(q);
        self.touch_planes.push(plane);
        Ok(())
    }

    /// Adds a point measurement: at joint reading `q` the tool point was measured at `target`.
    pub fn add_point(&mut self, q: &[f64], target: Vector3<f64>) -> Result<()> {
        let index = self.n_points();
        self.check_reading("point", index, q)?;
        for v in target.iter() {
            crate::error::finite(|| format!("measured point {index}"), *v)?;
        }
        self.point_joints.extend_from_slice(q);
        self.point_targets.push(target);
        Ok(())
    }

    /// Number of touches.
    pub fn n_touches(&self) -> usize {
        self.touch_planes.len()
    }

    /// Number of point measurements.
    pub fn n_points(&self) -> usize {
        self.point_targets.len()
    }

    /// Number of residual rows: one per touch, three per point.
    pub fn n_rows(&self) -> usize {
        self.n_touches() + 3 * self.n_points()
    }

    /// Plane index and joint reading of touch `i`.
    pub fn touch(&self, i: usize) -> (usize, &[f64]) {
        (self.touch_planes[i], &self.touch_joints[i * self.n_joints..(i + 1) * self.n_joints])
    }

    /// Joint reading and measured point of point measurement `i`.
    pub fn point(&self, i: usize) -> (&[f64], Vector3<f64>) {
        (&self.point_joints[i * self.n_joints..(i + 1) * self.n_joints], self.point_targets[i])
    }

    /// Number of touches on each plane.
    pub fn touches_per_plane(&self) -> Vec<usize> {
        let mut counts = vec![0; self.planes.len()];
        for &p in &self.touch_planes {
            counts[p] += 1;
        }
        counts
    }

    /// A data set with only the chosen touches and points (for held-out validation).
    pub fn subset(&self, touches: &[usize], points: &[usize]) -> DataSet {
        let mut out = DataSet::new(self.n_joints, self.planes.clone());
        for &i in touches {
            let (p, q) = self.touch(i);
            out.touch_joints.extend_from_slice(q);
            out.touch_planes.push(p);
        }
        for &i in points {
            let (q, t) = self.point(i);
            out.point_joints.extend_from_slice(q);
            out.point_targets.push(t);
        }
        out
    }

    /// Checks the data set against a model: joint count, at least one row.
    pub fn validate(&self, model: &Model) -> Result<()> {
        if self.n_joints != model.n_joints() {
            return Err(Error::Data(format!(
                "the data has {} joints per reading, the model `{}` has {}",
                self.n_joints,
                model.name(),
                model.n_joints()
            )));
        }
        if self.n_rows() == 0 {
            return Err(Error::Data("the data set has no touches and no points".into()));
        }
        Ok(())
    }
}
