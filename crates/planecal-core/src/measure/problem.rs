//! The one residual/Jacobian mechanism shared by known planes, estimated planes and points.
//!
//! Row of a touch `i` on plane `s`: residual `nₛᵀ r(p, qᵢ) + dₛ`, robot columns `nₛᵀ ∂r/∂p`, and
//! for an estimated plane the chart columns `(uᵀr, vᵀr, 1)`. A point measurement gives three rows
//! `r − target` with columns `∂r/∂p`. Rows: touches first, then points.

use rayon::prelude::*;

use super::dataset::DataSet;
use super::plane::Plane;
use crate::error::{Error, Result};
use crate::kinematics::Scratch;
use crate::model::{KinematicModel, ParamKind};

/// Kind of an unknown (a column of the identification Jacobian).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ColumnKind {
    /// A robot length parameter (m).
    Length,
    /// A robot angle parameter (rad).
    Angle,
    /// A tilt of an estimated plane's normal (rad).
    PlaneTilt,
    /// The offset of an estimated plane (m).
    PlaneOffset,
}

/// Which unknowns are estimated: chosen robot parameters plus every estimated plane (3 each).
#[derive(Clone, Debug, PartialEq)]
pub struct Layout {
    /// Model parameter index of each robot column.
    pub robot: Vec<usize>,
    /// First column of each plane's chart, `None` for a known plane.
    pub plane_columns: Vec<Option<usize>>,
    n_cols: usize,
}

impl Layout {
    /// Robot columns `robot` (model parameter indices) followed by the estimated planes' charts.
    pub fn new(data: &DataSet, robot: Vec<usize>) -> Self {
        let mut col = robot.len();
        let plane_columns = data
            .planes()
            .iter()
            .map(|p| {
                p.estimated.then(|| {
                    col += 3;
                    col - 3
                })
            })
            .collect();
        Layout { robot, plane_columns, n_cols: col }
    }

    /// Number of unknowns.
    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// Names of the unknowns: parameter names, then `<plane>.tilt_u`, `<plane>.tilt_v`, `<plane>.d`.
    pub fn column_names(&self, model: &KinematicModel, data: &DataSet) -> Vec<String> {
        let mut names: Vec<String> = self.robot.iter().map(|&i| model.parameters()[i].name.clone()).collect();
        for (s, c) in self.plane_columns.iter().enumerate() {
            if c.is_some() {
                let n = &data.planes()[s].name;
                names.extend([format!("{n}.tilt_u"), format!("{n}.tilt_v"), format!("{n}.d")]);
            }
        }
        names
    }

    /// Kinds of the unknowns, in column order.
    pub fn column_kinds(&self, model: &KinematicModel) -> Vec<ColumnKind> {
        let mut kinds: Vec<ColumnKind> = self
            .robot
            .iter()
            .map(|&i| match model.parameters()[i].kind {
                ParamKind::Length => ColumnKind::Length,
                ParamKind::Angle => ColumnKind::Angle,
            })
            .collect();
        for c in &self.plane_columns {
            if c.is_some() {
                kinds.extend([ColumnKind::PlaneTilt, ColumnKind::PlaneTilt, ColumnKind::PlaneOffset]);
            }
        }
        kinds
    }
}

/// A point in the search space: all model parameter values and all planes.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Values of every model parameter (fixed ones included).
    pub values: Vec<f64>,
    /// Every plane (known ones unchanged).
    pub planes: Vec<Plane>,
}

impl Estimate {
    /// The model's current values and the data set's planes.
    pub fn initial(model: &KinematicModel, data: &DataSet) -> Self {
        Estimate { values: model.values(), planes: data.planes().iter().map(|p| p.plane).collect() }
    }

    /// The estimate moved by `delta` (one entry per column of `layout`).
    pub fn step(&self, layout: &Layout, delta: &[f64]) -> Estimate {
        let mut next = self.clone();
        for (c, &i) in layout.robot.iter().enumerate() {
            next.values[i] += delta[c];
        }
        for (s, col) in layout.plane_columns.iter().enumerate() {
            if let Some(c) = *col {
                next.planes[s] = self.planes[s].retract([delta[c], delta[c + 1], delta[c + 2]]);
            }
        }
        next
    }
}

/// Touches per parallel work item: small problems stay on one thread.
const PAR_CHUNK: usize = 2048;

/// A calibration problem: model structure, data and the unknowns' layout.
#[derive(Clone, Copy, Debug)]
pub struct Problem<'a> {
    /// The model (its structure; values come from an [`Estimate`]).
    pub model: &'a KinematicModel,
    /// The measurements.
    pub data: &'a DataSet,
    /// The unknowns.
    pub layout: &'a Layout,
}

impl<'a> Problem<'a> {
    /// Checks that data, model and layout fit together.
    pub fn new(model: &'a KinematicModel, data: &'a DataSet, layout: &'a Layout) -> Result<Self> {
        data.validate(model)?;
        if let Some(&i) = layout.robot.iter().find(|&&i| i >= model.n_params()) {
            return Err(Error::Data(format!("parameter index {i} is out of range")));
        }
        if layout.plane_columns.len() != data.planes().len() {
            return Err(Error::Data("the layout was built for another data set".into()));
        }
        Ok(Problem { model, data, layout })
    }

    /// Number of residual rows.
    pub fn n_rows(&self) -> usize {
        self.data.n_rows()
    }

    /// Number of unknowns.
    pub fn n_cols(&self) -> usize {
        self.layout.n_cols()
    }

    /// Residuals at `est` into `r` (length `n_rows`).
    pub fn residuals(&self, est: &Estimate, r: &mut [f64]) {
        let (nt, model, data) = (self.data.n_touches(), self.model, self.data);
        let (touch_r, point_r) = r.split_at_mut(nt);
        touch_r.par_chunks_mut(PAR_CHUNK).enumerate().for_each(|(chunk, out)| {
            for (k, e) in out.iter_mut().enumerate() {
                let (s, q) = data.touch(chunk * PAR_CHUNK + k);
                *e = est.planes[s].signed_distance(&model.tool_pose_with(&est.values, q).translation);
            }
        });
        for (i, e) in point_r.chunks_exact_mut(3).enumerate() {
            let (q, target) = data.point(i);
            e.copy_from_slice((model.tool_pose_with(&est.values, q).translation - target).as_slice());
        }
    }

    /// Residuals into `r` and the identification Jacobian, row-major `n_rows × n_cols`, into `jac`.
    pub fn linearize(&self, est: &Estimate, r: &mut [f64], jac: &mut [f64]) {
        let (nt, nc) = (self.data.n_touches(), self.n_cols());
        debug_assert_eq!(jac.len(), self.n_rows() * nc);
        if nc == 0 {
            return self.residuals(est, r);
        }
        let (touch_r, point_r) = r.split_at_mut(nt);
        let (touch_j, point_j) = jac.split_at_mut(nt * nc);
        let np = self.model.n_params();
        let init = || (Scratch::new(self.model), vec![0.0; 3 * np]);
        touch_r.par_chunks_mut(PAR_CHUNK).zip(touch_j.par_chunks_mut(PAR_CHUNK * nc)).enumerate().for_each_init(
            init,
            |(scratch, tip_jac), (chunk, (rs, rows))| {
                for (k, (e, row)) in rs.iter_mut().zip(rows.chunks_exact_mut(nc)).enumerate() {
                    let (s, q) = self.data.touch(chunk * PAR_CHUNK + k);
                    let tip = self.model.point_jacobian_into(&est.values, q, scratch, tip_jac);
                    let plane = &est.planes[s];
                    let n = plane.normal();
                    *e = plane.signed_distance(&tip);
                    row.fill(0.0);
                    for (c, &p) in self.layout.robot.iter().enumerate() {
                        let d = &tip_jac[3 * p..3 * p + 3];
                        row[c] = n.x * d[0] + n.y * d[1] + n.z * d[2];
                    }
                    if let Some(c) = self.layout.plane_columns[s] {
                        let (u, v) = plane.tangent_basis();
                        row[c] = u.dot(&tip);
                        row[c + 1] = v.dot(&tip);
                        row[c + 2] = 1.0;
                    }
                }
            },
        );
        let (mut scratch, mut tip_jac) = init();
        for (i, (e, rows)) in point_r.chunks_exact_mut(3).zip(point_j.chunks_exact_mut(3 * nc)).enumerate() {
            let (q, target) = self.data.point(i);
            let tip = self.model.point_jacobian_into(&est.values, q, &mut scratch, &mut tip_jac);
            e.copy_from_slice((tip - target).as_slice());
            rows.fill(0.0);
            for (c, &p) in self.layout.robot.iter().enumerate() {
                for a in 0..3 {
                    rows[a * nc + c] = tip_jac[3 * p + a];
                }
            }
        }
    }

    /// Tool points at every touch and point reading (touch order, then points), at `est`.
    pub fn tool_points(&self, est: &Estimate) -> Vec<nalgebra::Vector3<f64>> {
        let touches = (0..self.data.n_touches()).map(|i| self.data.touch(i).1);
        let points = (0..self.data.n_points()).map(|i| self.data.point(i).0);
        touches.chain(points).map(|q| self.model.tool_pose_with(&est.values, q).translation).collect()
    }

    /// Full 3-D point Jacobians `∂r/∂p` of the robot columns at every reading, stacked
    /// row-major (`3·(n_touches + n_points) × n_robot`): what a point sensor would see.
    pub fn point_jacobian_stack(&self, est: &Estimate) -> Vec<f64> {
        let nr = self.layout.robot.len();
        let n = self.data.n_touches() + self.data.n_points();
        let mut out = vec![0.0; 3 * n * nr];
        let (mut scratch, mut tip_jac) = (Scratch::new(self.model), vec![0.0; 3 * self.model.n_params()]);
        for i in 0..n {
            let q = if i < self.data.n_touches() { self.data.touch(i).1 } else { self.data.point(i - self.data.n_touches()).0 };
            self.model.point_jacobian_into(&est.values, q, &mut scratch, &mut tip_jac);
            for (c, &p) in self.layout.robot.iter().enumerate() {
                for a in 0..3 {
                    out[(3 * i + a) * nr + c] = tip_jac[3 * p + a];
                }
            }
        }
        out
    }
}
