//! A planned touch: what the planner proposes, a touch program stores and a simulated
//! execution runs (it sits here, below all three).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// One candidate touch: joint targets reaching a point of a plane with the tool along `approach`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Index of the plane touched.
    pub plane: usize,
    /// Joint targets (rad, m) on the nominal model.
    pub joints: Vec<f64>,
    /// Unit direction the tool moves along to touch: its axis when the policy constrains it,
    /// else the plane normal; it points into the plane.
    pub approach: Vector3<f64>,
}
