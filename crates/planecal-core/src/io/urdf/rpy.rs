//! The URDF rotation convention, roll-pitch-yaw about fixed axes, both ways.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// `Rz(yaw) · Ry(pitch) · Rx(roll)` (the URDF convention), from `[roll, pitch, yaw]`.
pub fn rpy_to_rotation(rpy: [f64; 3]) -> Matrix3<f64> {
    let [r, p, y] = rpy;
    (Rotation3::from_axis_angle(&Vector3::z_axis(), y)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), p)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), r))
    .into_inner()
}

/// `[roll, pitch, yaw]` with `R = Rz(yaw) · Ry(pitch) · Rx(roll)`, pitch in `[-π/2, π/2]`.
///
/// Robust at and near gimbal lock (pitch = ±π/2): yaw is taken first, then pitch and roll are
/// read off `Rz(yaw)ᵀ · R`, so the angles always reproduce `R` to rounding, even where they are
/// not unique (at gimbal lock roll + yaw or roll − yaw is what matters; yaw = 0 is chosen when
/// undetermined).
pub fn rotation_to_rpy(r: &Matrix3<f64>) -> [f64; 3] {
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    let (sy, cy) = yaw.sin_cos();
    // M = Rz(-yaw) · R = Ry(pitch) · Rx(roll): M10 = 0, M00 = |cos pitch|.
    let m00 = cy * r[(0, 0)] + sy * r[(1, 0)];
    let m11 = -sy * r[(0, 1)] + cy * r[(1, 1)];
    let m12 = -sy * r[(0, 2)] + cy * r[(1, 2)];
    let pitch = (-r[(2, 0)]).atan2(m00);
    let roll = (-m12).atan2(m11);
    [roll, pitch, yaw]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: &Matrix3<f64>, b: &Matrix3<f64>, tol: f64) -> bool {
        (a - b).abs().max() <= tol
    }

    #[test]
    fn rpy_round_trip_including_gimbal_lock() {
        use std::f64::consts::{FRAC_PI_2, PI};
        let angles = [-3.1, -2.0, -0.7, -1e-9, 0.0, 1e-9, 0.4, 1.5, 2.9, PI];
        let pitches =
            [-FRAC_PI_2, -FRAC_PI_2 + 1e-7, -1.2, -1e-12, 0.0, 0.3, FRAC_PI_2 - 1e-9, FRAC_PI_2 - 1e-13, FRAC_PI_2];
        for r in angles {
            for p in pitches {
                for y in angles {
                    let m = rpy_to_rotation([r, p, y]);
                    let rpy = rotation_to_rpy(&m);
                    assert!(close(&rpy_to_rotation(rpy), &m, 4e-16 * 8.0), "{r} {p} {y} -> {rpy:?}");
                    assert!(rpy[1].abs() <= FRAC_PI_2);
                    if p.abs() < 1.5 && r.abs() < 3.0 && y.abs() < 3.0 {
                        assert!((rpy[0] - r).abs() < 1e-12 && (rpy[1] - p).abs() < 1e-12 && (rpy[2] - y).abs() < 1e-12);
                    }
                }
            }
        }
        // Products of rotations that land exactly on gimbal lock.
        let m =
            rpy_to_rotation([0.0, FRAC_PI_2, 0.0]) * Rotation3::from_axis_angle(&Vector3::x_axis(), 0.3).into_inner();
        assert!(close(&rpy_to_rotation(rotation_to_rpy(&m)), &m, 1e-15));
    }
}
