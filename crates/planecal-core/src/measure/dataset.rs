//! Calibration data: planes (known or estimated), touches on them, point measurements, and
//! gauge blocks (two planes of the set tied as the parallel faces of a block of known size).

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

/// A gauge block: two planes of the data set that are the parallel faces of a block whose
/// separation is known (docs/theory.md, "Gauge block"). The first face carries the pose; the
/// second is the first moved by `separation` against its normal, so the first face's normal
/// points out of the block and the second face's normal is its negative. An estimated gauge
/// adds the three unknowns of its first face only, and its known separation is the length
/// that every touch on planes alone lacks (it fixes the scale of an all-revolute arm).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GaugeBlock {
    /// Name used in reports (the faces have their own plane names).
    pub name: String,
    /// Plane indices of the two faces: `[first, second]`.
    pub faces: [usize; 2],
    /// Distance between the faces (m), > 0.
    pub separation: f64,
    /// Half-width of the separation's uncertainty (m), when known: it enters the reports as the
    /// relative scale uncertainty `tolerance / separation`, not the fit (see docs/theory.md).
    #[serde(default)]
    pub tolerance: Option<f64>,
}

impl GaugeBlock {
    /// The second face of a block whose first face is `first`.
    pub fn second_face(&self, first: &Plane) -> Plane {
        first.opposite_face(self.separation)
    }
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
    #[serde(default)]
    gauges: Vec<GaugeBlock>,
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
    /// The second face of each gauge block follows its first face (its given pose is replaced).
    pub fn set_planes(&mut self, planes: Vec<PlaneEntry>) -> Result<()> {
        if planes.len() != self.planes.len() {
            return Err(Error::Data(format!("{} planes given, the data set has {}", planes.len(), self.planes.len())));
        }
        self.planes = planes;
        self.tie_second_faces();
        Ok(())
    }

    /// The gauge blocks.
    pub fn gauges(&self) -> &[GaugeBlock] {
        &self.gauges
    }

    /// Adds a gauge block over two planes of the set. Refuses a separation that is not finite
    /// and positive, a negative or non-finite tolerance, a face out of range, a block with one
    /// plane as both faces, a face already in a block, and faces of which one is estimated and
    /// the other not (the block is one rigid body). The second face's pose is replaced by the
    /// first face moved by the separation.
    pub fn add_gauge(&mut self, gauge: GaugeBlock) -> Result<()> {
        let name = &gauge.name;
        let bad = |reason: String| Err(Error::Data(format!("gauge block `{name}`: {reason}")));
        if !(gauge.separation.is_finite() && gauge.separation > 0.0) {
            return bad(format!("the separation {} m must be finite and positive", gauge.separation));
        }
        if let Some(t) = gauge.tolerance.filter(|t| !(t.is_finite() && *t >= 0.0)) {
            return bad(format!("the tolerance {t} m must be finite and not negative"));
        }
        let [a, b] = gauge.faces;
        if let Some(f) = [a, b].into_iter().find(|&f| f >= self.planes.len()) {
            return bad(format!("face {f} is not a plane of the data set ({} planes)", self.planes.len()));
        }
        if a == b {
            return bad(format!("plane `{}` is named as both faces", self.planes[a].name));
        }
        if let Some((f, other)) =
            [a, b].into_iter().find_map(|f| self.gauges.iter().find(|g| g.faces.contains(&f)).map(|g| (f, g)))
        {
            return bad(format!("plane `{}` is already a face of gauge block `{}`", self.planes[f].name, other.name));
        }
        if self.planes[a].estimated != self.planes[b].estimated {
            return bad("one face is estimated and the other not: the faces share one pose".into());
        }
        self.gauges.push(gauge);
        self.tie_second_faces();
        Ok(())
    }

    /// The gauge block having plane `s` as a face, and which face (0 or 1).
    pub fn gauge_of(&self, s: usize) -> Option<(&GaugeBlock, usize)> {
        self.gauges.iter().find_map(|g| g.faces.iter().position(|&f| f == s).map(|side| (g, side)))
    }

    /// The gauge blocks of `other`, a data set over the same planes (the log re-read under a
    /// hypothesis): they were checked when added there.
    pub(crate) fn copy_gauges_from(&mut self, other: &DataSet) {
        debug_assert_eq!(self.planes.len(), other.planes.len());
        self.gauges.clone_from(&other.gauges);
        self.tie_second_faces();
    }

    /// Lets the gauge blocks go: their faces stay, as independent planes.
    pub(crate) fn drop_gauges(&mut self) {
        self.gauges.clear();
    }

    /// Re-derives every gauge block's second face from its first.
    fn tie_second_faces(&mut self) {
        for g in &self.gauges {
            let [a, b] = g.faces;
            self.planes[b].plane = g.second_face(&self.planes[a].plane);
        }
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
        out.gauges.clone_from(&self.gauges);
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
