//! Parameter Jacobians of the tool point: the full `∂r/∂p` (three rows) and its projection on
//! a measuring direction (one row, the identification row of a touch on a plane).

use nalgebra::Vector3;

use super::Workspace;
use crate::model::Model;

/// Tool point and the point Jacobian `∂r/∂p` at joints `q`: row `a` (the x, y or z component,
/// one value per parameter) is left in [`Workspace::row`]`(a)`. Hot path: no allocation, no
/// checks beyond debug assertions.
#[inline]
pub fn point_jacobian(model: &Model, params: &[f64], ws: &mut Workspace, q: &[f64]) -> Vector3<f64> {
    ws.sweep(model, params, q, [Vector3::x(), Vector3::y(), Vector3::z()])
}

/// Tool point and `dᵀ ∂r/∂p` at joints `q`, left in [`Workspace::row`]`(0)`: the parameter
/// Jacobian of the tool point's component along `direction` — for a touch, the plane normal.
/// Cheaper than [`point_jacobian`]: one direction is carried instead of three. Unchecked hot
/// path.
#[inline]
pub fn projected_jacobian(
    model: &Model,
    params: &[f64],
    ws: &mut Workspace,
    q: &[f64],
    direction: &Vector3<f64>,
) -> Vector3<f64> {
    ws.sweep(model, params, q, [*direction])
}
