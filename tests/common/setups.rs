//! The study's plane set-ups, read from the shipped scenario file so tests and study agree.

use std::path::Path;

use planecal_core::measure::Plane;
use planecal_core::simulate::{PAPER_STUDY, Scenario};

/// The calibration planes of set-up `setup` (`I` … `IV`) of the paper study.
pub fn setup_planes(setup: &str) -> Vec<Plane> {
    let study = Scenario::from_toml(PAPER_STUDY, Path::new("paper_study.toml")).expect("the shipped study parses");
    study
        .setups
        .iter()
        .find(|s| s.name == setup)
        .unwrap_or_else(|| panic!("unknown set-up {setup}"))
        .planes
        .iter()
        .map(|p| p.plane())
        .collect()
}
