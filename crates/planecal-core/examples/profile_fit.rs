//! A small, repeatable driver for profiling whole calibrations (issue 19): the UR5 with 4 known
//! planes and the paper fit (PUMA 560, set-up I, 120 touches), the same data as
//! `benches/peers_rust.rs` and `benches/fit.rs`.
//!
//! ```sh
//! cargo build --release -p planecal-core --example profile_fit
//! target/release/examples/profile_fit ur5_planes 120 2000      # set-up, touches, calibrations
//! target/release/examples/profile_fit paper_puma560 120 2000   # (n is ignored: 120)
//! # instruction counts, which repeat on a noisy machine (one calibration after a warm-up):
//! valgrind --tool=callgrind --callgrind-out-file=/tmp/cg.out target/release/examples/profile_fit ur5_planes 120 1
//! # every calibration inside a one-thread rayon pool: the analysis's halves one after the other
//! target/release/examples/profile_fit ur5_planes 120 2000 serial
//! ```
//!
//! The data are made before the timing starts; the driver prints the median and the range of
//! the calibrations' wall times, and the outcome, so a profile of a changed tree can be checked
//! to fit the same thing.

#[path = "../../../benches/peers_common.rs"]
mod common;

use std::time::Instant;

use planecal_core::identify::{FitOptions, calibrate};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("ur5_planes", String::as_str);
    let n: usize = args.get(2).map_or(120, |s| s.replace('_', "").parse().expect("touches: an integer"));
    let repeats: usize = args.get(3).map_or(1000, |s| s.parse().expect("calibrations: an integer"));
    let serial = match args.get(4).map(String::as_str) {
        None => false,
        Some("serial") => true,
        Some(other) => panic!("the fourth argument is `serial` or nothing, not `{other}`"),
    };
    let (nominal, _actual, data) = common::setup(name, n);
    let options = FitOptions::default();
    let mut times = Vec::with_capacity(repeats);
    let mut last = None;
    let mut run = || {
        for _ in 0..repeats.max(1) {
            let t = Instant::now();
            let cal = calibrate(&nominal, &data, &options).expect("calibrate");
            times.push(t.elapsed().as_secs_f64());
            last = Some(cal);
        }
    };
    if serial {
        rayon::ThreadPoolBuilder::new().num_threads(1).build().expect("a one-thread pool").install(run);
    } else {
        run();
    }
    times.sort_by(f64::total_cmp);
    let cal = last.expect("at least one calibration");
    let ms = |t: f64| t * 1e3;
    println!(
        "{name} n={n}: {} rows, {} estimated, {} iterations, {}; calibrate median {:.4} ms (min {:.4}, max {:.4}) over {}",
        data.n_rows(),
        cal.estimated.len(),
        cal.iterations,
        cal.termination,
        ms(times[times.len() / 2]),
        ms(times[0]),
        ms(times[times.len() - 1]),
        times.len()
    );
}
