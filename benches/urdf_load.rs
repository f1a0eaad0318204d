//! URDF load time: of each URDF in tests/data (the target is ≤ 5 ms each), and against the
//! number of joints (the loader must be linear), outside criterion (one load per size is seconds
//! when the loader is quadratic, which criterion would repeat for minutes).
//!
//! ```sh
//! cargo build --release -p planecal-core --example urdf_load
//! target/release/examples/urdf_load                    # the files, then 1000 2000 4000 joints
//! target/release/examples/urdf_load 500 1000 2000      # the files, then these joint counts
//! ```
//!
//! Each file is loaded [`FILE_LOADS`] times; the best and the median time are printed.
//!
//! Each size is a serial chain of revolute joints `j1 … jN` from `l0` to `lN`, every joint with an
//! origin, an axis and limits, every link with an inertial block (as in real URDFs). Prints the
//! size of the text, the time of `urdf_from_str` (the whole chain), of `export_urdf`, and the time
//! per joint: a linear loader keeps the per-joint time flat.

use std::fmt::Write as _;
use std::time::Instant;

use planecal_core::io::{export_urdf, load_urdf, urdf_from_str};

/// Loads of each file: the best of them is the cost without the machine's noise.
const FILE_LOADS: usize = 50;

/// The URDFs of tests/data with the chain each is loaded for.
const FILES: [(&str, &str, &str); 3] = [
    ("tests/data/mate/mate.urdf", "Base", "end_effector"),
    ("tests/data/urdf/ur5_robot.urdf", "base_link", "tool0"),
    ("tests/data/urdf/panda.urdf", "panda_link0", "panda_link8"),
];

/// Prints the best and the median load time of each file of [`FILES`].
fn time_files() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    println!("{:<34} {:>10} {:>10}", "file", "best ms", "median ms");
    for (file, base, tip) in FILES {
        let path = root.join(file);
        let mut times: Vec<f64> = (0..FILE_LOADS)
            .map(|_| {
                let t0 = Instant::now();
                load_urdf(&path, base, tip, [0.0, 0.0, 0.05]).expect("the file loads");
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!("{file:<34} {:>10.3} {:>10.3}", times[0], times[FILE_LOADS / 2]);
    }
}

fn chain_urdf(n: usize) -> String {
    let mut s = String::from("<?xml version=\"1.0\"?>\n<robot name=\"chain\">\n");
    for i in 0..=n {
        let _ = writeln!(
            s,
            "  <link name=\"l{i}\">\n    <inertial>\n      <mass value=\"1.0\"/>\n      <inertia ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/>\n    </inertial>\n  </link>"
        );
    }
    for i in 1..=n {
        let axis = ["1 0 0", "0 1 0", "0 0 1"][i % 3];
        let _ = writeln!(
            s,
            "  <joint name=\"j{i}\" type=\"revolute\">\n    <parent link=\"l{}\"/>\n    <child link=\"l{i}\"/>\n    <origin xyz=\"0.01 0.002 0.001\" rpy=\"0.001 0 0.002\"/>\n    <axis xyz=\"{axis}\"/>\n    <limit lower=\"-3\" upper=\"3\" effort=\"10\" velocity=\"1\"/>\n  </joint>",
            i - 1
        );
    }
    s.push_str("</robot>\n");
    s
}

fn main() {
    let sizes: Vec<usize> = std::env::args().skip(1).map(|a| a.parse().expect("joint counts")).collect();
    let sizes = if sizes.is_empty() { vec![1000, 2000, 4000] } else { sizes };
    time_files();
    println!("{:>8} {:>10} {:>10} {:>12} {:>10}", "joints", "text MB", "load s", "load µs/joint", "export s");
    for n in sizes {
        let text = chain_urdf(n);
        let tip = format!("l{n}");
        let t0 = Instant::now();
        let model = urdf_from_str(&text, "chain.urdf", "l0", &tip, [0.0, 0.0, 0.05]).expect("the chain loads");
        let load = t0.elapsed().as_secs_f64();
        assert_eq!(model.n_joints(), n);
        let t1 = Instant::now();
        let out = export_urdf(&model, &text, "chain.urdf", "l0", &tip).expect("the chain exports");
        let export = t1.elapsed().as_secs_f64();
        assert!(out.len() > text.len());
        println!(
            "{n:>8} {:>10.2} {load:>10.3} {:>12.1} {export:>10.3}",
            text.len() as f64 / 1e6,
            load / n as f64 * 1e6
        );
    }
}
