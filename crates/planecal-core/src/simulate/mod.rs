//! Simulation: touch data from an "actual" robot, scenario files, and the reference study.

mod sample;
mod scenario;
mod study;

pub(crate) use sample::Patch;
pub use sample::{
    JointNoise, NoiseShape, PlacedTouches, Sampling, patch_centre, perturb, place_touches, place_touches_at, stream_rng,
};
pub use scenario::{
    NoiseSpec, PAPER_STUDY, PaperValues, PerturbationSpec, PlaneSpec, RobotSpec, SamplingSpec, Scenario, SetupSpec,
};
pub use study::{Cell, Readings, Repetition, Run, StudyReport, run_study, run_study_cancellable};
