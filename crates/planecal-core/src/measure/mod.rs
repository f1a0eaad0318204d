//! Measurements: planes, touches and points, and the residual/Jacobian they define.

mod candidate;
mod dataset;
mod plane;
mod problem;

pub use candidate::Candidate;
pub use dataset::{DataSet, GaugeBlock, PlaneEntry};
pub use plane::Plane;
pub(crate) use problem::Reduced;
pub use problem::{ColumnKind, Estimate, Layout, Problem};
