//! Planning a calibration before touching anything: which touches to make on which planes, and
//! how accurate the result will be (docs/plan.md).
//!
//! [`candidate_pool`] draws reachable touches on every plane; [`plan`] selects the budget from
//! them by an exchange algorithm on the criterion of [`PlanOptions`] and predicts the accuracy
//! of the selection ([`predicted_accuracy`]) beside that of a random selection of the same size;
//! [`rank_layouts`] compares plate layouts by their plans. [`crate::simulate::execute`] runs a
//! planned program on a simulated actual robot.

mod exchange;
mod layouts;
mod length_fixes;
mod pool;
mod predict;
mod spec;

pub use crate::measure::Candidate;
pub use crate::observe::Accuracy;
pub use layouts::{LayoutCandidate, LayoutRank, load_layouts, planes_for_plan, rank_layouts};
pub use length_fixes::predict_fixes;
pub use pool::candidate_pool;
pub use predict::{InformationRows, information_rows, predicted_accuracy, task_configurations};
pub use spec::{Criterion, DEFAULT_TASK_SAMPLES, PlanOptions, TaskRegion};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::measure::{DataSet, Estimate, Layout, PlaneEntry, Problem};
use crate::model::Model;
use crate::observe::{ObservabilityReport, ObserveOptions, analyze};
use crate::simulate::stream_rng;

/// First element of the random comparison's stream.
const RANDOM_STREAM: u64 = 4;

/// How the exchange went: the criterion (lower is better: `tr(W M⁻¹)` for I-optimal, in m², or
/// `−log det M`) of the greedy start and of the returned selection.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Search {
    /// Criterion of the greedy start.
    pub greedy: f64,
    /// Criterion of the selection returned (never above `greedy`).
    pub best: f64,
    /// Exchange runs (the greedy start and the random restarts).
    pub starts: usize,
}

/// A planned calibration: the touches to make and what they will give.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// The selected touches in program order: plane by plane, in draw order within a plane.
    pub touches: Vec<Candidate>,
    /// Names of the identifiable unknowns of the whole pool, which the selection keeps.
    pub identifiable: Vec<String>,
    /// Numerical rank of the planned data (SI columns).
    pub rank: usize,
    /// Condition number of the planned data's identifiable set (SI columns).
    pub condition: f64,
    /// Predicted accuracy of the planned touches.
    pub predicted: Accuracy,
    /// Predicted accuracy of a random selection of the same budget from the same pool (infinite
    /// when it leaves an identifiable direction undetermined).
    pub random: Accuracy,
    /// Condition number of the random selection's identifiable set (SI columns).
    pub random_condition: f64,
    /// Observability of the planned data (says when scale or a direction is lost).
    pub observability: ObservabilityReport,
    /// Reachable candidates in the pool.
    pub pool_size: usize,
    /// Candidates rejected by the IK (unreachable, beyond a limit or near-singular).
    pub rejected: usize,
    /// How the exchange went.
    pub search: Search,
}

impl Plan {
    /// The planned touches as a data set over `planes` (joint targets as readings).
    pub fn data_set(&self, planes: &[PlaneEntry], n_joints: usize) -> Result<DataSet> {
        data_of(&self.touches, planes, n_joints)
    }
}

/// The data set of `touches` over `planes`.
fn data_of(touches: &[Candidate], planes: &[PlaneEntry], n_joints: usize) -> Result<DataSet> {
    let mut data = DataSet::new(n_joints, planes.to_vec());
    for t in touches {
        data.add_touch(t.plane, &t.joints)?;
    }
    Ok(data)
}

/// Calls to `progress` that [`plan`] makes: one per candidate drawn, one per exchange start.
pub fn progress_steps(planes: usize, options: &PlanOptions) -> usize {
    planes * options.pool + 1 + options.restarts
}

/// Plans the calibration of the model's free parameters on `planes`: draws the candidate pool,
/// finds its identifiable set, selects `options.budget` touches by the exchange algorithm on
/// `options.criterion`, and predicts their accuracy beside a random selection of the same size.
/// `progress` is called [`progress_steps`] times. Deterministic for `options.seed`, whatever the
/// thread count.
///
/// # Example
///
/// ```
/// use planecal_core::plan::{PlanOptions, TaskRegion, plan};
/// use planecal_core::{Plane, PlaneEntry, PumaOptions, puma560};
/// # fn main() -> planecal_core::Result<()> {
/// let robot = puma560(PumaOptions::default())?;
/// // The study's set-up I: three known planes, tilted by up to 10°.
/// let planes: Vec<PlaneEntry> = [(0.0, 0.0, 0.0), (0.3, 10.0, 0.0), (0.5, -10.0, 5.0)]
///     .iter()
///     .enumerate()
///     .map(|(i, &(h, ax, ay)): (usize, &(f64, f64, f64))| {
///         let plane = Plane::from_height_and_tilts(h, ax.to_radians(), ay.to_radians());
///         PlaneEntry { name: format!("P{i}"), plane, estimated: false }
///     })
///     .collect();
/// // A small pool, for the example's speed; the defaults draw 1000 candidates per plane.
/// let task = TaskRegion::Workspace { samples: 20 };
/// let options = PlanOptions { budget: 30, pool: 30, restarts: 0, task, ..Default::default() };
/// let p = plan(&robot, &planes, &options, &|| {})?;
/// assert_eq!(p.touches.len(), 30);
/// assert_eq!(p.identifiable.len(), 23); // link0.theta and link1.theta turn about one axis
/// assert!(p.predicted.mean < p.random.mean); // planned beats random from the same pool
/// # Ok(())
/// # }
/// ```
pub fn plan(model: &Model, planes: &[PlaneEntry], options: &PlanOptions, progress: &(dyn Fn() + Sync)) -> Result<Plan> {
    let pool = candidate_pool(model, planes, options, progress)?;
    let drawn = planes.len() * options.pool;
    let all = data_of(&pool, planes, model.n_joints())?;
    let layout = Layout::new(&all, model.free_indices());
    let observe = ObserveOptions::default();
    let report = analyze(&Problem::new(model, &all, &layout)?, &Estimate::initial(model, &all), &observe)?;
    let identifiable = report.identifiable.clone();
    if options.budget < identifiable.len() {
        return Err(Error::Data(format!(
            "invalid plan option `budget` = {}: the pool identifies {} unknowns ({}), so at least that many touches are needed",
            options.budget,
            identifiable.len(),
            report.identifiable_names().join(" ")
        )));
    }
    if options.budget > pool.len() {
        return Err(Error::Data(format!(
            "invalid plan option `budget` = {}: only {} of the {drawn} candidates drawn could be reached; raise `pool`",
            options.budget,
            pool.len()
        )));
    }
    let rows = predict::touch_rows(model, &all, &layout, &identifiable, options)?;
    let task = predict::task_jacobians(model, &predict::task_configurations(model, options)?, &layout, &identifiable)?;
    let design = exchange::Design::new(&rows.a, options.criterion, &task);
    let (best, greedy) = design.select(options.budget, options.restarts, options.seed, progress);
    let mut chosen = best.rows.clone();
    chosen.sort_unstable();
    let touches: Vec<Candidate> = chosen.iter().map(|&i| pool[i].clone()).collect();

    let mut rng = stream_rng(options.seed, &[RANDOM_STREAM]);
    let mut random = rand::seq::index::sample(&mut rng, pool.len(), options.budget).into_vec();
    random.sort_unstable();
    let judge = |sel: &[usize]| -> Result<(Accuracy, ObservabilityReport)> {
        let data = data_of(&sel.iter().map(|&i| pool[i].clone()).collect::<Vec<_>>(), planes, model.n_joints())?;
        let report = analyze(&Problem::new(model, &data, &layout)?, &Estimate::initial(model, &data), &observe)?;
        let sub = predict::Rows { a: rows.a.select_rows(sel) };
        Ok((predict::accuracy_of_rows(&sub, &task), report))
    };
    let (predicted, mut observability) = judge(&chosen)?;
    if observability.length_reference.scale_lost {
        // The planned data lose the scale: price the fixes the report offers.
        let data = data_of(&touches, planes, model.n_joints())?;
        predict_fixes(model, &data, &layout.robot, &mut observability, options)?;
    }
    let (random_accuracy, random_report) = judge(&random)?;
    Ok(Plan {
        touches,
        identifiable: identifiable.iter().map(|&c| report.columns[c].clone()).collect(),
        rank: observability.rank,
        condition: observability.condition_number,
        predicted,
        random: random_accuracy,
        random_condition: random_report.condition_number,
        observability,
        pool_size: pool.len(),
        rejected: drawn - pool.len(),
        search: Search { greedy, best: best.value, starts: 1 + options.restarts },
    })
}
