//! The joint reading at a touch, from each joint's recent samples.
//!
//! Each model joint keeps its own series (publishers may send subsets of the joints, at their own
//! rates). When every joint is still at the touch — the usual case: the robot stops on contact —
//! the reading is the median of each joint over the settle window, the longest stretch around
//! the touch in which every joint's speed stays below the threshold. When a joint is still
//! moving, each joint is interpolated between its samples that bracket the touch, and the timing
//! error bound is what the joint moved between them (speed × sample gap).

use std::collections::VecDeque;

/// One joint's samples: (time in ns, value in rad or m), in time order.
pub type Series = VecDeque<(i64, f64)>;

/// How the reading was taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Median over a settle window of this length (s).
    Settled {
        /// Length of the settle window (s).
        window: f64,
        /// Samples of the joint with the fewest in it.
        samples: usize,
    },
    /// Interpolated between bracketing samples this far apart (s, the longest over the joints).
    Interpolated {
        /// Longest gap between the bracketing samples of a joint (s).
        gap: f64,
    },
}

/// The reading of every joint at one touch.
#[derive(Clone, Debug, PartialEq)]
pub struct Reading {
    /// Joint values (rad or m), the model's joint order, as recorded (before conventions).
    pub q: Vec<f64>,
    /// Per joint, how far the true value at the touch can be from `q` (rad or m): half the
    /// spread over the settle window, or what the joint moved between the bracketing samples.
    pub bound: Vec<f64>,
    /// How it was taken.
    pub method: Method,
}

/// The settings of [`read_at`].
#[derive(Clone, Copy, Debug)]
pub struct Settle {
    /// A joint is still when its speed is below this (rad/s or m/s).
    pub speed: f64,
    /// Time over which a speed is measured (ns): long against the sample gap, so sample noise
    /// does not read as motion.
    pub span: i64,
    /// How far (ns) from the touch the settle window may reach on either side.
    pub reach: i64,
    /// The settle window must begin within this time after the touch (ns): a contact signal
    /// fires as the robot decelerates, just before it stands.
    pub lag: i64,
    /// Fewest samples per joint in a settle window.
    pub min_samples: usize,
    /// Longest sample gap (ns) around the touch: a longer one means no reading near it.
    pub max_gap: i64,
}

/// Linear interpolation of a series at `t` (clamped to its ends), with the bracketing indices.
fn value_at(s: &Series, t: i64) -> Option<(f64, usize, usize)> {
    let k = s.partition_point(|&(ts, _)| ts <= t);
    if k == 0 {
        return s.front().map(|&(_, v)| (v, 0, 0));
    }
    let (t0, v0) = s[k - 1];
    if k == s.len() || t0 == t {
        return Some((v0, k - 1, k - 1));
    }
    let (t1, v1) = s[k];
    let w = (t - t0) as f64 / (t1 - t0) as f64;
    Some((v0 + w * (v1 - v0), k - 1, k))
}

/// Whether every joint is still at `t`.
fn still(series: &[Series], t: i64, settle: &Settle) -> bool {
    let h = settle.span / 2;
    series.iter().all(|s| {
        let (Some((a, ..)), Some((b, ..))) = (value_at(s, t - h), value_at(s, t + h)) else { return false };
        ((b - a) / (settle.span as f64 * 1e-9)).abs() < settle.speed
    })
}

/// Why there is no reading at a touch.
#[derive(Debug, PartialEq)]
pub enum NoReading {
    /// Joint `.0` has no sample within the gap tolerance on one side of the touch.
    NoSample(usize),
}

/// The reading at touch time `t` (ns) from each joint's series (all non-empty).
pub fn read_at(series: &[Series], t: i64, settle: &Settle) -> Result<Reading, NoReading> {
    // The time grid: the samples of the first joint near the touch.
    let grid: Vec<i64> =
        series[0].iter().map(|&(ts, _)| ts).filter(|&ts| ts >= t - settle.reach && ts <= t + settle.reach).collect();
    let at = grid.partition_point(|&g| g < t);
    let start = (at..grid.len()).take_while(|&k| grid[k] <= t + settle.lag).find(|&k| still(series, grid[k], settle));
    let start = match (at > 0 && still(series, grid[at - 1], settle), start) {
        (true, _) => Some(at - 1),
        (false, s) => s,
    };
    if let Some(k0) = start {
        let mut lo = k0;
        while lo > 0 && still(series, grid[lo - 1], settle) {
            lo -= 1;
        }
        let mut hi = k0;
        while hi + 1 < grid.len() && still(series, grid[hi + 1], settle) {
            hi += 1;
        }
        let (a, b) = (grid[lo], grid[hi]);
        let mut q = Vec::with_capacity(series.len());
        let mut bound = Vec::with_capacity(series.len());
        let mut fewest = usize::MAX;
        let mut window = Vec::new();
        for s in series {
            window.clear();
            window.extend(s.iter().filter(|&&(ts, _)| ts >= a && ts <= b).map(|&(_, v)| v));
            fewest = fewest.min(window.len());
            if window.len() < settle.min_samples {
                break;
            }
            window.sort_by(f64::total_cmp);
            let n = window.len();
            let median = if n % 2 == 1 { window[n / 2] } else { 0.5 * (window[n / 2 - 1] + window[n / 2]) };
            q.push(median);
            bound.push(0.5 * (window[n - 1] - window[0]));
        }
        if fewest >= settle.min_samples {
            return Ok(Reading {
                q,
                bound,
                method: Method::Settled { window: (b - a) as f64 * 1e-9, samples: fewest },
            });
        }
    }
    let mut q = Vec::with_capacity(series.len());
    let mut bound = Vec::with_capacity(series.len());
    let mut widest = 0i64;
    for (j, s) in series.iter().enumerate() {
        let k = s.partition_point(|&(ts, _)| ts <= t);
        let before = k.checked_sub(1).map(|i| s[i]);
        let exact = before.filter(|&(ts, _)| ts == t);
        let after = s.get(k).copied();
        let (Some((t0, v0)), Some((t1, v1))) = (before, exact.or(after)) else { return Err(NoReading::NoSample(j)) };
        if t - t0 > settle.max_gap || t1 - t > settle.max_gap {
            return Err(NoReading::NoSample(j));
        }
        let (v, _, _) = value_at(s, t).expect("non-empty");
        q.push(v);
        bound.push((v1 - v0).abs());
        widest = widest.max(t1 - t0);
    }
    Ok(Reading { q, bound, method: Method::Interpolated { gap: widest as f64 * 1e-9 } })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: i64 = 1_000_000;

    fn settle() -> Settle {
        Settle { speed: 0.01, span: 20 * MS, reach: 2000 * MS, lag: 100 * MS, min_samples: 5, max_gap: 50 * MS }
    }

    /// A joint moving at 0.1 units/s until 1 s, then standing still at 0.1 until 2 s, then back.
    fn stop_and_go() -> Series {
        (0..1500)
            .map(|k| {
                let t = k * 2 * MS;
                let s = t as f64 * 1e-9;
                (
                    t,
                    if s < 1.0 {
                        0.1 * s
                    } else if s < 2.0 {
                        0.1
                    } else {
                        0.1 - 0.1 * (s - 2.0)
                    },
                )
            })
            .collect()
    }

    #[test]
    fn a_stop_reads_as_the_median_of_the_settle_window() {
        let series = vec![stop_and_go(), stop_and_go()];
        for touch in [1000 * MS + 3 * MS, 1500 * MS] {
            let r = read_at(&series, touch, &settle()).unwrap();
            assert!(matches!(r.method, Method::Settled { .. }), "{r:?}");
            assert!((r.q[0] - 0.1).abs() < 1e-12 && r.bound[0] < 1e-12, "{r:?}");
        }
    }

    #[test]
    fn a_moving_touch_interpolates_with_its_bound() {
        let series = vec![stop_and_go()];
        let r = read_at(&series, 501 * MS, &settle()).unwrap();
        assert!(matches!(r.method, Method::Interpolated { .. }), "{r:?}");
        assert!((r.q[0] - 0.0501).abs() < 1e-12, "{r:?}");
        assert!((r.bound[0] - 0.1 * 0.002).abs() < 1e-12, "{r:?}");
        let gappy: Series = stop_and_go().into_iter().filter(|&(t, _)| !(400 * MS..600 * MS).contains(&t)).collect();
        assert_eq!(read_at(&[gappy], 501 * MS, &settle()), Err(NoReading::NoSample(0)));
    }
}
