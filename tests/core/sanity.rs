//! Sanity checks with words (core): readings outside the limits, duplicated rows, touches beyond
//! k·σ̂ under the squared loss, near-degenerate estimated directions.

use planecal_core::Model;
use planecal_core::identify::{FitOptions, Loss, calibrate};
use planecal_core::measure::DataSet;
use planecal_core::sanity::{
    DEGENERATE_CORRELATION, Degenerate, Duplicate, LARGE_ANGLE_STD, LARGE_LENGTH_STD, Reading, check_data, check_fit,
};

use crate::common::peers;

/// UR5 (nominal, joint-frame parameters free) and 160 touches of its ±1 mm / 0.1° actual robot.
fn ur5_case(seed: u64) -> (Model, DataSet) {
    let nominal = peers::ur5();
    let actual = peers::actual_of(&nominal, seed);
    (nominal, peers::touches(&actual, peers::planes(1.0, false), 160, seed))
}

fn with_touch(data: &DataSet, extra: &[(usize, Vec<f64>)]) -> DataSet {
    let mut out = data.clone();
    for (s, q) in extra {
        out.add_touch(*s, q).unwrap();
    }
    out
}

#[test]
fn readings_outside_the_limits_are_listed() {
    let (m, data) = ur5_case(1);
    assert!(check_data(&m, &data).outside_limits.is_empty(), "the simulated touches are within the limits");
    let mut q = data.touch(0).1.to_vec();
    q[2] = 400f64.to_radians(); // elbow_joint is limited to ±180°
    let d = with_touch(&data, &[(0, q)]);
    let c = check_data(&m, &d);
    assert_eq!(c.outside_limits.len(), 1);
    let o = &c.outside_limits[0];
    assert_eq!((o.reading, o.joint.as_str()), (Reading::Touch(160), "elbow_joint"));
    assert_eq!(o.value, 400f64.to_radians());
}

#[test]
fn duplicated_rows_are_listed_once_per_repeat() {
    let (m, data) = ur5_case(2);
    assert!(check_data(&m, &data).duplicates.is_empty());
    let q5 = data.touch(5).1.to_vec();
    let s5 = data.touch(5).0;
    // The same joints on another plane is not a duplicate (it is another measurement).
    let d = with_touch(&data, &[(s5, q5.clone()), ((s5 + 1) % 4, q5.clone()), (s5, q5)]);
    let dup = check_data(&m, &d).duplicates;
    assert_eq!(
        dup,
        vec![
            Duplicate { first: Reading::Touch(5), repeated: Reading::Touch(160) },
            Duplicate { first: Reading::Touch(5), repeated: Reading::Touch(162) }
        ]
    );
}

#[test]
fn a_10_cm_outlier_under_the_squared_loss_is_listed() {
    let (m, data) = ur5_case(3);
    let mut q = data.touch(7).1.to_vec();
    let s = data.touch(7).0;
    // Joint 2 off by 0.2 rad at ~0.5 m reach: the tool centimetres off its plane.
    q[1] += 0.2;
    let d = with_touch(&data, &[(s, q)]);
    let options = FitOptions::default();
    let clean_cal = calibrate(&m, &data, &options).unwrap();
    assert!(
        check_fit(&m, &data, &clean_cal, &options).unwrap().large_residuals.is_empty(),
        "no touch of the clean log is beyond 3σ̂"
    );
    let cal = calibrate(&m, &d, &options).unwrap();
    let c = check_fit(&m, &d, &cal, &options).unwrap();
    assert!(c.large_residuals.iter().any(|r| r.touch == 160 && r.residual.abs() > 0.02), "{:?}", c.large_residuals);
    assert!(c.large_residuals.len() <= 3, "{:?}", c.large_residuals);
    // A robust loss lists its own outliers: the check stays silent then.
    let robust = FitOptions { loss: Loss::Huber { k: 1.345 }, ..FitOptions::default() };
    let rcal = calibrate(&m, &d, &robust).unwrap();
    assert!(check_fit(&m, &d, &rcal, &robust).unwrap().large_residuals.is_empty());
    assert!(rcal.outliers.iter().any(|o| o.touch == 160));
}

#[test]
fn near_degenerate_directions_follow_the_thresholds() {
    let (mut m, data) = ur5_case(4);
    m = m.with_free_only(&["*"]).unwrap();
    let options = FitOptions::default();
    let cal = calibrate(&m, &data, &options).unwrap();
    let u = cal.uncertainty.as_ref().unwrap();
    let c = check_fit(&m, &data, &cal, &options).unwrap();
    // Every listed entry meets its threshold, and every unknown or pair that meets one is listed.
    for (a, b, r) in &u.correlated {
        let listed =
            c.degenerate.iter().any(|d| matches!(d, Degenerate::Correlated { a: x, b: y, .. } if x == a && y == b));
        assert_eq!(listed, r.abs() >= DEGENERATE_CORRELATION, "{a} ~ {b} {r}");
    }
    for (name, sd) in u.names.iter().zip(&u.std_dev) {
        let angle = m.parameters()[m.param_index(name).unwrap()].kind == planecal_core::ParamKind::Angle;
        let listed = c.degenerate.iter().any(|d| matches!(d, Degenerate::LargeStdDev { name: n, .. } if n == name));
        assert_eq!(listed, *sd >= if angle { LARGE_ANGLE_STD } else { LARGE_LENGTH_STD }, "{name} {sd}");
    }
    // With 10 mrad joint noise the same fit cannot pin the lengths to a millimetre.
    let noisy = {
        let mut d = DataSet::new(data.n_joints(), data.planes().to_vec());
        for i in 0..data.n_touches() {
            let (s, q) = data.touch(i);
            let q: Vec<f64> =
                q.iter().enumerate().map(|(j, v)| v + 0.01 * (((i * 7 + j * 3) % 11) as f64 / 5.0 - 1.0)).collect();
            d.add_touch(s, &q).unwrap();
        }
        d
    };
    let ncal = calibrate(&m, &noisy, &options).unwrap();
    let nc = check_fit(&m, &noisy, &ncal, &options).unwrap();
    assert!(nc.degenerate.iter().any(|d| matches!(d, Degenerate::LargeStdDev { .. })), "{:?}", nc.degenerate);
}
