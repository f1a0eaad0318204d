//! The price of each fix for a lost scale that an observability report offers
//! (`observe::LengthFix`): the fix applied to the data, with touches drawn by the candidate
//! pool, then the predicted accuracy.

use super::pool::candidate_pool;
use super::predict::predicted_accuracy;
use super::spec::PlanOptions;
use crate::error::Result;
use crate::measure::DataSet;
use crate::model::Model;
use crate::observe::{LengthFix, ObservabilityReport};

/// Candidate draws per touch a fix needs: the pool rejects unreachable and near-singular draws.
const DRAWS_PER_TOUCH: usize = 3;

/// `data` with a fix applied: its planes added (with touches drawn by the plan's candidate
/// pool on them), its planes made known, its gauge added.
fn apply(model: &Model, data: &DataSet, fix: &LengthFix, options: &PlanOptions) -> Result<DataSet> {
    let mut planes = data.planes().to_vec();
    for p in planes.iter_mut().filter(|p| fix.make_known.contains(&p.name)) {
        p.estimated = false;
    }
    let n = planes.len();
    planes.extend(fix.planes.iter().cloned());
    let mut out = DataSet::new(data.n_joints(), planes);
    for g in data.gauges() {
        out.add_gauge(g.clone())?;
    }
    for i in 0..data.n_touches() {
        let (s, q) = data.touch(i);
        out.add_touch(s, q)?;
    }
    for i in 0..data.n_points() {
        let (q, t) = data.point(i);
        out.add_point(q, t)?;
    }
    if !fix.planes.is_empty() {
        let draws = PlanOptions { pool: fix.touches_per_plane * DRAWS_PER_TOUCH, ..options.clone() };
        let pool = candidate_pool(model, &fix.planes, &draws, &|| {})?;
        let mut placed = vec![0; fix.planes.len()];
        for c in pool {
            if placed[c.plane] < fix.touches_per_plane {
                placed[c.plane] += 1;
                out.add_touch(n + c.plane, &c.joints)?;
            }
        }
    }
    if let Some(g) = &fix.gauge {
        out.add_gauge(g.clone())?;
    }
    Ok(out)
}

/// Fills in the predicted accuracy of each fix of `report` (a report of `data` with the robot
/// columns `free`): the fix applied to the data, then [`predicted_accuracy`] with the noise
/// model and task region of `options`. A fix that cannot be predicted (its planes out of reach)
/// keeps `None`; an error of the prediction itself is returned.
pub fn predict_fixes(
    model: &Model,
    data: &DataSet,
    free: &[usize],
    report: &mut ObservabilityReport,
    options: &PlanOptions,
) -> Result<()> {
    for fix in &mut report.length_reference.fixes {
        let mut columns = free.to_vec();
        if let Some(p) = &fix.parameter {
            let k = model.param_index(p)?;
            columns.retain(|&c| c != k);
        }
        fix.predicted = match apply(model, data, fix, options) {
            Ok(fixed) => predicted_accuracy(model, &fixed, &columns, options).ok(),
            Err(_) => None,
        };
    }
    Ok(())
}
