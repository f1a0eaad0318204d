//! Many readings at once: tool poses, point Jacobians and projected rows of a batch of joint
//! vectors, in parallel (one [`Workspace`] per thread), for the fronts that hand over arrays.
//!
//! The joint vectors are stored row-major, `rows × n_joints` (a model without joints has empty
//! rows, hence the explicit row count). Every reading is checked first, so an error names the
//! first bad row and no thread panics.

use std::mem::MaybeUninit;

use nalgebra::Vector3;
use rayon::prelude::*;

use super::forward::{check_params, walk};
use super::{Pose, Workspace, point_jacobian, projected_jacobian};
use crate::error::{Error, Result};
use crate::model::Model;

/// Readings per rayon task: below this a task's sweeps cost less than handing it to a thread.
const JACOBIAN_ROWS_PER_TASK: usize = 256;
/// Readings per rayon task of plain FK, cheaper per reading than a Jacobian.
const POSE_ROWS_PER_TASK: usize = 1024;

/// Tool poses of `rows` joint vectors (checked).
pub fn tool_poses(model: &Model, params: &[f64], joints: &[f64], rows: usize) -> Result<Vec<Pose>> {
    check(model, params, joints, rows)?;
    let nj = model.n_joints();
    Ok((0..rows)
        .into_par_iter()
        .with_min_len(POSE_ROWS_PER_TASK)
        .map(|i| walk(model, params, &joints[i * nj..(i + 1) * nj], |_, _| {}))
        .collect())
}

/// Point Jacobians of `rows` joint vectors for the parameters `columns` (indices into the
/// model's parameters, e.g. all or the free ones): `rows × 3 × columns.len()`, row-major (per
/// reading, the x, y, z rows of `∂r/∂p` restricted to `columns`). Checked.
pub fn point_jacobians(
    model: &Model,
    params: &[f64],
    joints: &[f64],
    rows: usize,
    columns: &[usize],
) -> Result<Vec<f64>> {
    check(model, params, joints, rows)?;
    check_columns(model, columns)?;
    let (nj, nc) = (model.n_joints(), columns.len());
    let every = every_parameter(columns, model.n_params());
    Ok(par_rows(model, rows, 3 * nc, |ws, i, o| {
        point_jacobian(model, params, ws, &joints[i * nj..(i + 1) * nj]);
        for (a, o) in o.chunks_exact_mut(nc).enumerate() {
            select(ws.row(a), columns, every, o);
        }
    }))
}

/// Projected rows `dᵀ ∂r/∂p` of `rows` joint vectors for the parameters `columns`:
/// `rows × columns.len()`, row-major. `directions` holds one direction for every reading or
/// one per reading (for touches, the plane normals). Checked.
pub fn projected_jacobians(
    model: &Model,
    params: &[f64],
    joints: &[f64],
    rows: usize,
    directions: &[Vector3<f64>],
    columns: &[usize],
) -> Result<Vec<f64>> {
    check(model, params, joints, rows)?;
    check_columns(model, columns)?;
    if directions.len() != 1 && directions.len() != rows {
        return Err(Error::Data(format!(
            "direction has {} rows; give one or one per joint vector ({rows} rows)",
            directions.len()
        )));
    }
    if let Some(i) = directions.iter().position(|d| !d.iter().all(|x| x.is_finite())) {
        return Err(Error::Data(format!("direction row {i} is not finite")));
    }
    let (nj, nc) = (model.n_joints(), columns.len());
    let every = every_parameter(columns, model.n_params());
    Ok(par_rows(model, rows, nc, |ws, i, o| {
        let direction = &directions[if directions.len() == 1 { 0 } else { i }];
        projected_jacobian(model, params, ws, &joints[i * nj..(i + 1) * nj], direction);
        select(ws.row(0), columns, every, o);
    }))
}

/// `rows × width` values, row `i` written by `fill(ws, i, row)` — which must write every value
/// of the row — in parallel with one [`Workspace`] per task. The rows go straight into
/// uninitialised memory: zeroing a large result first is a pass over it as long as a good part
/// of computing it (docs/benchmarks.md).
fn par_rows(
    model: &Model,
    rows: usize,
    width: usize,
    fill: impl Fn(&mut Workspace, usize, &mut [MaybeUninit<f64>]) + Sync,
) -> Vec<f64> {
    let len = rows * width;
    let mut out: Vec<f64> = Vec::with_capacity(len);
    if width > 0 {
        out.spare_capacity_mut()[..len]
            .par_chunks_mut(width)
            .enumerate()
            .with_min_len(JACOBIAN_ROWS_PER_TASK)
            .for_each_init(|| Workspace::new(model), |ws, (i, row)| fill(ws, i, row));
    }
    // SAFETY: the capacity is `len`, and every one of the `rows` chunks of `width` values was
    // written by `fill` (a panic in it propagates before this line, leaving the vector empty).
    unsafe { out.set_len(len) };
    out
}

/// Whether `columns` are all `n` parameters in order (the default of the fronts).
fn every_parameter(columns: &[usize], n: usize) -> bool {
    columns.len() == n && columns.iter().enumerate().all(|(i, &p)| p == i)
}

/// `row[columns]` into `out` (as long as `columns`, every value written): a straight copy when
/// the columns are `every` parameter, else a gather.
#[inline]
fn select(row: &[f64], columns: &[usize], every: bool, out: &mut [MaybeUninit<f64>]) {
    if every {
        for (o, &x) in out.iter_mut().zip(row) {
            o.write(x);
        }
    } else {
        for (o, &p) in out.iter_mut().zip(columns) {
            o.write(row[p]);
        }
    }
}

/// Rejects a parameter vector of the wrong length, a joint array that is not `rows` rows of
/// the model's joints, and any row [`Model::check_joints`] refuses.
fn check(model: &Model, params: &[f64], joints: &[f64], rows: usize) -> Result<()> {
    check_params(model, params)?;
    let nj = model.n_joints();
    if joints.len() != rows * nj {
        return Err(Error::Data(format!("{} joint values do not form {rows} rows of {nj} joints", joints.len())));
    }
    for i in 0..rows {
        model.check_joints(i, &joints[i * nj..(i + 1) * nj])?;
    }
    Ok(())
}

/// Rejects a column index beyond the model's parameters.
fn check_columns(model: &Model, columns: &[usize]) -> Result<()> {
    match columns.iter().find(|&&p| p >= model.n_params()) {
        Some(p) => {
            Err(Error::Data(format!("parameter column {p} is beyond the model's {} parameters", model.n_params())))
        }
        None => Ok(()),
    }
}
