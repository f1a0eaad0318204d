//! Simulation: touch data from an "actual" robot, scenario files, and the reference study.

mod sample;
mod scenario;
mod study;

pub use sample::{patch_centre, perturb, place_touches, place_touches_at, stream_rng, JointNoise, NoiseShape, PlacedTouches, Sampling};
pub use scenario::{NoiseSpec, PaperValues, PerturbationSpec, PlaneSpec, RobotSpec, SamplingSpec, Scenario, SetupSpec, PAPER_STUDY};
pub use study::{run_study, run_study_cancellable, Cell, Repetition, Run, StudyReport};
