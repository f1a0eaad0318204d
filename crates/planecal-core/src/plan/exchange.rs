//! Selecting `n` of the pool's rows: a greedy start, then Fedorov's exchange — at each step the
//! best swap of a selected row against an unselected one, scored for every pair at once by
//! rank-one (Sherman–Morrison / Woodbury) updates of the current inverse — until no swap
//! improves the criterion; repeated from random starts, the best kept.

use nalgebra::DMatrix;
use rayon::prelude::*;

use super::spec::Criterion;
use crate::simulate::stream_rng;

/// First element of the random starts' streams `[START_STREAM, start]`.
const START_STREAM: u64 = 3;
/// Ridge added to the information (in the pool's unit-diagonal scaling, where one touch adds
/// about 1 to each diagonal entry): lets the greedy start begin from no touch and a random
/// start be rank-deficient, and is far below the weakest identifiable direction of a design of
/// a few dozen touches (its smallest eigenvalue is ≳ 1e-5 there).
const RIDGE: f64 = 1e-9;
/// A swap must lower the criterion by this fraction of its value: below it, the gain is
/// round-off of the updates and accepting it could cycle.
const MIN_GAIN: f64 = 1e-10;
/// A swap that leaves the information this close to singular (its determinant ratio) is skipped.
const MIN_DET_RATIO: f64 = 1e-12;
/// Exchange steps allowed per start, per selected row (every step strictly improves the
/// criterion, so this bounds only pathological slow convergence).
const MAX_STEPS_PER_ROW: usize = 100;

/// The pool's design in the unit-diagonal scaling: rows `A` (N × k) and, for the I-optimal
/// criterion, the task weight `W = mean_t J_tᵀJ_t` (k × k) in the same scaling.
pub(crate) struct Design {
    a: DMatrix<f64>,
    w: Option<DMatrix<f64>>,
}

/// A selection and its criterion value (lower is better).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Selected {
    pub(crate) rows: Vec<usize>,
    pub(crate) value: f64,
}

impl Design {
    /// The design of `a` (weighted rows) for `criterion`; `task` are the task Jacobians (used
    /// by the I-optimal criterion). Columns are scaled so that the mean touch adds 1 to each
    /// diagonal entry: both criteria rank designs the same in any column scaling.
    pub(crate) fn new(a: &DMatrix<f64>, criterion: Criterion, task: &[DMatrix<f64>]) -> Design {
        let (n, k) = (a.nrows(), a.ncols());
        let scale: Vec<f64> = (0..k)
            .map(|j| {
                let m = a.column(j).norm_squared() / n.max(1) as f64;
                if m > 0.0 { 1.0 / m.sqrt() } else { 1.0 }
            })
            .collect();
        let scaled = DMatrix::from_fn(n, k, |i, j| a[(i, j)] * scale[j]);
        let w = (criterion == Criterion::IOptimal).then(|| {
            let mut w = DMatrix::zeros(k, k);
            for j in task {
                w += j.transpose() * j;
            }
            w /= task.len().max(1) as f64;
            DMatrix::from_fn(k, k, |i, j| w[(i, j)] * scale[i] * scale[j])
        });
        Design { a: scaled, w }
    }

    /// Rows in the pool.
    pub(crate) fn len(&self) -> usize {
        self.a.nrows()
    }

    /// Information of `rows` plus the ridge.
    fn information(&self, rows: &[usize]) -> DMatrix<f64> {
        let k = self.a.ncols();
        let sel = self.a.select_rows(rows);
        sel.transpose() * sel + DMatrix::identity(k, k) * RIDGE
    }

    /// The criterion of `rows` (with the ridge), lower is better: `tr(W M⁻¹)` or `−log det M`;
    /// `None` when the information is not positive definite.
    pub(crate) fn value(&self, rows: &[usize]) -> Option<f64> {
        let m = self.information(rows);
        match &self.w {
            Some(w) => Some((w * super::predict::spd_inverse(&m)?).trace()),
            None => {
                let c = m.cholesky()?;
                Some(-2.0 * c.l().diagonal().iter().map(|x| x.ln()).sum::<f64>())
            }
        }
    }

    /// `P = A M⁻¹` and, for the I-criterion, `Q = P W`, with `M` the information of `rows`.
    fn products(&self, rows: &[usize]) -> Option<(DMatrix<f64>, Option<DMatrix<f64>>)> {
        let minv = super::predict::spd_inverse(&self.information(rows))?;
        let p = &self.a * minv;
        let q = self.w.as_ref().map(|w| &p * w);
        Some((p, q))
    }

    /// The greedy start: from no touch, add the row that lowers the criterion most, `n` times.
    pub(crate) fn greedy(&self, n: usize) -> Vec<usize> {
        let mut rows: Vec<usize> = Vec::with_capacity(n);
        let mut taken = vec![false; self.len()];
        while rows.len() < n.min(self.len()) {
            let Some((p, q)) = self.products(&rows) else { break };
            // Adding row i: Δ = −aᵢᵀBaᵢ / (1 + aᵢᵀM⁻¹aᵢ) (I) or −log(1 + aᵢᵀM⁻¹aᵢ) (D).
            let best = (0..self.len())
                .into_par_iter()
                .filter(|&i| !taken[i])
                .map(|i| {
                    let d = p.row(i).dot(&self.a.row(i));
                    let gain = match &q {
                        Some(q) => -q.row(i).dot(&p.row(i)) / (1.0 + d),
                        None => -(1.0 + d).ln(),
                    };
                    (gain, i)
                })
                .reduce_with(better);
            let Some((_, i)) = best else { break };
            taken[i] = true;
            rows.push(i);
        }
        rows
    }

    /// Fedorov's exchange from `start`: the best pair swap each step, until none improves.
    pub(crate) fn exchange(&self, start: Vec<usize>) -> Selected {
        let mut rows = start;
        let mut value = self.value(&rows).unwrap_or(f64::INFINITY);
        let mut in_design = vec![false; self.len()];
        rows.iter().for_each(|&i| in_design[i] = true);
        for _ in 0..MAX_STEPS_PER_ROW * rows.len().max(1) {
            let Some((_, add, out)) = self.best_swap(&rows, &in_design) else { break };
            let mut trial = rows.clone();
            trial[out] = add;
            // The updates only rank the swaps; the accepted one is re-evaluated from scratch so
            // that round-off never accumulates.
            match self.value(&trial) {
                Some(v) if v < value - MIN_GAIN * value.abs() => {
                    in_design[rows[out]] = false;
                    in_design[add] = true;
                    rows = trial;
                    value = v;
                }
                _ => break,
            }
        }
        Selected { rows, value }
    }

    /// The best swap (its predicted change of the criterion, the row to add, the position in
    /// `rows` to replace), if any lowers the criterion.
    fn best_swap(&self, rows: &[usize], in_design: &[bool]) -> Option<(f64, usize, usize)> {
        let (p, q) = self.products(rows)?;
        let a_sel = self.a.select_rows(rows);
        let p_sel = p.select_rows(rows);
        // Cross terms of every candidate with every selected row: aᵢᵀM⁻¹aⱼ and aᵢᵀBaⱼ.
        let d_cross = &p * a_sel.transpose();
        let b_cross = q.as_ref().map(|q| q * p_sel.transpose());
        let diag = |i: usize| -> (f64, f64) {
            let d = p.row(i).dot(&self.a.row(i));
            let b = q.as_ref().map_or(0.0, |q| q.row(i).dot(&p.row(i)));
            (d, b)
        };
        let selected: Vec<(f64, f64)> = rows.iter().map(|&j| diag(j)).collect();
        let best = (0..self.len())
            .into_par_iter()
            .filter(|&i| !in_design[i])
            .filter_map(|i| {
                let (dii, bii) = diag(i);
                let mut best: Option<(f64, usize)> = None;
                for (pos, &(djj, bjj)) in selected.iter().enumerate() {
                    let dij = d_cross[(i, pos)];
                    // det(M')/det(M) of adding i and removing j (Woodbury, 2 × 2).
                    let ratio = (1.0 + dii) * (1.0 - djj) + dij * dij;
                    if !(ratio > MIN_DET_RATIO) {
                        continue;
                    }
                    let gain = match &b_cross {
                        Some(bx) => {
                            // Δ tr(WM⁻¹) = −tr(S⁻¹G), S = diag(1, −1) + D, G the 2 × 2 of B.
                            let bij = bx[(i, pos)];
                            let (s11, s22, s12) = (1.0 + dii, djj - 1.0, dij);
                            let det = s11 * s22 - s12 * s12;
                            -(s22 * bii - 2.0 * s12 * bij + s11 * bjj) / det
                        }
                        None => -ratio.ln(),
                    };
                    if best.is_none_or(|b| gain < b.0) {
                        best = Some((gain, pos));
                    }
                }
                best.map(|(gain, pos)| (gain, i * rows.len() + pos))
            })
            .reduce_with(better)?;
        (best.0 < 0.0).then(|| (best.0, best.1 / rows.len(), best.1 % rows.len()))
    }

    /// The best of the exchange from the greedy start and from `restarts` random starts (each
    /// from its own random stream), calling `progress` after each; also the greedy start's value.
    pub(crate) fn select(&self, n: usize, restarts: usize, seed: u64, progress: &(dyn Fn() + Sync)) -> (Selected, f64) {
        let greedy = self.greedy(n);
        let greedy_value = self.value(&greedy).unwrap_or(f64::INFINITY);
        let mut best = self.exchange(greedy);
        progress();
        for r in 0..restarts {
            let mut rng = stream_rng(seed, &[START_STREAM, r as u64]);
            let start = rand::seq::index::sample(&mut rng, self.len(), n.min(self.len())).into_vec();
            let run = self.exchange(start);
            progress();
            if run.value < best.value {
                best = run;
            }
        }
        (best, greedy_value)
    }
}

/// The lower gain, ties to the lower index: an order that does not depend on how rayon splits
/// the work, so the selection is the same for any thread count.
fn better(x: (f64, usize), y: (f64, usize)) -> (f64, usize) {
    match x.0.total_cmp(&y.0) {
        std::cmp::Ordering::Less => x,
        std::cmp::Ordering::Greater => y,
        std::cmp::Ordering::Equal => {
            if x.1 <= y.1 {
                x
            } else {
                y
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    /// The Woodbury scores of the swaps are the exact changes of the criterion: the best swap
    /// found from them is the best of a brute-force search that re-evaluates every swap, with
    /// the same change, for both criteria.
    #[test]
    fn the_scored_best_swap_is_the_brute_force_best() {
        let mut rng = stream_rng(5, &[]);
        let (n_pool, k) = (25, 4);
        let a = DMatrix::from_fn(n_pool, k, |_, _| rng.random_range(-1.0..1.0));
        let task: Vec<DMatrix<f64>> =
            (0..5).map(|_| DMatrix::from_fn(3, k, |_, _| rng.random_range(-1.0..1.0))).collect();
        for criterion in [Criterion::IOptimal, Criterion::DOptimal] {
            let design = Design::new(&a, criterion, &task);
            let rows: Vec<usize> = vec![0, 3, 7, 9, 12, 20];
            let mut in_design = vec![false; n_pool];
            rows.iter().for_each(|&i| in_design[i] = true);
            let now = design.value(&rows).unwrap();
            let mut brute: Option<(f64, usize, usize)> = None;
            for add in (0..n_pool).filter(|&i| !in_design[i]) {
                for pos in 0..rows.len() {
                    let mut trial = rows.clone();
                    trial[pos] = add;
                    let change = design.value(&trial).unwrap() - now;
                    if brute.is_none_or(|b| change < b.0) {
                        brute = Some((change, add, pos));
                    }
                }
            }
            let (change, add, pos) = brute.unwrap();
            let (scored, s_add, s_pos) = design.best_swap(&rows, &in_design).expect("a random design can be improved");
            assert_eq!((s_add, s_pos), (add, pos), "{criterion:?}");
            assert!((scored - change).abs() <= 1e-8 * now.abs(), "{criterion:?}: scored {scored} vs {change}");
        }
    }
}
