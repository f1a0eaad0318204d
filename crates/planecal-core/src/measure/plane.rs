//! Planes `nᵀx + d = 0` with a unit normal, and their minimal chart for estimation.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::kinematics::Pose;

/// A plane `nᵀx + d = 0` with unit normal `n` (the side it faces carries no meaning).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    normal: Vector3<f64>,
    offset: f64,
}

impl Plane {
    /// A plane from any non-zero finite normal (normalised here) and offset `d`.
    pub fn new(normal: Vector3<f64>, offset: f64) -> Result<Self> {
        let norm = normal.norm();
        if !(norm.is_finite() && offset.is_finite()) || norm < 1e-12 {
            return Err(Error::Plane {
                name: String::new(),
                reason: format!("normal {:?} / offset {offset} is zero or not finite", normal.as_slice()),
            });
        }
        Ok(Plane { normal: normal / norm, offset: offset / norm })
    }

    /// The `z = 0` plane of a frame: normal `R·e_z`, offset `−nᵀt`.
    pub fn from_frame(frame: &Pose) -> Self {
        let normal = frame.rotation.column(2).into_owned();
        Plane { offset: -normal.dot(&frame.translation), normal }
    }

    /// The study's plane set-up: the `z = 0` plane of `Tz(h) · Rx(ax) · Ry(ay)`.
    pub fn from_height_and_tilts(h: f64, ax: f64, ay: f64) -> Self {
        let rotation = *nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), ax).matrix()
            * *nalgebra::Rotation3::from_axis_angle(&Vector3::y_axis(), ay).matrix();
        Self::from_frame(&Pose { rotation, translation: Vector3::new(0.0, 0.0, h) })
    }

    /// The plane through three points; fails when they are (nearly) collinear.
    pub fn from_points(a: &Vector3<f64>, b: &Vector3<f64>, c: &Vector3<f64>) -> Result<Self> {
        let n = (b - a).cross(&(c - a));
        let scale = (b - a).norm() * (c - a).norm();
        if !(n.norm() > 1e-9 * scale && scale > 0.0) {
            return Err(Error::Plane {
                name: String::new(),
                reason: "the three points are collinear or coincide".into(),
            });
        }
        let n = n.normalize();
        Ok(Plane { normal: n, offset: -n.dot(a) })
    }

    /// The least-squares plane through `points` (total least squares) and the RMS distance.
    pub fn fit(points: &[Vector3<f64>]) -> Result<(Self, f64)> {
        if points.len() < 3 {
            return Err(Error::Plane {
                name: String::new(),
                reason: format!("{} points cannot define a plane", points.len()),
            });
        }
        let centroid = points.iter().sum::<Vector3<f64>>() / points.len() as f64;
        let scatter: Matrix3<f64> = points.iter().map(|p| (p - centroid) * (p - centroid).transpose()).sum();
        let eig = scatter.symmetric_eigen();
        let mut order = [0, 1, 2];
        order.sort_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]));
        if eig.eigenvalues[order[1]] <= 1e-12 * eig.eigenvalues[order[2]].max(f64::MIN_POSITIVE) {
            return Err(Error::Plane { name: String::new(), reason: "the points are collinear".into() });
        }
        let n = eig.eigenvectors.column(order[0]).into_owned();
        let plane = Plane::new(n, -n.dot(&centroid))?;
        let rms = (points.iter().map(|p| plane.signed_distance(p).powi(2)).sum::<f64>() / points.len() as f64).sqrt();
        Ok((plane, rms))
    }

    /// Unit normal.
    pub fn normal(&self) -> Vector3<f64> {
        self.normal
    }

    /// Offset `d` of `nᵀx + d = 0`.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// Signed distance `nᵀx + d` of a point.
    pub fn signed_distance(&self, x: &Vector3<f64>) -> f64 {
        self.normal.dot(x) + self.offset
    }

    /// Orthogonal projection of a point onto the plane.
    pub fn project(&self, x: &Vector3<f64>) -> Vector3<f64> {
        x - self.normal * self.signed_distance(x)
    }

    /// An orthonormal basis `(u, v)` of the plane's directions, continuous in the normal away
    /// from the pole it avoids. The chart of an estimated plane is `(δu, δv, δd)` around it.
    pub fn tangent_basis(&self) -> (Vector3<f64>, Vector3<f64>) {
        let n = self.normal;
        let helper = if n.x.abs() < 0.6 { Vector3::x() } else { Vector3::y() };
        let u = (helper - n * n.dot(&helper)).normalize();
        (u, n.cross(&u))
    }

    /// The plane moved by a chart step: `n ← normalise(n + δu·u + δv·v)`, `d ← d + δd`.
    /// The chart is re-centred at every step, so it never meets its singularity.
    pub fn retract(&self, delta: [f64; 3]) -> Plane {
        let (u, v) = self.tangent_basis();
        let n = (self.normal + u * delta[0] + v * delta[1]).normalize();
        Plane { normal: n, offset: self.offset + delta[2] }
    }

    /// The opposite face of a block of thickness `separation` whose one face is this plane with
    /// its normal pointing out of the block: normal `−n`, offset `−d − separation` (the plane
    /// moved by `separation` against `n`, facing the other way).
    pub fn opposite_face(&self, separation: f64) -> Plane {
        Plane { normal: -self.normal, offset: -self.offset - separation }
    }

    /// The same plane seen in another frame: if `x_new = T · x_old`, returns the plane in `x_new`.
    pub fn transformed(&self, t: &Pose) -> Plane {
        let n = t.rotation * self.normal;
        Plane { normal: n, offset: self.offset - n.dot(&t.translation) }
    }
}
