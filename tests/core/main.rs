//! The integration and property tests of planecal-core: one test binary, one module per area.
//! Expectations come from the theory (docs/theory.md), independent references (Pinocchio,
//! nalgebra, closed forms) and real data, never from the code under test.

#[path = "../common/mod.rs"]
mod common;

mod compensate;
mod conventions;
mod diagnose;
mod fuzz_corpus;
mod gauge;
mod identify;
mod io;
mod kinematics;
mod module_cycles;
mod observability_kinds;
mod observe;
mod plan;
mod plan_roundtrip;
mod recalibrate;
mod rosbag;
mod roundtrip;
mod sanity;
mod select;
mod select_real;
mod study;
