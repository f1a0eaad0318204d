//! A reduced reference study (few seeds) must show the paper's orderings, and scenario files
//! with bad input must fail with the file, line and key.

use std::path::Path;

use planecal_core::Error;
use planecal_core::simulate::{Cell, PAPER_STUDY, Scenario, StudyReport, run_study};

fn reduced_study(seeds: usize) -> StudyReport {
    let mut s = Scenario::from_toml(PAPER_STUDY, Path::new("paper_study.toml")).expect("the shipped study parses");
    s.repetitions = seeds;
    s.touch_counts.clear();
    run_study(&s, &|| {}).expect("the study runs")
}

fn cell<'a>(r: &'a StudyReport, setup: &str, noise: &str) -> &'a Cell {
    r.table.iter().find(|c| c.setup == setup && c.noise == noise).expect("cell present")
}

#[test]
fn reduced_study_shows_the_papers_orderings() {
    let r = reduced_study(6);
    let (i, ii, iii, iv) = (cell(&r, "I", "I"), cell(&r, "II", "I"), cell(&r, "III", "I"), cell(&r, "IV", "I"));
    for c in [i, ii, iii] {
        assert_eq!(c.calibrated, c.runs, "set-up {} should calibrate every run: {c:?}", c.setup);
        assert_eq!(c.rank, 23, "23 of 24 parameters identifiable in set-up {}", c.setup);
        assert!(c.condition_number > 100.0 && c.condition_number < 5000.0, "condition number in the hundreds: {c:?}");
        assert!(c.mean_error < 0.25 * c.uncalibrated_mean, "calibration must beat the nominal model by far: {c:?}");
    }
    // Large angles help, near-parallel planes hurt (II ≤ I < III; a 15 % margin for 6 seeds).
    assert!(ii.mean_error <= 1.15 * i.mean_error, "II {} vs I {}", ii.mean_error, i.mean_error);
    assert!(i.mean_error < iii.mean_error, "I {} vs III {}", i.mean_error, iii.mean_error);
    // Parallel planes fail: never reported as a calibration.
    assert_eq!(iv.calibrated, 0, "set-up IV must be flagged: {iv:?}");
    assert!(iv.rank < 23);
    // Errors rise with the noise type in set-up I.
    let (n1, n2, n3) = (cell(&r, "I", "I").mean_error, cell(&r, "I", "II").mean_error, cell(&r, "I", "III").mean_error);
    assert!(n1 < n2 && n2 < n3, "noise ordering: {n1} {n2} {n3}");
    // Magnitudes of the paper's (0.08 mm set-up I type I; 0.21 mm type III), within a factor 2.
    assert!(n1 > 0.04e-3 && n1 < 0.16e-3, "set-up I, noise I: {n1}");
    assert!(n3 > 0.105e-3 && n3 < 0.42e-3, "set-up I, noise III: {n3}");
}

#[test]
fn the_study_does_not_depend_on_the_thread_count() {
    let mut s = Scenario::from_toml(PAPER_STUDY, Path::new("paper_study.toml")).unwrap();
    s.repetitions = 1;
    s.setups.truncate(1);
    s.touch_counts = vec![110];
    let one =
        rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap().install(|| run_study(&s, &|| {}).unwrap());
    let two =
        rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap().install(|| run_study(&s, &|| {}).unwrap());
    // NaN marks empty cells, so compare the serialised reports.
    assert_eq!(serde_json::to_string(&one).unwrap(), serde_json::to_string(&two).unwrap());
}

fn input_error(text: &str) -> (usize, String, String) {
    match Scenario::from_toml(text, Path::new("my.toml")) {
        Err(Error::Input { path, line, field, message }) => {
            assert_eq!(path, Path::new("my.toml"));
            (line, field, message)
        }
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn unknown_key_is_named_with_its_line() {
    let text = PAPER_STUDY.replace("seed = 1999", "seed = 1999\ncolour = \"red\"");
    let (line, field, message) = input_error(&text);
    let expected = text.lines().position(|l| l.starts_with("colour")).unwrap() + 1;
    assert_eq!(line, expected);
    assert_eq!(field, "colour");
    assert!(message.contains("unknown field"), "{message}");
}

#[test]
fn missing_field_is_named() {
    let text = PAPER_STUDY.replace("repetitions = 100\n", "");
    let (_, field, message) = input_error(&text);
    assert_eq!(field, "repetitions", "{message}");
}

#[test]
fn impossible_noise_is_named_with_its_line() {
    let text = PAPER_STUDY.replace("joint_urad = 100.0", "joint_urad = -5.0");
    let (line, field, message) = input_error(&text);
    assert_eq!(field, "joint_urad");
    assert!(line > 0 && message.contains("-5"), "{line} {message}");
}

#[test]
fn unreachable_plane_says_how_many_touches_could_be_placed() {
    let text = PAPER_STUDY.replace(
        "{ name = \"III\", height_mm = 500.0, rx_deg = -10.0, ry_deg = 5.0 }",
        "{ name = \"III\", height_mm = 5000.0, rx_deg = -10.0, ry_deg = 5.0 }",
    );
    let mut s = Scenario::from_toml(&text, Path::new("far.toml")).unwrap();
    s.repetitions = 1;
    s.setups.truncate(1);
    s.touch_counts.clear();
    s.sampling.attempts_per_touch = 2;
    match run_study(&s, &|| {}) {
        Err(Error::Input { path, line, field, message }) => {
            assert_eq!(path, Path::new("far.toml"));
            let expected = text.lines().position(|l| l.contains("height_mm = 5000.0")).unwrap() + 1;
            assert_eq!(line, expected);
            assert!(field.contains("III"), "{field}");
            assert!(message.contains("only 0 of 40 touches"), "{message}");
        }
        other => panic!("expected an input error, got {other:?}"),
    }
}
