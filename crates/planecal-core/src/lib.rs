//! planecal-core: robot kinematic calibration with planar constraints.
//!
//! The layers follow the theory: [`model`] (links and named parameters) → [`kinematics`]
//! (FK and analytic Jacobians) → [`measure`] (planes, touches, points) → [`observe`]
//! (what the data can identify) → [`identify`] (Levenberg–Marquardt) → [`ik`] and
//! [`simulate`] (the reference study) → [`io`] (files).

pub mod compensate;
pub mod diagnose;
pub mod error;
pub mod io;
pub mod identify;
pub mod ik;
pub mod kinematics;
mod linalg;
mod trig;
pub mod measure;
pub mod model;
pub mod named;
pub mod register;
pub mod report;
pub mod sanity;
pub mod observe;
pub mod select;
pub mod simulate;

pub use error::{Error, Result};
pub use kinematics::{Pose, Workspace};
pub use model::{Model, Link, JointType, LinkGeometry, ParamKind, Parameter};
