//! Registration of a measurement frame: the rigid transform between the robot's base frame and
//! a point sensor's frame (a laser tracker measures in its own frame).

use nalgebra::{Matrix3, Vector3};

use crate::error::Result;
use crate::identify::{Calibration, FitOptions, calibrate};
use crate::io::{rotation_to_rpy, rpy_to_rotation};
use crate::kinematics::Pose;
use crate::measure::DataSet;
use crate::model::Model;

/// The rigid transform `T` with `q ≈ T·p` in the least-squares sense (Kabsch/Horn); `None`
/// when the points are degenerate (fewer than three, or collinear).
pub fn rigid_fit(p: &[Vector3<f64>], q: &[Vector3<f64>]) -> Option<Pose> {
    if p.len() < 3 || p.len() != q.len() {
        return None;
    }
    let n = p.len() as f64;
    let cp = p.iter().sum::<Vector3<f64>>() / n;
    let cq = q.iter().sum::<Vector3<f64>>() / n;
    let h: Matrix3<f64> = p.iter().zip(q).map(|(a, b)| (a - cp) * (b - cq).transpose()).sum();
    // faer's SVD: nalgebra's can return wrong factors for a rank-deficient `h` (coplanar points;
    // `linalg::Svd`).
    let svd = crate::linalg::thin_svd(&nalgebra::DMatrix::from_column_slice(3, 3, h.as_slice())).ok()?;
    let (u, v) = (Matrix3::from_column_slice(svd.u.as_slice()), Matrix3::from_column_slice(svd.v.as_slice()));
    let mut s = Matrix3::identity();
    if (v * u.transpose()).determinant() < 0.0 {
        s[(2, 2)] = -1.0;
    }
    let r = v * s * u.transpose();
    let sv = svd.s;
    if sv[1].is_nan() || sv[1] <= 1e-12 * sv[0].max(f64::MIN_POSITIVE) || !r.iter().all(|x| x.is_finite()) {
        return None;
    }
    Some(Pose { rotation: r, translation: cq - r * cp })
}

/// Fits the model's base frame (`base.*`, everything else fixed) to the data's point
/// measurements: a closed-form start from [`rigid_fit`], then least squares. The returned
/// calibration's model carries the registered base.
pub fn register_base(model: &Model, data: &DataSet, options: &FitOptions) -> Result<Calibration> {
    let mut m = model.clone();
    let (mut p, mut q) = (vec![], vec![]);
    for i in 0..data.n_points() {
        let (joints, target) = data.point(i);
        p.push(crate::kinematics::tool_pose(&m, m.values(), joints)?.translation);
        q.push(target);
    }
    if let Some(t) = rigid_fit(&p, &q) {
        let v = |n: &str| m.value(n);
        let base = Pose {
            rotation: rpy_to_rotation([v("base.roll")?, v("base.pitch")?, v("base.yaw")?]),
            translation: Vector3::new(v("base.x")?, v("base.y")?, v("base.z")?),
        };
        let moved = t.compose(&base);
        let rpy = rotation_to_rpy(&moved.rotation);
        let tr = moved.translation;
        for (n, x) in ["base.x", "base.y", "base.z", "base.roll", "base.pitch", "base.yaw"]
            .iter()
            .zip([tr.x, tr.y, tr.z, rpy[0], rpy[1], rpy[2]])
        {
            m = m.with_value(n, x)?;
        }
    }
    let m = m.with_free_only(&["base.*"])?;
    calibrate(&m, data, options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rigid_fit_recovers_a_known_transform() {
        let rot = *nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1).matrix();
        let t = Vector3::new(0.5, -1.0, 2.0);
        let p: Vec<Vector3<f64>> =
            (0..10).map(|i| Vector3::new(i as f64, (i * i) as f64 * 0.1, (i as f64).sin())).collect();
        let q: Vec<Vector3<f64>> = p.iter().map(|x| rot * x + t).collect();
        let fit = rigid_fit(&p, &q).unwrap();
        assert!((fit.rotation - rot).amax() < 1e-12 && (fit.translation - t).amax() < 1e-12);
        assert!(rigid_fit(&p[..2], &q[..2]).is_none());
        let line: Vec<Vector3<f64>> = (0..5).map(|i| Vector3::new(i as f64, 0.0, 0.0)).collect();
        assert!(rigid_fit(&line, &line).is_none());
    }
}
