//! Large-N calibration timing and peak memory, outside criterion (one process per size, so the
//! peak resident set belongs to one size).
//!
//! ```sh
//! cargo build --release -p planecal-core --example calib_scale
//! /usr/bin/time -v target/release/examples/calib_scale ur5_planes 1000000 3
//! #                                                    set-up      touches  repeats
//! ```
//!
//! Set-ups: `ur5_planes` (4 known planes, 42 joint-frame parameters), `ur5_points`,
//! `paper_puma560` (n ignored: 120). Prints the data-generation time, the peak resident set
//! (VmHWM) after the data exist and after the calibrations, every `calibrate` wall time, and the
//! outcome (see `benches/peers_rust.rs`). `RAYON_NUM_THREADS=1` gives a one-core figure.

#[path = "peers_common.rs"]
mod common;

use std::time::Instant;

use planecal_core::identify::{FitOptions, calibrate};

/// A line of /proc/self/status in MB (`VmHWM:` peak, `VmRSS:` current).
fn status_mb(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines().find(|l| l.starts_with(key)).and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn vm_hwm_mb() -> f64 {
    status_mb("VmHWM:")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("ur5_planes", String::as_str);
    let n: usize = args.get(2).map_or(1_000_000, |s| s.replace('_', "").parse().expect("touches: an integer"));
    let repeats: usize = args.get(3).map_or(3, |s| s.parse().expect("repeats: an integer"));
    let threads = rayon::current_num_threads();

    let t = Instant::now();
    let (nominal, actual, data) = common::setup(name, n);
    println!(
        "{name}: {} rows, {} joints/reading; data made in {:.2} s ({threads} threads); peak RSS after data {:.0} MB, resident {:.0} MB",
        data.n_rows(),
        data.n_joints(),
        t.elapsed().as_secs_f64(),
        vm_hwm_mb(),
        status_mb("VmRSS:")
    );
    // Reset the peak (Linux ≥ 4.0), so the peak below is the calibrations' own.
    let reset = std::fs::write("/proc/self/clear_refs", "5").is_ok();
    let options = FitOptions::default();
    let mut times = vec![];
    for _ in 0..repeats {
        let t = Instant::now();
        let cal = calibrate(&nominal, &data, &options).expect("calibrate");
        times.push(t.elapsed().as_secs_f64());
        std::hint::black_box(&cal);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "calibrate: median {:.3} ms, min {:.3} ms, max {:.3} ms over {repeats} runs; peak RSS {:.0} MB{}",
        times[times.len() / 2] * 1e3,
        times[0] * 1e3,
        times[times.len() - 1] * 1e3,
        vm_hwm_mb(),
        if reset { " (during the calibrations)" } else { " (the process's, peak reset unavailable)" }
    );
    common::describe(name, n, &nominal, &actual, &data);
}
