//! Model selection on simulated data: the study's full set is chosen when the data supports it,
//! and a smaller set when the data is thin and rough — and the smaller set really is better.

use nalgebra::Vector3;
use planecal_core::identify::FitOptions;
use planecal_core::measure::{DataSet, Plane, PlaneEntry};
use planecal_core::model::{puma560, KinematicModel, PumaOptions};
use planecal_core::select::{default_candidates, select_model, Folds};
use planecal_core::simulate::{perturb, place_touches, stream_rng, JointNoise, NoiseShape, Sampling};

struct Sim {
    nominal: KinematicModel,
    data: DataSet,
    ver_readings: Vec<Vec<f64>>,
    ver_truth: Vec<Vector3<f64>>,
}

fn simulate(planes: &[(f64, f64, f64)], per_plane: usize, roughness: f64, perturbed: &[usize], seed: u64) -> Sim {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let mut rng = stream_rng(seed, &[1]);
    let actual = perturb(&nominal, perturbed, 1e-3, 0.1f64.to_radians(), &mut rng).unwrap();
    let sampling = Sampling { roughness, ..Sampling::default() };
    let noise = JointNoise { shape: NoiseShape::UniformStd, intensity: 50e-6 };
    let entries: Vec<PlaneEntry> = planes
        .iter()
        .enumerate()
        .map(|(i, &(h, ax, ay))| PlaneEntry { name: format!("P{i}"), plane: Plane::from_height_and_tilts(h, ax.to_radians(), ay.to_radians()), estimated: false })
        .collect();
    let mut data = DataSet::new(6, entries.clone());
    for (s, e) in entries.iter().enumerate() {
        for q in place_touches(&actual, &e.plane, per_plane, &sampling, &mut rng).unwrap().joints {
            data.add_touch(s, &noise.apply(&q, &mut rng)).unwrap();
        }
    }
    let ver = place_touches(&actual, &Plane::from_height_and_tilts(0.5, 5f64.to_radians(), 10f64.to_radians()), 20, &sampling, &mut rng).unwrap();
    let ver_readings = ver.joints.iter().map(|q| noise.apply(q, &mut rng)).collect();
    Sim { nominal, data, ver_readings, ver_truth: ver.points }
}

fn verification_error(model: &KinematicModel, sim: &Sim) -> f64 {
    sim.ver_readings.iter().zip(&sim.ver_truth).map(|(q, p)| (model.tool_point(q).unwrap() - p).norm()).sum::<f64>() / sim.ver_truth.len() as f64
}

const SETUP_I: [(f64, f64, f64); 3] = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)];

#[test]
fn the_reference_study_chooses_the_identifiable_set() {
    let nominal = puma560(PumaOptions::default()).unwrap();
    let sim = simulate(&SETUP_I, 40, 10e-6, &nominal.free_indices(), 3);
    let cands = default_candidates(&sim.nominal);
    let sel = select_model(&sim.nominal, &sim.data, &cands, Folds::KFold { k: 10, seed: 1 }, None, &FitOptions::default(), None).unwrap();
    let chosen = &sel.scores[sel.chosen];
    assert_eq!(chosen.candidate.name, "full", "{:#?}", sel.explanation);
    assert_eq!(chosen.identified, 23);
    assert!(sel.guard.is_none(), "{:?}", sel.guard);
    // Against the in-sample residual standard error (the raw in-sample RMS is biased low by
    // √((m − p)/m) ≈ 0.9 for 120 touches and 23 parameters).
    assert!(chosen.held_out_rms <= 1.2 * chosen.in_sample_sigma, "held-out {} vs in-sample σ̂ {}", chosen.held_out_rms, chosen.in_sample_sigma);
    assert!(sel.predicted.as_ref().unwrap().predicts_improvement());
}

#[test]
fn thin_rough_data_gets_a_smaller_set_and_the_full_set_would_have_been_worse() {
    // The actual robot differs in joint offsets only; two planes of 15 touches, 20 µm roughness.
    let nominal = puma560(PumaOptions::default()).unwrap();
    let offsets: Vec<usize> = nominal.joint_offset_indices();
    let sim = simulate(&SETUP_I[..2], 15, 20e-6, &offsets, 11);
    let cands = default_candidates(&sim.nominal);
    let sel = select_model(&sim.nominal, &sim.data, &cands, Folds::KFold { k: 5, seed: 2 }, None, &FitOptions::default(), None).unwrap();
    let chosen = &sel.scores[sel.chosen];
    assert_ne!(chosen.candidate.name, "full", "{:#?}", sel.explanation);
    // The full set fitted to the same touches, checked on the verification plane.
    let full = cands.iter().find(|c| c.name == "full").unwrap();
    let mut full_model = sim.nominal.clone();
    let names: Vec<&str> = full.parameters.iter().map(String::as_str).collect();
    full_model.set_free_only(&names).unwrap();
    let full_fit = planecal_core::identify::calibrate(&full_model, &sim.data, &FitOptions::default()).unwrap();
    let chosen_error = verification_error(sel.calibration.as_ref().unwrap().calibrated_model(), &sim);
    let full_error = verification_error(full_fit.calibrated_model(), &sim);
    assert!(full_error > chosen_error, "full set {full_error} vs chosen {chosen_error}: {:#?}", sel.explanation);
}

#[test]
fn the_guard_fires_when_nothing_beats_the_nominal_model() {
    // The actual robot is the nominal one: no candidate can beat it on held-out touches.
    let sim = simulate(&SETUP_I, 20, 10e-6, &[], 5);
    let cands = default_candidates(&sim.nominal);
    let sel = select_model(&sim.nominal, &sim.data, &cands, Folds::LeaveOnePlaneOut, None, &FitOptions::default(), None).unwrap();
    assert!(sel.guard.is_some(), "{:#?}", sel.explanation);
}
