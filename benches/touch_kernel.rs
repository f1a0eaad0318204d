//! One kernel of a touch, repeated: the instruction count per call under callgrind, and a plain
//! wall-clock figure, without criterion's harness (so the count is the kernel's, not the
//! harness's, and repeats exactly on a noisy machine).
//!
//! ```sh
//! cargo build --release -p planecal-core --example touch_kernel
//! target/release/examples/touch_kernel ur5 row 1000000          # arm, kernel, calls: prints ns per call
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null \
//!     target/release/examples/touch_kernel ur5 row 100000       # "Collected" instructions
//! ```
//!
//! Arms: `puma560`, `ur5`, `panda` (every parameter a column, as `benches/peers_rust.rs`).
//! Kernels: `row` (`projected_jacobian`, the identification row of a touch), `point`
//! (`point_jacobian`, 3 rows), `fk` (`tool_point`); `urdf` prints the arm's URDF (the chain
//! timed here; `ur5` and `panda` only) for the Pinocchio C++ anchor to run on the same arm:
//! `touch_kernel panda urdf 0 > panda.urdf && bash ../shared/bench/pinocchio-anchor/run.sh VENV
//! panda.urdf panda_link8`. The instructions of one call are the
//! difference of two runs divided by the difference of their call counts (the set-up cancels):
//! e.g. `(I(200000) − I(100000)) / 100000`.

#[path = "peers_common.rs"]
mod common;

use std::hint::black_box;
use std::time::Instant;

use planecal_core::kinematics::{Workspace, point_jacobian, projected_jacobian, tool_point};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let usage = "usage: touch_kernel {puma560|ur5|panda} {row|point|fk|urdf} CALLS";
    let (Some(arm), Some(kernel), Some(calls)) = (args.get(1), args.get(2), args.get(3).and_then(|s| s.parse().ok()))
    else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    if kernel == "urdf" {
        match arm.as_str() {
            "ur5" => print!("{}", common::UR5_URDF),
            "panda" => print!("{}", common::PANDA_URDF),
            _ => {
                eprintln!("touch_kernel: no URDF for {arm} (ur5 and panda have one)");
                std::process::exit(2);
            }
        }
        return;
    }
    let model = match arm.as_str() {
        "puma560" => common::puma(),
        "ur5" => common::ur5(),
        "panda" => common::panda(),
        _ => {
            eprintln!("{usage}");
            std::process::exit(2);
        }
    };
    let model = model.with_free_only(&["*"]).expect("every parameter can be free");
    let (values, qs) = (model.values(), common::configs(&model));
    let normal = nalgebra::Vector3::new(0.3, -0.5, 0.8).normalize();
    let mut ws = Workspace::new(&model);
    let mut sink = 0.0;
    let start = Instant::now();
    for i in 0..calls {
        let q = black_box(&qs[i & 1023]);
        sink += match kernel.as_str() {
            "row" => projected_jacobian(&model, values, &mut ws, q, &normal).x + black_box(ws.row(0))[0],
            "point" => point_jacobian(&model, values, &mut ws, q).x + black_box(ws.row(2))[0],
            "fk" => tool_point(&model, values, &mut ws, q).x,
            _ => {
                eprintln!("{usage}");
                std::process::exit(2);
            }
        };
    }
    let ns = start.elapsed().as_secs_f64() * 1e9 / calls as f64;
    println!("{arm} {kernel}: {ns:.1} ns per call ({calls} calls, checksum {sink:.6e})");
}
