//! The candidate pool: reachable touches drawn on every plane exactly as the study draws its
//! touches (one patch per plane, tool tilts within the policy), solved by IK on the nominal
//! model, rejecting targets outside the joint limits or within the singularity margin.

use rayon::prelude::*;

use super::spec::PlanOptions;
use crate::error::{Error, Result};
use crate::ik::IkOptions;
use crate::measure::{Candidate, PlaneEntry};
use crate::model::Model;
use crate::simulate::{Patch, Sampling, patch_centre, stream_rng};

/// First element of the pool's random streams `[POOL_STREAM, plane, candidate]`: one stream per
/// candidate, so the pool is the same whatever the thread count and candidates can be solved
/// in parallel.
const POOL_STREAM: u64 = 1;

/// IK iterations per start of a candidate: the study's placement uses 60 from the previous
/// touch; a candidate starts from the zero pose and random starts, which need longer.
const IK_ITERATIONS: usize = 100;
/// Random IK starts per candidate after the zero pose: a target the arm reaches only in another
/// configuration branch is found from one of them.
const IK_RESTARTS: usize = 8;

/// Distance kept from every joint limit (rad for revolute, m for prismatic joints): the actual
/// robot reaches a planned contact with joints that differ from the planned ones by the effect
/// of its geometry errors (≈ 0.1° and 1 mm in the study), so a candidate at a limit would be
/// unreachable on it.
const LIMIT_MARGIN: [f64; 2] = [2.0 * std::f64::consts::PI / 180.0, 2e-3];

/// Whether `q` keeps [`LIMIT_MARGIN`] from every limit of `model`.
fn clear_of_limits(model: &Model, q: &[f64]) -> bool {
    q.iter().zip(model.joints()).all(|(&v, j)| {
        let m = if j.kind == crate::model::JointType::Prismatic { LIMIT_MARGIN[1] } else { LIMIT_MARGIN[0] };
        v >= j.limits.0 + m && v <= j.limits.1 - m
    })
}

/// Draws `options.pool` candidates on every plane and keeps the reachable ones, in plane order
/// then draw order. `progress` is called once per draw (`planes × pool` times). Fails, naming
/// the plane and why, when no draw on some plane could be reached.
pub fn candidate_pool(
    model: &Model,
    planes: &[PlaneEntry],
    options: &PlanOptions,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<Candidate>> {
    options.validate()?;
    if planes.is_empty() {
        return Err(Error::Data("a plan needs at least one plane".into()));
    }
    let mut patches = Vec::with_capacity(planes.len());
    for entry in planes {
        let centre = patch_centre(model, &entry.plane)?;
        let ik = IkOptions {
            max_iterations: IK_ITERATIONS,
            restarts: IK_RESTARTS,
            min_singular_value: options.min_singular_value,
            ..IkOptions::default()
        };
        patches.push((centre, Patch::new(model, &entry.plane, centre, &options.sampling, ik)?));
    }
    let jobs: Vec<(usize, usize)> = (0..planes.len()).flat_map(|s| (0..options.pool).map(move |k| (s, k))).collect();
    let zero = vec![0.0; model.n_joints()];
    // Targets on the plane itself: the roughness belongs to the noise model.
    let sampling = Sampling { roughness: 0.0, ..options.sampling.clone() };
    let drawn: Vec<Option<Candidate>> = jobs
        .par_iter()
        .map(|&(s, k)| {
            let mut rng = stream_rng(options.seed, &[POOL_STREAM, s as u64, k as u64]);
            let patch = &patches[s].1;
            let draw = patch.draw(model, &sampling, &zero, &mut rng);
            progress();
            let approach = draw.target.axis.unwrap_or(patch.into_plane);
            draw.joints.filter(|q| clear_of_limits(model, q)).map(|joints| Candidate { plane: s, joints, approach })
        })
        .collect();
    let pool: Vec<Candidate> = drawn.into_iter().flatten().collect();
    let mut counts = vec![0usize; planes.len()];
    pool.iter().for_each(|c| counts[c.plane] += 1);
    if let Some(s) = counts.iter().position(|&n| n == 0) {
        let (centre, entry) = (patches[s].0, &planes[s]);
        return Err(Error::Plane {
            name: entry.name.clone(),
            reason: format!(
                "unreachable: none of the {} candidate touches drawn on its {:.0} mm × {:.0} mm patch centred at ({:.1}, {:.1}, {:.1}) mm could be reached by the nominal robot within its joint limits (less a margin of 2° or 2 mm), with the tool tilted at most {:.1}° from the normal, and away from singular poses (margin {})",
                options.pool,
                options.sampling.patch[0] * 1e3,
                options.sampling.patch[1] * 1e3,
                centre.x * 1e3,
                centre.y * 1e3,
                centre.z * 1e3,
                options.sampling.max_tilt.to_degrees(),
                options.min_singular_value
            ),
        });
    }
    Ok(pool)
}
