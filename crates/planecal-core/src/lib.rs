//! planecal-core: robot kinematic calibration with planar constraints.
//!
//! The layers follow the theory: [`model`] (links and named parameters) → [`kinematics`]
//! (FK and analytic Jacobians) → [`measure`] (planes, touches, points) → [`observe`]
//! (what the data can identify) → [`identify`] (Levenberg–Marquardt) → [`ik`] and
//! [`simulate`] (the reference study) → [`io`] (files).
//!
//! # The public API
//!
//! The crate root re-exports the types and functions of one calibration, from loading the data
//! to compensating a robot program (the list at the end of this file): a user of the common path
//! learns one path, `planecal_core::Name`. The modules stay public as namespaces for the rest
//! (option types, per-step results, the study's scenario types): names such as
//! `observe::Check`, `simulate::Run` or the two `Verdict`s (`diagnose::Verdict`,
//! `report::Verdict`) read best qualified, and flattening them all would make the root a list
//! of a hundred names with clashes. Every module exposes only what a user calls or reads;
//! what the algorithms share between themselves (the streamed QR reduction, the LM stop reason,
//! tolerances of internal checks) is `pub(crate)`. A few lower-level items stay public on
//! purpose: [`Problem::linearize`] (the identification Jacobian the observability report
//! summarises, for users who check it), [`simulate::stream_rng`] (the study's seeding, which the
//! Python front uses to reproduce its draws), [`io::assemble`] (the in-memory counterpart of
//! [`load_data`] for logs parsed from strings) and the thresholds that define reported results
//! ([`observe::DEFAULT_RANK_TOLERANCE`], [`observe::MOTION_TOLERANCE`]).
//!
//! Each entry point ([`load_data`], [`analyze`], [`calibrate`], [`select_model`],
//! [`compensate()`]) carries an example that runs as a test.

// Range checks are written `!(x <= limit)` on purpose: a NaN fails them, where `x > limit` would
// let it through.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
#![deny(missing_docs)]
#![warn(unreachable_pub)]

pub mod compensate;
pub mod diagnose;
pub mod error;
pub mod identify;
pub mod ik;
pub mod io;
pub mod kinematics;
mod linalg;
pub mod measure;
pub mod model;
pub mod named;
pub mod observe;
pub mod plan;
pub mod register;
pub mod report;
pub mod sanity;
pub mod select;
mod simd;
pub mod simulate;
mod trig;

pub use compensate::{Compensation, compensate};
pub use diagnose::{Diagnosis, diagnose};
pub use error::{Error, Result};
pub use identify::{Calibration, FitOptions, Loss, Status, Termination, calibrate};
pub use ik::{IkOptions, IkTarget};
pub use io::conventions::Conventions;
pub use io::{
    LoadedData, export_urdf, load_data, load_data_with_conventions, load_model_file, load_planes_file, load_urdf,
    save_model_file,
};
pub use kinematics::{Pose, Workspace};
pub use kinematics::{joint_jacobian, point_jacobian, tool_point, tool_pose};
pub use measure::{DataSet, Estimate, Layout, Plane, PlaneEntry, Problem};
pub use model::{JointType, Link, LinkGeometry, Model, ParamKind, Parameter};
pub use model::{PumaOptions, puma560, scara_rrp};
pub use observe::{ObservabilityReport, ObserveOptions, analyze};
pub use plan::{Plan, PlanOptions, plan, rank_layouts};
pub use report::CalibrationReport;
pub use sanity::{check_data, check_fit};
pub use select::{Candidate, Selection, select_model};
pub use simulate::{Scenario, StudyReport, run_study};
