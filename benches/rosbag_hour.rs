//! Writes the benchmark recording of `planecal bag extract`: one hour of 500 Hz joint states
//! of the 6-joint PUMA 560 (1.8 M messages, MCAP with zstd chunks, as `ros2 bag record` writes
//! them) and a touch program of one touch every 10 s (a `std_msgs/msg/String` naming the
//! plane), plus the planes file. docs/benchmarks.md gives the command that times the extraction:
//!
//! ```text
//! cargo run --release -p planecal-core --example rosbag_hour -- /tmp/hour
//! /usr/bin/time -v target/release/planecal bag extract /tmp/hour/hour.mcap --builtin puma560 \
//!     --planes /tmp/hour/planes.toml --touch topic:/planecal/touch --out /tmp/hour/touches.csv
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;

use mcap::records::MessageHeader;
use mcap::{Compression, WriteOptions};
use planecal_core::{PumaOptions, puma560};

/// Joint-state rate (Hz) and length of the recording (s).
const RATE: u64 = 500;
const SECONDS: u64 = 3600;
/// One touch cycle (s): move, approach, stop on contact, dwell, retract.
const CYCLE: f64 = 10.0;
const START_NS: u64 = 1_700_000_000_000_000_000;

/// CDR (little endian) writer for the two message types.
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Self {
        Cdr(vec![0, 1, 0, 0])
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend(v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.align(8);
        self.0.extend(v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend(s.as_bytes());
        self.0.push(0);
    }
}

/// The program's joints at `t` (s): a slow sweep between touch poses, still for 2 s per cycle.
fn joints(t: f64, n: usize) -> Vec<f64> {
    let k = (t / CYCLE).floor();
    let phase = t - k * CYCLE;
    let target = |k: f64, j: usize| 0.3 * ((k + 1.0) * (j as f64 + 1.0) * 0.7).sin();
    (0..n)
        .map(|j| {
            let here = target(k, j);
            if phase < 6.0 {
                let from = target(k - 1.0, j);
                from + (here - from) * phase / 6.0
            } else if phase < 8.0 {
                here
            } else {
                here + 0.01 * (phase - 8.0)
            }
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = PathBuf::from(std::env::args().nth(1).unwrap_or_else(|| "rosbag-hour".into()));
    std::fs::create_dir_all(&dir)?;
    let model = puma560(PumaOptions::default())?;
    let names: Vec<String> = model.joints().iter().map(|j| j.name.clone()).collect();
    std::fs::write(
        dir.join("planes.toml"),
        "units = { length = \"mm\" }\n[[plane]]\nname = \"table\"\nnormal = [0, 0, 1]\noffset = 0\n",
    )?;
    let mut w = WriteOptions::new()
        .compression(Some(Compression::Zstd))
        .profile("ros2")
        .create(BufWriter::new(File::create(dir.join("hour.mcap"))?))?;
    let js_schema = w.add_schema("sensor_msgs/msg/JointState", "ros2msg", b"")?;
    let ev_schema = w.add_schema("std_msgs/msg/String", "ros2msg", b"")?;
    let js = w.add_channel(js_schema, "/joint_states", "cdr", &BTreeMap::new())?;
    let ev = w.add_channel(ev_schema, "/planecal/touch", "cdr", &BTreeMap::new())?;
    let n = names.len();
    let mut seq = 0u32;
    for k in 0..RATE * SECONDS {
        let ns = START_NS + k * 1_000_000_000 / RATE;
        let t = (k as f64) / RATE as f64;
        let mut m = Cdr::new();
        m.u32((ns / 1_000_000_000) as u32);
        m.u32((ns % 1_000_000_000) as u32);
        m.string("");
        m.u32(n as u32);
        for name in &names {
            m.string(name);
        }
        m.u32(n as u32);
        for q in joints(t, n) {
            m.f64(q);
        }
        m.u32(0);
        m.u32(0);
        let header = MessageHeader { channel_id: js, sequence: seq, log_time: ns + 300_000, publish_time: ns };
        w.write_to_known_channel(&header, &m.0)?;
        seq += 1;
        // The contact signal fires just after the stop of each cycle.
        if k % (RATE * CYCLE as u64) == RATE * 6 + 2 {
            let mut e = Cdr::new();
            e.string("table");
            let header = MessageHeader { channel_id: ev, sequence: seq, log_time: ns + 200_000, publish_time: ns };
            w.write_to_known_channel(&header, &e.0)?;
            seq += 1;
        }
    }
    w.finish()?;
    println!("wrote {} ({} messages)", dir.join("hour.mcap").display(), seq);
    Ok(())
}
