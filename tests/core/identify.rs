//! Integration tests of planecal-core's identification (`identify::calibrate`): exact recovery
//! from noise-free data (touches, points, estimated planes), robust fitting with gross
//! outliers, refusal of a rank-deficient set-up, and a Monte Carlo check that the reported
//! standard deviations predict the scatter of repeated calibrations.
//!
//! Truth is always an "actual" robot made by perturbing the nominal PUMA 560 of the study
//! (docs/theory.md#the-reference-study) and touches are placed by IK of that actual robot, so every expected
//! value is known independently of the identifier.
// Rotation matrices and Jacobian blocks are indexed as in the formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::common::setups;
use planecal_core::kinematics::tool_pose;
use setups::setup_planes;
use std::f64::consts::PI;
use std::sync::OnceLock;

use planecal_core::identify::{Calibration, FitOptions, Loss, Termination, calibrate};
use planecal_core::ik::{self, IkOptions, IkTarget};
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{Model, PUMA_STUDY_PARAMETERS, PumaOptions, puma560};
use planecal_core::observe::{LossKind, ObserveOptions};
use planecal_core::simulate::{JointNoise, NoiseShape, Sampling, perturb, place_touches, stream_rng};
use rand::seq::index::sample;

const DEG: f64 = PI / 180.0;
const SEED: u64 = 1999;

fn entries(planes: &[Plane], estimated: &[bool]) -> Vec<PlaneEntry> {
    planes
        .iter()
        .enumerate()
        .map(|(s, p)| PlaneEntry { name: ["I", "II", "III"][s].into(), plane: *p, estimated: estimated[s] })
        .collect()
}

/// A data set of the given joint readings per plane (plane index = position in `joints`).
fn dataset(planes: Vec<PlaneEntry>, joints: &[Vec<Vec<f64>>]) -> DataSet {
    let mut data = DataSet::new(6, planes);
    for (s, qs) in joints.iter().enumerate() {
        for q in qs {
            data.add_touch(s, q).unwrap();
        }
    }
    data
}

/// The study's parameters minus the one the analysis drops as redundant (θ1, turning about the
/// same axis as θ0): those are what set-up I identifies, so those are what is perturbed.
fn identifiable_study_parameters() -> Vec<&'static str> {
    PUMA_STUDY_PARAMETERS.iter().copied().filter(|n| *n != "link1.theta").collect()
}

/// Nominal arm, actual arm (identifiable parameters perturbed by up to 1 mm / 0.1°), and 40
/// touches per plane of set-up I placed by IK of the actual arm with zero roughness.
struct Fixture {
    nominal: Model,
    actual: Model,
    planes: Vec<Plane>,
    joints: Vec<Vec<Vec<f64>>>,
}

fn fixture() -> &'static Fixture {
    static CELL: OnceLock<Fixture> = OnceLock::new();
    CELL.get_or_init(|| {
        let nominal = puma560(PumaOptions::default()).unwrap();
        let idx = nominal.select(&identifiable_study_parameters()).unwrap();
        let mut rng = stream_rng(SEED, &[0]);
        let actual = perturb(&nominal, &idx, 1e-3, 0.1 * DEG, &mut rng).unwrap();
        let planes = setup_planes("I");
        let sampling = Sampling { roughness: 0.0, ..Sampling::default() };
        let joints = planes
            .iter()
            .enumerate()
            .map(|(s, p)| {
                place_touches(&actual, p, 40, &sampling, &mut stream_rng(SEED, &[1, s as u64])).unwrap().joints
            })
            .collect();
        Fixture { nominal, actual, planes, joints }
    })
}

/// |estimate − truth| ≤ 1e-9 relative, or 1e-10 absolute for near-zero values.
fn assert_equal_to_truth(cal: &Calibration, truth: &Model, names: &[&str]) {
    let model = cal.calibrated_model();
    for name in names {
        let (got, want) = (model.value(name).unwrap(), truth.value(name).unwrap());
        let tol = (1e-9 * want.abs()).max(1e-10);
        assert!((got - want).abs() <= tol, "{name}: identified {got:.15e}, true {want:.15e}, error {:.3e}", got - want);
    }
}

fn fixed_names(cal: &Calibration) -> Vec<&str> {
    cal.fixed.iter().map(|f| f.0.as_str()).collect()
}

// ----------------------------------------------------------------------------------------------
// Noise-free recovery
// ----------------------------------------------------------------------------------------------

#[test]
fn noise_free_setup_i_recovers_the_true_parameters() {
    let f = fixture();
    let data = dataset(entries(&f.planes, &[false; 3]), &f.joints);
    let cal = calibrate(&f.nominal, &data, &FitOptions::default()).unwrap();
    assert!(matches!(cal.termination, Termination::Converged(_)), "{:?}", cal.termination);
    assert!(cal.is_calibration());
    assert_eq!(fixed_names(&cal), ["link1.theta"]);
    assert_eq!(cal.estimated.len(), 23);
    let names = identifiable_study_parameters();
    let mut estimated: Vec<&str> = cal.estimated.iter().map(String::as_str).collect();
    estimated.sort_unstable();
    let mut expected = names.clone();
    expected.sort_unstable();
    assert_eq!(estimated, expected);
    assert_equal_to_truth(&cal, &f.actual, &names);
    // θ0 + θ1 is what the touches define.
    let m = cal.calibrated_model();
    let sum = m.value("link0.theta").unwrap() + m.value("link1.theta").unwrap();
    let true_sum = f.actual.value("link0.theta").unwrap() + f.actual.value("link1.theta").unwrap();
    assert!((sum - true_sum).abs() < 1e-10);
    // Parameters that were not free are untouched.
    for p in f.nominal.parameters().iter().filter(|p| !p.free) {
        assert_eq!(m.value(&p.name).unwrap(), p.value, "{} is fixed", p.name);
    }
    // The perturbation was visible before and is gone after.
    assert!(cal.residuals_before.iter().all(|s| s.rms > 1e-5), "{:?}", cal.residuals_before);
    assert!(cal.residuals_after.iter().all(|s| s.rms < 1e-10 && s.count == 40), "{:?}", cal.residuals_after);
    assert!(cal.cost_history.windows(2).all(|w| w[1] <= w[0]), "the cost must not increase: {:?}", cal.cost_history);
    let u = cal.uncertainty.as_ref().unwrap();
    assert!(u.sigma < 1e-10, "σ̂ = {}", u.sigma);
}

#[test]
fn noise_free_point_measurements_recover_the_true_parameters() {
    let f = fixture();
    let mut data = DataSet::new(6, vec![]);
    for q in f.joints.iter().flatten().step_by(2) {
        data.add_point(q, tool_pose(&f.actual, f.actual.values(), q).unwrap().translation).unwrap();
    }
    assert_eq!(data.n_points(), 60);
    let cal = calibrate(&f.nominal, &data, &FitOptions::default()).unwrap();
    assert!(cal.is_calibration(), "{:?}\n{}", cal.termination, cal.observability.summary());
    assert_eq!(fixed_names(&cal), ["link1.theta"]);
    assert_equal_to_truth(&cal, &f.actual, &identifiable_study_parameters());
    let points = cal.residuals_after.iter().find(|s| s.name == "points").unwrap();
    assert!(points.count == 60 && points.max < 1e-10, "{points:?}");
}

#[test]
fn estimated_planes_are_recovered_with_a_known_datum_plane() {
    // Plane I known, II and III estimated; link2.a held fixed as the metric reference (docs/theory.md#scale:
    // otherwise the robot and the estimated planes can scale together about a point of plane I).
    let nominal = puma560(PumaOptions::default()).unwrap();
    let model = nominal.with_free(&["link2.a"], false).unwrap();
    // What the planes leave free is the gauge (docs/theory.md#estimated-planes): the shift along plane I's y (link0.a)
    // and the turn about its normal (θ0, θ1 — one of them, the other is redundant). Those are
    // held at their nominal values, so the truth perturbs everything else.
    let gauge = ["link0.a", "link0.theta", "link1.theta"];
    let perturbed: Vec<&str> =
        PUMA_STUDY_PARAMETERS.iter().copied().filter(|n| *n != "link2.a" && !gauge.contains(n)).collect();
    let mut rng = stream_rng(SEED, &[20]);
    let actual = perturb(&nominal, &nominal.select(&perturbed).unwrap(), 1e-3, 0.1 * DEG, &mut rng).unwrap();
    let truth = setup_planes("I");
    let sampling = Sampling { roughness: 0.0, ..Sampling::default() };
    let joints: Vec<Vec<Vec<f64>>> = truth
        .iter()
        .enumerate()
        .map(|(s, p)| place_touches(&actual, p, 40, &sampling, &mut stream_rng(SEED, &[21, s as u64])).unwrap().joints)
        .collect();
    // Initial guesses 1–2° and a few mm off.
    let guesses = [
        truth[0],
        Plane::from_height_and_tilts(0.303, 11.0 * DEG, 1.0 * DEG),
        Plane::from_height_and_tilts(0.495, -8.5 * DEG, 4.0 * DEG),
    ];
    let data = dataset(entries(&guesses, &[false, true, true]), &joints);
    // Keep the plane coordinates first so the gauge is taken up by the robot's base-like
    // parameters, not by a plane coordinate.
    let prefer: Vec<String> = ["II.tilt_u", "II.tilt_v", "II.d", "III.tilt_u", "III.tilt_v", "III.d"]
        .iter()
        .map(|s| s.to_string())
        .chain(perturbed.iter().map(|s| s.to_string()))
        .collect();
    let options =
        FitOptions { observe: ObserveOptions { prefer, ..ObserveOptions::default() }, ..FitOptions::default() };
    let cal = calibrate(&model, &data, &options).unwrap();
    let report = &cal.observability;
    let mut fixed = fixed_names(&cal);
    fixed.sort_unstable();
    assert_eq!(fixed, ["link0.a", "link0.theta", "link1.theta"], "{}", report.summary());
    assert_eq!(report.lost.iter().filter(|l| l.kind == LossKind::Redundant).count(), 1, "{}", report.summary());
    assert_eq!(report.lost.iter().filter(|l| l.kind == LossKind::Gauge).count(), 2, "{}", report.summary());
    assert!(cal.is_calibration(), "{:?}\n{}", cal.termination, report.summary());
    assert_equal_to_truth(&cal, &actual, &perturbed);
    assert_eq!(cal.planes[0].plane, truth[0], "a known plane does not move");
    for s in 1..3 {
        let (got, want) = (cal.planes[s].plane, truth[s]);
        assert!(cal.planes[s].estimated);
        assert!(
            (got.normal() - want.normal()).norm() < 1e-9,
            "plane {s}: normal {:?} vs {:?}",
            got.normal(),
            want.normal()
        );
        assert!((got.offset() - want.offset()).abs() < 1e-9, "plane {s}: offset {} vs {}", got.offset(), want.offset());
    }
    // The planes' chart coordinates got standard deviations like every estimated unknown.
    let u = cal.uncertainty.as_ref().unwrap();
    assert!(u.names.iter().any(|n| n == "II.tilt_u") && u.names.iter().any(|n| n == "III.d"));
}

// ----------------------------------------------------------------------------------------------
// Gross outliers
// ----------------------------------------------------------------------------------------------

#[test]
fn huber_loss_finds_gross_outliers_and_dropping_them_refits_within_noise() {
    let f = fixture();
    let noise = JointNoise { shape: NoiseShape::Gaussian, intensity: 50e-6 };
    let mut rng = stream_rng(SEED, &[30]);
    // 5 % of the 120 touches get a +2 mm gross error along their plane's normal: the joints
    // of the actual arm reaching 2 mm off the plane.
    let total = 120;
    let mut bad: Vec<usize> = sample(&mut rng, total, 6).into_vec();
    bad.sort_unstable();
    let values = f.actual.values();
    let mut data = DataSet::new(6, entries(&f.planes, &[false; 3]));
    let mut clean = DataSet::new(6, entries(&f.planes, &[false; 3]));
    let mut i = 0;
    for (s, qs) in f.joints.iter().enumerate() {
        for q in qs {
            let mut q_true = q.clone();
            if bad.contains(&i) {
                let target = IkTarget {
                    point: tool_pose(&f.actual, f.actual.values(), q).unwrap().translation
                        + f.planes[s].normal() * 2e-3,
                    axis: None,
                };
                q_true = ik::solve_from(&f.actual, values, &target, q, &IkOptions::default())
                    .expect("2 mm away is reachable")
                    .joints;
                assert!(
                    (f.planes[s]
                        .signed_distance(&tool_pose(&f.actual, f.actual.values(), &q_true).unwrap().translation)
                        - 2e-3)
                        .abs()
                        < 1e-9
                );
            }
            let reading = noise.apply(&q_true, &mut rng);
            data.add_touch(s, &reading).unwrap();
            if !bad.contains(&i) {
                clean.add_touch(s, &reading).unwrap();
            }
            i += 1;
        }
    }
    let names = identifiable_study_parameters();
    let reference = calibrate(&f.nominal, &clean, &FitOptions::default()).unwrap();
    assert!(reference.is_calibration());
    let sd = reference.uncertainty.as_ref().unwrap();
    let worst_z = |cal: &Calibration| {
        let m = cal.calibrated_model();
        names
            .iter()
            .map(|n| {
                let k = sd.names.iter().position(|x| x == n).unwrap();
                ((m.value(n).unwrap() - f.actual.value(n).unwrap()) / sd.std_dev[k]).abs()
            })
            .fold(0.0, f64::max)
    };
    assert!(worst_z(&reference) < 4.5, "the clean fit itself is within noise: {}", worst_z(&reference));

    // Plain least squares is pulled away by the outliers …
    let plain = calibrate(&f.nominal, &data, &FitOptions::default()).unwrap();
    assert!(worst_z(&plain) > 10.0, "the outliers must matter: {}", worst_z(&plain));

    // … Huber is not, and lists every injected touch. The listing threshold is 3 robust σ, so a
    // few ordinary touches in the tails may be listed too (the joint noise maps to a touch
    // residual whose spread depends on the pose): they must be few and small.
    let huber = FitOptions { loss: Loss::Huber { k: 1.345 }, ..FitOptions::default() };
    let cal = calibrate(&f.nominal, &data, &huber).unwrap();
    assert!(cal.is_calibration(), "{:?}", cal.termination);
    assert!(worst_z(&cal) < 5.0, "Huber fit off by {} σ", worst_z(&cal));
    for &b in &bad {
        let o = cal
            .outliers
            .iter()
            .find(|o| o.touch == b)
            .unwrap_or_else(|| panic!("touch {b} not listed in {:?}", cal.outliers));
        assert!((o.residual - 2e-3).abs() < 0.3e-3, "{o:?}");
        assert!(o.weight < 0.05 && !o.dropped, "{o:?}");
    }
    let extras: Vec<_> = cal.outliers.iter().filter(|o| !bad.contains(&o.touch)).collect();
    assert!(extras.len() <= 3, "{extras:?}");
    assert!(extras.iter().all(|o| o.residual.abs() < 0.2e-3 && o.weight > 0.2), "{extras:?}");

    // Dropping beyond 5 robust σ removes them and the final least-squares refit is in noise.
    let dropping = FitOptions { drop_beyond: Some(5.0), ..huber };
    let cal = calibrate(&f.nominal, &data, &dropping).unwrap();
    assert!(cal.is_calibration(), "{:?}", cal.termination);
    let dropped: Vec<usize> = cal.outliers.iter().filter(|o| o.dropped).map(|o| o.touch).collect();
    assert_eq!(dropped, bad);
    assert!(worst_z(&cal) < 4.5, "refit off by {} σ", worst_z(&cal));
    // Without the outliers the refit is the clean fit.
    let (a, b) = (cal.calibrated_model(), reference.calibrated_model());
    for n in &names {
        assert!((a.value(n).unwrap() - b.value(n).unwrap()).abs() < 1e-9, "{n}");
    }
    let u = cal.uncertainty.as_ref().unwrap();
    assert!((u.sigma / sd.sigma - 1.0).abs() < 1e-6, "σ̂ of the refit {} vs clean {}", u.sigma, sd.sigma);
}

// ----------------------------------------------------------------------------------------------
// A set-up that cannot calibrate
// ----------------------------------------------------------------------------------------------

#[test]
fn parallel_planes_do_not_give_a_calibration() {
    let f = fixture();
    let planes = setup_planes("IV");
    let sampling = Sampling { roughness: 0.0, ..Sampling::default() };
    let joints: Vec<Vec<Vec<f64>>> = planes
        .iter()
        .enumerate()
        .map(|(s, p)| {
            place_touches(&f.actual, p, 40, &sampling, &mut stream_rng(SEED, &[40, s as u64])).unwrap().joints
        })
        .collect();
    let data = dataset(entries(&planes, &[false; 3]), &joints);
    let cal = calibrate(&f.nominal, &data, &FitOptions::default()).unwrap();
    assert!(
        matches!(cal.termination, Termination::RankDeficient(_) | Termination::Diverged(_)),
        "{:?}",
        cal.termination
    );
    assert!(!cal.is_calibration());
    assert!(cal.observability.has_unobservable());
    if let Termination::RankDeficient(why) = &cal.termination {
        assert!(why.contains("translation") || why.contains("rotation"), "{why}");
    }
}

// ----------------------------------------------------------------------------------------------
// Uncertainty
// ----------------------------------------------------------------------------------------------

#[test]
fn unobservable_parameters_are_never_given_a_standard_deviation() {
    let f = fixture();
    // One plane: rank-deficient (docs/theory.md#one-plane-is-not-enough); ten touches, fewer than the unknowns.
    let one = dataset(entries(&f.planes, &[false; 3]), &f.joints[..1]);
    let few = dataset(
        entries(&f.planes, &[false; 3]),
        &[f.joints[0][..4].to_vec(), f.joints[1][..3].to_vec(), f.joints[2][..3].to_vec()],
    );
    for data in [one, few] {
        let cal = calibrate(&f.nominal, &data, &FitOptions::default()).unwrap();
        assert!(matches!(cal.termination, Termination::RankDeficient(_)), "{:?}", cal.termination);
        assert!(!cal.is_calibration());
        let report = &cal.observability;
        let unobservable: Vec<&str> =
            report.lost.iter().filter(|l| l.kind == LossKind::Unobservable).map(|l| l.parameter.as_str()).collect();
        assert!(!unobservable.is_empty());
        let fixed = fixed_names(&cal);
        for name in &unobservable {
            assert!(fixed.contains(name), "{name} must be held fixed");
            assert!(!cal.estimated.iter().any(|e| e == name));
            if let Some(u) = &cal.uncertainty {
                assert!(!u.names.iter().any(|n| n == name), "{name} got a standard deviation");
            }
        }
        // Those held fixed keep their nominal values.
        for name in &fixed {
            assert_eq!(cal.calibrated_model().value(name).unwrap(), f.nominal.value(name).unwrap());
        }
        if let Some(u) = &cal.uncertainty {
            assert_eq!(u.names, cal.estimated);
            assert!(u.std_dev.iter().all(|s| s.is_finite() && *s >= 0.0));
        } else {
            assert!(data.n_rows() <= cal.estimated.len(), "no uncertainty only without residual degrees of freedom");
        }
    }
}

#[test]
fn monte_carlo_scatter_matches_the_predicted_standard_deviations() {
    // Same actual arm, same true joints; only the joint-reading noise (Gaussian, 50 µrad) is
    // drawn anew for each of the repetitions of set-up I with 120 touches.
    let f = fixture();
    let noise = JointNoise { shape: NoiseShape::Gaussian, intensity: 50e-6 };
    let reps = 300;
    let planes = entries(&f.planes, &[false; 3]);
    let mut names: Vec<String> = vec![];
    let mut values: Vec<Vec<f64>> = vec![];
    let mut predicted: Vec<Vec<f64>> = vec![];
    for rep in 0..reps {
        let mut rng = stream_rng(SEED, &[50, rep]);
        let noisy: Vec<Vec<Vec<f64>>> =
            f.joints.iter().map(|qs| qs.iter().map(|q| noise.apply(q, &mut rng)).collect()).collect();
        let data = dataset(planes.clone(), &noisy);
        let cal = calibrate(&f.nominal, &data, &FitOptions::default()).unwrap();
        assert!(cal.is_calibration(), "repetition {rep}: {:?}", cal.termination);
        let u = cal.uncertainty.as_ref().unwrap();
        if names.is_empty() {
            names = u.names.clone();
            assert_eq!(names.len(), 23);
        }
        assert_eq!(u.names, names);
        let m = cal.calibrated_model();
        values.push(names.iter().map(|n| m.value(n).unwrap()).collect());
        predicted.push(u.std_dev.iter().map(|s| s * s).collect());
    }
    let n = reps as f64;
    let mut ratios = vec![];
    for (j, name) in names.iter().enumerate() {
        let mean = values.iter().map(|v| v[j]).sum::<f64>() / n;
        let observed = values.iter().map(|v| (v[j] - mean).powi(2)).sum::<f64>() / (n - 1.0);
        let pred = predicted.iter().map(|v| v[j]).sum::<f64>() / n;
        let ratio = observed / pred;
        let bias = (mean - f.actual.value(name).unwrap()) / pred.sqrt();
        println!(
            "{name:12} predicted σ {:.3e}  observed/predicted variance {ratio:.3}  bias {bias:+.3} σ",
            pred.sqrt()
        );
        assert!((0.7..=1.4).contains(&ratio), "{name}: observed/predicted variance {ratio}");
        assert!(bias.abs() < 0.3, "{name}: mean off truth by {bias} σ");
        ratios.push(ratio);
    }
    let mean_ratio = ratios.iter().sum::<f64>() / ratios.len() as f64;
    println!("mean variance ratio {mean_ratio:.3}");
    assert!((0.85..=1.15).contains(&mean_ratio), "{mean_ratio}");
}

/// The reported covariance is σ̂²(JᵀJ)⁻¹ with the Jacobian and residuals AT the returned estimate
/// (a dense computation here), over noisy data sets whose fits stop on different rules — also
/// when the fit stopped on its cost or step tolerance and the covariance reuses the factor its
/// last step was solved from instead of a new pass over the data.
#[test]
fn the_covariance_and_the_residuals_are_those_at_the_returned_estimate() {
    use nalgebra::DMatrix;
    use planecal_core::measure::{Estimate, Layout, Problem};
    let f = fixture();
    let noise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };
    let mut stops = vec![];
    for seed in 0..8 {
        let mut rng = stream_rng(SEED, &[19, seed]);
        let mut data = DataSet::new(6, entries(&f.planes, &[false; 3]));
        for (s, joints) in f.joints.iter().enumerate() {
            for q in joints {
                data.add_touch(s, &noise.apply(q, &mut rng)).unwrap();
            }
        }
        let cal = calibrate(&f.nominal, &data, &FitOptions::default()).unwrap();
        let Termination::Converged(why) = &cal.termination else { panic!("{:?}", cal.termination) };
        stops.push(why.clone());
        let u = cal.uncertainty.as_ref().unwrap();

        let model = cal.calibrated_model();
        let layout = Layout::new(&data, model.free_indices());
        let problem = Problem::new(model, &data, &layout).unwrap();
        let (m, l) = (problem.n_rows(), problem.n_cols());
        // The reported residuals (reused from the fit's last evaluation) are those at the
        // returned estimate, bit for bit.
        let mut fresh = vec![0.0; m];
        problem.residuals(&Estimate::initial(model, &data), &mut fresh);
        assert_eq!(cal.residuals_after, planecal_core::identify::residual_stats(&data, &fresh), "{why}");
        let (mut r, mut jac) = (vec![0.0; m], vec![0.0; m * l]);
        problem.linearize(&Estimate::initial(model, &data), &mut r, &mut jac);
        let names = layout.column_names(model, &data);
        let cols: Vec<usize> = u.names.iter().map(|n| names.iter().position(|c| c == n).unwrap()).collect();
        let k = cols.len();
        let j = DMatrix::from_fn(m, k, |i, a| jac[i * l + cols[a]]);
        let sigma2 = r.iter().map(|x| x * x).sum::<f64>() / (m - k) as f64;
        let cov = (j.transpose() * &j).try_inverse().unwrap() * sigma2;
        assert!((u.sigma / sigma2.sqrt() - 1.0).abs() < 1e-9, "{why}: σ̂ {} vs {}", u.sigma, sigma2.sqrt());
        for a in 0..k {
            for b in 0..k {
                let scale = (cov[(a, a)] * cov[(b, b)]).sqrt();
                let (got, want) = (u.covariance[a * k + b], cov[(a, b)]);
                assert!((got - want).abs() <= 1e-6 * scale, "{why}: covariance ({a}, {b}) {got} vs {want}");
            }
        }
    }
    assert!(
        stops.iter().any(|w| w.contains("cost") || w.contains("step")),
        "no fit reached a tolerance stop, so the reused factor is not tested: {stops:?}"
    );
}
