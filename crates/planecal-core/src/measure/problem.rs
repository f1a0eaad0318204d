//! The one residual/Jacobian mechanism shared by known planes, estimated planes and points.
//!
//! Row of a touch `i` on plane `s`: residual `nₛᵀ r(p, qᵢ) + dₛ`, robot columns `nₛᵀ ∂r/∂p`, and
//! for an estimated plane the chart columns `(uᵀr, vᵀr, 1)`. A point measurement gives three rows
//! `r − target` with columns `∂r/∂p`. Rows: touches first, then points. The second face of an
//! estimated gauge block has no chart of its own: its rows take the first face's chart columns
//! with the sign flipped (docs/theory.md, "Gauge block").

use rayon::prelude::*;

use super::dataset::DataSet;
use super::plane::Plane;
use crate::error::{Error, Result};
use crate::kinematics::{Workspace, point_jacobian, projected_jacobian, tool_point};
use crate::model::{Model, ParamKind};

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
    /// First column of each plane's chart, `None` for a known plane (and for the second face
    /// of an estimated gauge block, which moves with its first face).
    pub plane_columns: Vec<Option<usize>>,
    /// For the second face of an estimated gauge block: its first face and the separation (m).
    tied: Vec<Option<(usize, f64)>>,
    n_cols: usize,
}

impl Layout {
    /// Robot columns `robot` (model parameter indices) followed by the estimated planes' charts.
    pub fn new(data: &DataSet, robot: Vec<usize>) -> Self {
        let mut tied = vec![None; data.planes().len()];
        for g in data.gauges().iter().filter(|g| data.planes()[g.faces[0]].estimated) {
            tied[g.faces[1]] = Some((g.faces[0], g.separation));
        }
        let mut col = robot.len();
        let plane_columns = data
            .planes()
            .iter()
            .zip(&tied)
            .map(|(p, t)| {
                (p.estimated && t.is_none()).then(|| {
                    col += 3;
                    col - 3
                })
            })
            .collect();
        Layout { robot, plane_columns, tied, n_cols: col }
    }

    /// The chart that moves plane `s`: its first column, the plane whose tangent basis it uses,
    /// and the sign of its rows (−1 on the second face of a gauge block, whose normal and offset
    /// are the first face's negated); `None` for a known plane.
    fn chart(&self, s: usize) -> Option<(usize, usize, f64)> {
        match self.tied[s] {
            Some((first, _)) => self.plane_columns[first].map(|c| (c, first, -1.0)),
            None => self.plane_columns[s].map(|c| (c, s, 1.0)),
        }
    }

    /// Number of unknowns.
    pub fn n_cols(&self) -> usize {
        self.n_cols
    }

    /// Names of the unknowns: parameter names, then `<plane>.tilt_u`, `<plane>.tilt_v`, `<plane>.d`.
    pub fn column_names(&self, model: &Model, data: &DataSet) -> Vec<String> {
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
    pub fn column_kinds(&self, model: &Model) -> Vec<ColumnKind> {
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
    pub fn initial(model: &Model, data: &DataSet) -> Self {
        Estimate { values: model.values().to_vec(), planes: data.planes().iter().map(|p| p.plane).collect() }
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
        for (s, tie) in layout.tied.iter().enumerate() {
            if let Some((first, separation)) = *tie {
                next.planes[s] = next.planes[first].opposite_face(separation);
            }
        }
        next
    }
}

/// Touches per parallel work item: small problems stay on one thread.
const PAR_CHUNK: usize = 1024;
/// Observations per block of the streamed reduction.
const REDUCE_BLOCK: usize = 256;
/// Blocks per independently reduced group (the unit of parallel work).
const REDUCE_GROUP: usize = 4;

/// The active columns of a reduction, split by where their values come from, each with its
/// column in the reduced block and its scale: robot columns read the kinematic row, chart
/// columns the touch's plane chart (zero for another plane's chart and for point rows).
struct ActiveColumns {
    /// (block column, model parameter, scale).
    robot: Vec<(usize, usize, f64)>,
    /// (block column, layout column, scale).
    chart: Vec<(usize, usize, f64)>,
    /// The block column of the residual (the number of active columns).
    residual: usize,
    /// One past the largest model parameter of `robot` (the kinematic row must be this long).
    params_end: usize,
}

impl ActiveColumns {
    /// `active` (layout columns) with `scales` (one per active column, 1 if `None`).
    fn new(layout: &Layout, active: &[usize], scales: Option<&[f64]>) -> Self {
        let (mut robot, mut chart) = (vec![], vec![]);
        for (j, &c) in active.iter().enumerate() {
            let scale = scales.map_or(1.0, |s| s[j]);
            match layout.robot.get(c) {
                Some(&p) => robot.push((j, p, scale)),
                None => chart.push((j, c, scale)),
            }
        }
        let params_end = robot.iter().map(|&(_, p, _)| p + 1).max().unwrap_or(0);
        ActiveColumns { robot, chart, residual: active.len(), params_end }
    }

    /// One row of the block: `w · x · scale` of each active column's Jacobian entry `x` (the
    /// kinematic row `kinematic`, the chart values `(first column, values)` of the row's plane),
    /// then `w · residual`; adds ½(w · residual)² to `cost`.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn write(
        &self,
        out: &mut faer::MatMut<'_, f64>,
        row: usize,
        w: f64,
        kinematic: &[f64],
        chart: Option<(usize, [f64; 3])>,
        residual: f64,
        cost: &mut f64,
    ) {
        // The robot columns are most of a row: written without per-value bounds checks (the
        // checks cost more than the values themselves), after one check here.
        assert!(row < out.nrows() && self.residual < out.ncols() && self.params_end <= kinematic.len());
        let (at, cs) = (out.as_mut().row_mut(row).as_ptr_mut(), out.col_stride());
        for &(j, p, scale) in &self.robot {
            // SAFETY: `j < residual < out.ncols()` (`j` enumerates the active columns, asserted
            // above) and `row < out.nrows()`, so `at + j·cs` is the element (row, j) of `out`;
            // `p < params_end ≤ kinematic.len()`.
            unsafe { *at.offset(j as isize * cs) = w * *kinematic.get_unchecked(p) * scale };
        }
        for &(j, c, scale) in &self.chart {
            let x = match chart {
                Some((first, values)) if (first..first + 3).contains(&c) => values[c - first],
                _ => 0.0,
            };
            out[(row, j)] = w * x * scale;
        }
        out[(row, self.residual)] = w * residual;
        *cost += 0.5 * (w * residual).powi(2);
    }
}

/// The reduced least-squares problem: `R` (k × k upper triangular), `Qᵀr` and the cost ½‖W r‖².
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Reduced {
    /// Triangular factor of the weighted, scaled active Jacobian.
    pub(crate) r: nalgebra::DMatrix<f64>,
    /// `Qᵀ·(W r)`, the residual in the factor's basis.
    pub(crate) qtr: nalgebra::DVector<f64>,
    /// ½ Σ wᵢ rᵢ².
    pub(crate) cost: f64,
}

impl Reduced {
    /// The reduction of the columns `keep` only (indices into this one's columns), without a
    /// new pass over the data: `[R | Qᵀr]` restricted to them and re-triangularised spans the
    /// same column geometry, so it equals a fresh reduction up to the signs of its rows.
    ///
    /// The kept columns are folded like a block of rows of the data (`l` rows, the factor's),
    /// the structured fold's cost instead of a dense QR's.
    pub(crate) fn restrict(&self, keep: &[usize]) -> Reduced {
        let (l, k) = (self.r.nrows(), keep.len());
        let mut tri = crate::linalg::Triangularizer::new(k + 1, l);
        let mut block = tri.block_mut(l);
        for i in 0..l {
            for (j, &c) in keep.iter().enumerate() {
                block[(i, j)] = self.r[(i, c)];
            }
            block[(i, k)] = self.qtr[i];
        }
        tri.fold(l);
        let f = tri.factor();
        Reduced {
            r: nalgebra::DMatrix::from_fn(k, k, |i, j| f[(i, j)]),
            qtr: nalgebra::DVector::from_fn(k, |i, _| f[(i, k)]),
            cost: self.cost,
        }
    }
}

/// A calibration problem: model structure, data and the unknowns' layout. Built only by
/// [`Problem::new`], whose checks every algorithm relies on (the fields are read through
/// accessors so that a user cannot pair a layout with another data set).
#[derive(Clone, Copy, Debug)]
pub struct Problem<'a> {
    /// The model (its structure; values come from an [`Estimate`]).
    pub(crate) model: &'a Model,
    /// The measurements.
    pub(crate) data: &'a DataSet,
    /// The unknowns.
    pub(crate) layout: &'a Layout,
}

impl<'a> Problem<'a> {
    /// Checks that data, model and layout fit together.
    pub fn new(model: &'a Model, data: &'a DataSet, layout: &'a Layout) -> Result<Self> {
        data.validate(model)?;
        if let Some(&i) = layout.robot.iter().find(|&&i| i >= model.n_params()) {
            return Err(Error::Data(format!("parameter index {i} is out of range")));
        }
        if layout.plane_columns.len() != data.planes().len() {
            return Err(Error::Data("the layout was built for another data set".into()));
        }
        Ok(Problem { model, data, layout })
    }

    /// The model (its structure; values come from an [`Estimate`]).
    pub fn model(&self) -> &'a Model {
        self.model
    }

    /// The measurements.
    pub fn data(&self) -> &'a DataSet {
        self.data
    }

    /// The unknowns.
    pub fn layout(&self) -> &'a Layout {
        self.layout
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
        touch_r.par_chunks_mut(PAR_CHUNK).enumerate().for_each_init(
            || Workspace::new(model),
            |ws, (chunk, out)| {
                for (k, e) in out.iter_mut().enumerate() {
                    let (s, q) = data.touch(chunk * PAR_CHUNK + k);
                    *e = est.planes[s].signed_distance(&tool_point(model, &est.values, ws, q));
                }
            },
        );
        point_r.par_chunks_mut(3 * PAR_CHUNK).enumerate().for_each_init(
            || Workspace::new(model),
            |ws, (chunk, out)| {
                for (k, e) in out.chunks_exact_mut(3).enumerate() {
                    let (q, target) = data.point(chunk * PAR_CHUNK + k);
                    e.copy_from_slice((tool_point(model, &est.values, ws, q) - target).as_slice());
                }
            },
        );
    }

    /// Number of observations: touches, then point measurements.
    fn n_obs(&self) -> usize {
        self.data.n_touches() + self.data.n_points()
    }

    /// First residual row of observation `o`.
    fn row_of(&self, o: usize) -> usize {
        let nt = self.data.n_touches();
        if o <= nt { o } else { nt + 3 * (o - nt) }
    }

    /// The identification rows of observations `obs` at `est`, in order: for each row its index
    /// among all rows, its kinematic row (every model parameter's entry, from `ws`), the values
    /// of its plane's chart columns `(first column, values)` when the plane is estimated, and
    /// its residual, handed to `row`. The one walk behind [`Problem::fill`] and
    /// [`Problem::fill_reduced`], so both write the same values.
    #[inline(always)]
    fn walk_rows(
        &self,
        est: &Estimate,
        obs: std::ops::Range<usize>,
        ws: &mut Workspace,
        mut row: impl FnMut(usize, &[f64], Option<(usize, [f64; 3])>, f64),
    ) {
        let nt = self.data.n_touches();
        for o in obs {
            if o < nt {
                let (s, q) = self.data.touch(o);
                let plane = &est.planes[s];
                let tip = projected_jacobian(self.model, &est.values, ws, q, &plane.normal());
                let chart = self.layout.chart(s).map(|(c, owner, sign)| {
                    let (u, v) = est.planes[owner].tangent_basis();
                    (c, [sign * u.dot(&tip), sign * v.dot(&tip), sign])
                });
                row(o, ws.row(0), chart, plane.signed_distance(&tip));
            } else {
                let (q, target) = self.data.point(o - nt);
                let tip = point_jacobian(self.model, &est.values, ws, q);
                let first = self.row_of(o);
                for a in 0..3 {
                    row(first + a, ws.row(a), None, tip[a] - target[a]);
                }
            }
        }
    }

    /// Residuals and Jacobian rows (row-major, `n_cols` wide) of observations `obs`, into the
    /// front of `r` and `jac`, which must hold that many rows.
    fn fill(&self, est: &Estimate, obs: std::ops::Range<usize>, ws: &mut Workspace, r: &mut [f64], jac: &mut [f64]) {
        let nc = self.n_cols();
        let robot = &self.layout.robot;
        let mut i = 0;
        self.walk_rows(est, obs, ws, |_, kinematic, chart, residual| {
            r[i] = residual;
            let out = &mut jac[i * nc..(i + 1) * nc];
            for (c, &k) in robot.iter().enumerate() {
                out[c] = kinematic[k];
            }
            out[robot.len()..].fill(0.0);
            if let Some((c, values)) = chart {
                out[c..c + 3].copy_from_slice(&values);
            }
            i += 1;
        });
    }

    /// The reduction's rows of observations `obs` straight into `out` (`rows × (k + 1)`): the
    /// active columns weighted and scaled, then the weighted residual, adding ½(w r)² per row to
    /// `cost`, and the unweighted residuals into `kept` when given (one per row). Each value is
    /// `w · x · scale` of the Jacobian entry `x` that [`Problem::fill`] writes, so the block is
    /// bit for bit the gather of those rows, without the full-width rows (zeros in every other
    /// plane's columns) and the second copy.
    #[allow(clippy::too_many_arguments)]
    fn fill_reduced(
        &self,
        est: &Estimate,
        obs: std::ops::Range<usize>,
        ws: &mut Workspace,
        columns: &ActiveColumns,
        sqrt_w: Option<&[f64]>,
        mut out: faer::MatMut<'_, f64>,
        mut kept: Option<&mut [f64]>,
        cost: &mut f64,
    ) {
        let mut i = 0;
        // Inlined into both branches of the walk: called once per row of every pass.
        self.walk_rows(
            est,
            obs,
            ws,
            #[inline(always)]
            |row, kinematic, chart, residual| {
                let w = sqrt_w.map_or(1.0, |w| w[row]);
                columns.write(&mut out, i, w, kinematic, chart, residual, cost);
                if let Some(r) = kept.as_deref_mut() {
                    r[i] = residual;
                }
                i += 1;
            },
        );
    }

    /// Residuals into `r` and the identification Jacobian, row-major `n_rows × n_cols`, into `jac`.
    pub fn linearize(&self, est: &Estimate, r: &mut [f64], jac: &mut [f64]) {
        let nc = self.n_cols();
        debug_assert_eq!(jac.len(), self.n_rows() * nc);
        if nc == 0 {
            return self.residuals(est, r);
        }
        // Split rows at observation boundaries into chunks that threads fill independently.
        let mut parts = vec![];
        let (mut r_rest, mut j_rest) = (r, jac);
        for start in (0..self.n_obs()).step_by(PAR_CHUNK) {
            let obs = start..(start + PAR_CHUNK).min(self.n_obs());
            let rows = self.row_of(obs.end) - self.row_of(obs.start);
            let (rh, rt) = std::mem::take(&mut r_rest).split_at_mut(rows);
            let (jh, jt) = std::mem::take(&mut j_rest).split_at_mut(rows * nc);
            (r_rest, j_rest) = (rt, jt);
            parts.push((obs, rh, jh));
        }
        parts
            .into_par_iter()
            .for_each_init(|| Workspace::new(self.model), |ws, (obs, rh, jh)| self.fill(est, obs, ws, rh, jh));
    }

    /// The triangular factor of the weighted, column-scaled active Jacobian augmented by the
    /// residual: `[W·J_A·S | W·r] = Q·T`, accumulated over row blocks so that the full Jacobian
    /// never exists (memory grows with the block, not with the touches). Blocks are grouped in a
    /// fixed way, so the result does not depend on the thread count.
    pub(crate) fn reduce(
        &self,
        est: &Estimate,
        active: &[usize],
        scales: Option<&[f64]>,
        sqrt_w: Option<&[f64]>,
    ) -> Reduced {
        self.reduce_rows(est, active, scales, sqrt_w, None)
    }

    /// [`Problem::reduce`] without scales, also writing the (unweighted) residuals at `est` into
    /// `r` (length `n_rows`) as the rows are walked, so a caller that needs both makes one pass
    /// over the data instead of two.
    pub(crate) fn reduce_with_residuals(
        &self,
        est: &Estimate,
        active: &[usize],
        sqrt_w: Option<&[f64]>,
        r: &mut [f64],
    ) -> Reduced {
        assert_eq!(r.len(), self.n_rows(), "one residual per row");
        self.reduce_rows(est, active, None, sqrt_w, Some(r))
    }

    fn reduce_rows(
        &self,
        est: &Estimate,
        active: &[usize],
        scales: Option<&[f64]>,
        sqrt_w: Option<&[f64]>,
        residuals: Option<&mut [f64]>,
    ) -> Reduced {
        let k = active.len();
        let n_obs = self.n_obs();
        let group_obs = REDUCE_BLOCK * REDUCE_GROUP;
        // Each group with its rows of `residuals`, when they are kept.
        let mut rest = residuals;
        let groups: Vec<(std::ops::Range<usize>, Option<&mut [f64]>)> = (0..n_obs)
            .step_by(group_obs.max(1))
            .map(|s| {
                let obs = s..(s + group_obs).min(n_obs);
                let rows = self.row_of(obs.end) - self.row_of(obs.start);
                let mine = rest.take().map(|r| {
                    let (head, tail) = r.split_at_mut(rows);
                    rest = Some(tail);
                    head
                });
                (obs, mine)
            })
            .collect();
        let columns = ActiveColumns::new(self.layout, active, scales);
        let reduce_group = |(obs, mut residuals): (std::ops::Range<usize>, Option<&mut [f64]>)| {
            let mut ws = Workspace::new(self.model);
            // Buffers for the largest block of this group, not of any group: a small fit would
            // otherwise allocate and zero 768 rows per pass to fill a hundred.
            let block_rows = (obs.clone().step_by(REDUCE_BLOCK))
                .map(|s| self.row_of((s + REDUCE_BLOCK).min(obs.end)) - self.row_of(s))
                .max()
                .unwrap_or(0);
            let mut tri = crate::linalg::Triangularizer::new(k + 1, block_rows);
            let mut cost = 0.0;
            let first_row = self.row_of(obs.start);
            for start in obs.clone().step_by(REDUCE_BLOCK) {
                let block = start..(start + REDUCE_BLOCK).min(obs.end);
                let (from, to) = (self.row_of(block.start) - first_row, self.row_of(block.end) - first_row);
                let kept = residuals.as_deref_mut().map(|r| &mut r[from..to]);
                self.fill_reduced(est, block, &mut ws, &columns, sqrt_w, tri.block_mut(to - from), kept, &mut cost);
                tri.fold(to - from);
            }
            (tri.factor().to_owned(), cost)
        };
        let mut parts: Vec<(faer::Mat<f64>, f64)> = if groups.len() > 1 {
            groups.into_par_iter().map(reduce_group).collect()
        } else {
            groups.into_iter().map(reduce_group).collect()
        };
        let cost = parts.iter().map(|(_, c)| c).sum();
        let t = match parts.as_mut_slice() {
            [] => faer::Mat::<f64>::zeros(k + 1, k + 1),
            [(t, _)] => std::mem::replace(t, faer::Mat::new()),
            // The groups' factors, stacked in group order, are folded like blocks.
            _ => {
                let mut tri = crate::linalg::Triangularizer::new(k + 1, k + 1);
                for (part, _) in &parts {
                    tri.block_mut(k + 1).copy_from(part);
                    tri.fold(k + 1);
                }
                tri.factor().to_owned()
            }
        };
        Reduced {
            r: nalgebra::DMatrix::from_fn(k, k, |i, j| if i < t.nrows() { t[(i, j)] } else { 0.0 }),
            qtr: nalgebra::DVector::from_fn(k, |i, _| if i < t.nrows() { t[(i, k)] } else { 0.0 }),
            cost,
        }
    }

    /// Tool points at every `stride`-th reading (touches, then points), at `est`.
    pub fn tool_points(&self, est: &Estimate, stride: usize) -> Vec<nalgebra::Vector3<f64>> {
        let nt = self.data.n_touches();
        let readings: Vec<usize> = (0..self.n_obs()).step_by(stride.max(1)).collect();
        readings
            .par_iter()
            .with_min_len(PAR_CHUNK)
            .map_init(
                || Workspace::new(self.model),
                |ws, &i| {
                    let q = if i < nt { self.data.touch(i).1 } else { self.data.point(i - nt).0 };
                    tool_point(self.model, &est.values, ws, q)
                },
            )
            .collect()
    }

    /// Full 3-D point Jacobians `∂r/∂p` of the robot columns at every `stride`-th reading
    /// (touches, then points), stacked by reading (`3·readings × n_robot`, column-major as
    /// nalgebra keeps it, written in place): what a point sensor would see; with the tool points
    /// there, which the same walk yields.
    pub(crate) fn point_jacobian_stack(
        &self,
        est: &Estimate,
        stride: usize,
    ) -> (Vec<nalgebra::Vector3<f64>>, nalgebra::DMatrix<f64>) {
        let nr = self.layout.robot.len();
        let readings: Vec<usize> = (0..self.n_obs()).step_by(stride.max(1)).collect();
        let rows = 3 * readings.len();
        let mut out = vec![0.0; rows * nr];
        let mut tips = Vec::with_capacity(readings.len());
        let mut ws = Workspace::new(self.model);
        for (reading, &i) in readings.iter().enumerate() {
            let q = if i < self.data.n_touches() {
                self.data.touch(i).1
            } else {
                self.data.point(i - self.data.n_touches()).0
            };
            tips.push(point_jacobian(self.model, &est.values, &mut ws, q));
            // Column `c` starts at `c·rows` (column-major).
            let (x, y, z) = (ws.row(0), ws.row(1), ws.row(2));
            for (c, &k) in self.layout.robot.iter().enumerate() {
                let at = &mut out[c * rows + 3 * reading..c * rows + 3 * reading + 3];
                at.copy_from_slice(&[x[k], y[k], z[k]]);
            }
        }
        (tips, nalgebra::DMatrix::from_vec(rows, nr, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measure::PlaneEntry;
    use crate::model::{PumaOptions, puma560};
    use nalgebra::{DMatrix, DVector, Vector3};
    use rand::Rng;

    /// The PUMA 560 with every parameter a column (without touching the model's free set), data
    /// from [`two_plane_data`], and the random stream `(seed, stream)` after drawing it.
    fn two_plane_set_up(
        seed: u64,
        stream: u64,
        touches: usize,
        points: usize,
    ) -> (crate::model::Model, DataSet, Layout, rand_chacha::ChaCha8Rng) {
        let model = puma560(PumaOptions::default()).unwrap();
        let mut rng = crate::simulate::stream_rng(seed, &[stream]);
        let data = two_plane_data(&mut rng, touches, points);
        let layout = Layout::new(&data, (0..model.n_params()).collect());
        (model, data, layout, rng)
    }

    /// PUMA readings at random joints (not on the planes: the tests compare reductions, not
    /// fits) on a known floor and an estimated tilted plane, alternately, then point readings.
    fn two_plane_data(rng: &mut impl Rng, touches: usize, points: usize) -> DataSet {
        let planes =
            [Plane::from_height_and_tilts(0.0, 0.0, 0.0), Plane::new(Vector3::new(0.2, 1.0, 0.1), -0.3).unwrap()];
        let entries: Vec<PlaneEntry> = planes
            .iter()
            .enumerate()
            .map(|(s, p)| PlaneEntry { name: format!("P{s}"), plane: *p, estimated: s == 1 })
            .collect();
        let mut data = DataSet::new(6, entries);
        for i in 0..touches {
            let q: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
            data.add_touch(i % 2, &q).unwrap();
        }
        for _ in 0..points {
            let q: Vec<f64> = (0..6).map(|_| rng.random_range(-1.5..1.5)).collect();
            data.add_point(&q, Vector3::new(0.3, 0.1, 0.2)).unwrap();
        }
        data
    }

    /// The reduction's rows written straight into the block equal, bit for bit, the gather of
    /// the full-width rows of [`Problem::fill`] weighted and scaled (`w · x · scale`): touches on
    /// a known and an estimated plane, point rows, a subset of columns of both kinds.
    #[test]
    fn the_block_rows_are_the_weighted_scaled_gather_of_the_full_rows() {
        let (model, data, layout, mut rng) = two_plane_set_up(2026, 19, 40, 7);
        let problem = Problem::new(&model, &data, &layout).unwrap();
        let est = Estimate::initial(&model, &data);
        let (m, l) = (problem.n_rows(), problem.n_cols());
        let active: Vec<usize> = (0..l).filter(|c| c % 3 != 1).collect();
        assert!(active.iter().any(|&c| c >= layout.robot.len()), "a chart column is active");
        let scales: Vec<f64> = (0..active.len()).map(|_| rng.random_range(0.5..2.0)).collect();
        let sqrt_w: Vec<f64> = (0..m).map(|_| rng.random_range(0.2..1.0)).collect();
        let mut ws = Workspace::new(&model);
        let (mut r, mut rows) = (vec![0.0; m], vec![0.0; m * l]);
        problem.fill(&est, 0..problem.n_obs(), &mut ws, &mut r, &mut rows);
        let columns = ActiveColumns::new(&layout, &active, Some(&scales));
        let mut block = faer::Mat::<f64>::zeros(m, active.len() + 1);
        let mut cost = 0.0;
        problem.fill_reduced(
            &est,
            0..problem.n_obs(),
            &mut ws,
            &columns,
            Some(&sqrt_w),
            block.as_mut(),
            None,
            &mut cost,
        );
        let mut expected_cost = 0.0;
        for i in 0..m {
            let w = sqrt_w[i];
            for (j, (&c, &sc)) in active.iter().zip(&scales).enumerate() {
                assert_eq!(block[(i, j)].to_bits(), (w * rows[i * l + c] * sc).to_bits(), "({i}, {j})");
            }
            assert_eq!(block[(i, active.len())].to_bits(), (w * r[i]).to_bits(), "residual {i}");
            expected_cost += 0.5 * (w * r[i]).powi(2);
        }
        assert_eq!(cost.to_bits(), expected_cost.to_bits());
    }

    /// The streamed reduction (row blocks folded into a triangular factor, groups merged) carries
    /// exactly the normal-equation information of the dense, weighted, scaled Jacobian — over
    /// several groups, blocks with point rows, weights and scales — and restricting a reduction to
    /// a subset of its columns equals reducing that subset afresh. (A unit test: the reduction is
    /// internal to the crate.)
    #[test]
    fn reduce_carries_the_dense_normal_equations_and_restrict_matches_a_fresh_reduction() {
        let (model, data, layout, mut rng) = two_plane_set_up(1999, 78, 3000, 700);
        let problem = Problem::new(&model, &data, &layout).unwrap();
        let est = Estimate::initial(&model, &data);
        let (m, l) = (problem.n_rows(), problem.n_cols());
        let mut r = vec![0.0; m];
        let mut rows = vec![0.0; m * l];
        problem.linearize(&est, &mut r, &mut rows);

        let active: Vec<usize> = (0..l).filter(|c| c % 3 != 1).collect();
        let scales: Vec<f64> = (0..active.len()).map(|_| rng.random_range(0.5..2.0)).collect();
        let sqrt_w: Vec<f64> = (0..m).map(|_| rng.random_range(0.2..1.0)).collect();
        let red = problem.reduce(&est, &active, Some(&scales), Some(&sqrt_w));
        let k = active.len();
        let a = DMatrix::from_fn(m, k, |i, j| sqrt_w[i] * rows[i * l + active[j]] * scales[j]);
        let b = DVector::from_fn(m, |i, _| sqrt_w[i] * r[i]);
        let close = |x: &DMatrix<f64>, y: &DMatrix<f64>, what: &str| {
            let err = (x - y).amax();
            assert!(err <= 1e-10 * y.amax(), "{what}: differs by {err:e} (size {:e})", y.amax());
        };
        close(&(red.r.transpose() * &red.r), &(a.transpose() * &a), "RᵀR vs JᵀJ");
        let col = |v: DVector<f64>| DMatrix::from_column_slice(v.len(), 1, v.as_slice());
        close(&col(red.r.transpose() * &red.qtr), &col(a.transpose() * &b), "Rᵀ(Qᵀr) vs Jᵀr");
        assert!(
            (red.cost - 0.5 * b.norm_squared()).abs() <= 1e-12 * red.cost,
            "cost {} vs {}",
            red.cost,
            0.5 * b.norm_squared()
        );

        let all: Vec<usize> = (0..l).collect();
        let subset: Vec<usize> = (0..l).filter(|c| c % 4 != 2).collect();
        let restricted = problem.reduce(&est, &all, None, None).restrict(&subset);
        let fresh = problem.reduce(&est, &subset, None, None);
        close(&(restricted.r.transpose() * &restricted.r), &(fresh.r.transpose() * &fresh.r), "restricted RᵀR");
        close(
            &col(restricted.r.transpose() * &restricted.qtr),
            &col(fresh.r.transpose() * &fresh.qtr),
            "restricted Rᵀ(Qᵀr)",
        );
        assert_eq!(restricted.cost, fresh.cost);
    }

    /// The residuals the reduction keeps are bit for bit those of [`Problem::residuals`] (the tip
    /// of the Jacobian's walk is the tip of the pose's walk, and the weights do not touch them),
    /// over several groups with point rows, and keeping them leaves the factor bit for bit as it
    /// was, weighted or not.
    #[test]
    fn the_reduction_keeps_the_residuals_of_a_residual_pass_and_the_same_factor() {
        let (model, data, layout, mut rng) = two_plane_set_up(7, 19, 3000, 700);
        let problem = Problem::new(&model, &data, &layout).unwrap();
        let est = Estimate::initial(&model, &data);
        let m = problem.n_rows();
        assert!(problem.n_obs() > REDUCE_BLOCK * REDUCE_GROUP, "more than one group");
        let active: Vec<usize> = (0..problem.n_cols()).filter(|c| c % 3 != 1).collect();
        let mut expected = vec![0.0; m];
        problem.residuals(&est, &mut expected);
        let sqrt_w: Vec<f64> = (0..m).map(|_| rng.random_range(0.2..1.0)).collect();
        for weights in [None, Some(sqrt_w.as_slice())] {
            let mut kept = vec![f64::NAN; m];
            let with = problem.reduce_with_residuals(&est, &active, weights, &mut kept);
            for (i, (a, b)) in kept.iter().zip(&expected).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "row {i}: {a} vs {b} (weighted: {})", weights.is_some());
            }
            assert_eq!(with, problem.reduce(&est, &active, None, weights));
        }
    }
}
