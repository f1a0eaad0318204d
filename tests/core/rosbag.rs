//! Touches from ROS 2 recordings: bags written by independent writers (the Python `mcap` and
//! `rosbags` packages, tests/data/rosbag/make_bags.py) of a simulated touch program, read back
//! within each touch's stated bound; calibrating from the bag equals calibrating from the
//! extracted touch log bit for bit; every bad input is a clear error, never a panic.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use planecal_core::io::rosbag::{self, BagOptions, Extraction, Method, PlaneSource, TouchSource};
use planecal_core::io::{load_data, load_planes_file};
use planecal_core::{Error, FitOptions, Model, calibrate, scara_rrp};

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(name)
}

fn bag(name: &str) -> PathBuf {
    data("rosbag").join(name)
}

fn planes() -> PathBuf {
    data("cli/planes.toml")
}

/// One event of a bag: time (ns), plane, joints at the event, joints at the stop.
type TruthRow = (i64, String, Vec<f64>, Vec<f64>);

/// Per bag, its events.
fn truth() -> HashMap<String, Vec<TruthRow>> {
    let text = std::fs::read_to_string(bag("truth.csv")).unwrap();
    let mut out: HashMap<String, Vec<_>> = HashMap::new();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let num = |r: std::ops::Range<usize>| f[r].iter().map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
        out.entry(f[0].to_string()).or_default().push((f[1].parse().unwrap(), f[2].to_string(), num(3..6), num(6..9)));
    }
    out
}

fn options(joint_states: &str, touch: &str, plane: Option<&str>) -> BagOptions {
    let mut o = BagOptions::new(joint_states, TouchSource::parse(touch).unwrap());
    if let Some(p) = plane {
        o.plane = PlaneSource::parse(p).unwrap();
    }
    o
}

fn extract(name: &str, o: &BagOptions) -> planecal_core::Result<Extraction> {
    let model = scara_rrp().unwrap();
    rosbag::extract(&bag(name), &model, &load_planes_file(&planes()).unwrap(), o)
}

/// Every kept touch lies within its stated bound of the truth (at the stop for a settle-window
/// reading, at the event for an interpolated one), on the right plane.
fn check_against_truth(name: &str, x: &Extraction, truth_of: &str) {
    let truth = truth();
    let truth = &truth[truth_of];
    let planes = load_planes_file(&planes()).unwrap();
    assert_eq!(x.events, truth.len(), "{name}: {}", x.summary());
    for t in &x.touches {
        let (time, plane, at_event, at_stop) = &truth[t.event - 1];
        assert!((t.time - time).abs() < 1_000_000, "{name}: event {} at {} vs {time}", t.event, t.time);
        assert_eq!(&planes.planes[t.plane].name, plane, "{name}: event {}", t.event);
        let want = if matches!(t.reading.method, Method::Settled { .. }) { at_stop } else { at_event };
        for (j, w) in want.iter().enumerate() {
            let err = (t.reading.q[j] - w).abs();
            // The bound covers the reading's error up to the noise of one sample (σ 2 µrad).
            assert!(
                err <= t.reading.bound[j] + 1e-5,
                "{name}: event {} joint {j}: error {err:e} > bound {:e}",
                t.event,
                t.reading.bound[j]
            );
        }
    }
}

#[test]
fn string_events_on_zstd_mcap_give_every_stop_and_refuse_the_moving_one() {
    let x = extract("string_zstd.mcap", &options("/joint_states", "topic:/planecal/touch", None)).unwrap();
    assert_eq!((x.touches.len(), x.refused.len()), (6, 1), "{}", x.summary());
    assert!(x.touches.iter().all(|t| matches!(t.reading.method, Method::Settled { .. })), "{}", x.summary());
    assert!(x.refused[0].reason.contains("moving"), "{}", x.summary());
    let moving = x.refused[0].event;
    assert!(x.notes.iter().any(|n| n.contains("gripper")), "{:?}", x.notes);
    check_against_truth("string", &x, "string_zstd.mcap");
    // With a looser tolerance the moving touch is kept, interpolated within its bound.
    let mut o = options("/joint_states", "topic:/planecal/touch", None);
    o.max_bound_angle = 1f64.to_radians();
    o.max_bound_length = 1e-3;
    let x = extract("string_zstd.mcap", &o).unwrap();
    assert_eq!(x.touches.len(), 7, "{}", x.summary());
    let kept = x.touches.iter().find(|t| t.event == moving).unwrap();
    assert!(matches!(kept.reading.method, Method::Interpolated { .. }), "{kept:?}");
    check_against_truth("string, loose", &x, "string_zstd.mcap");
}

#[test]
fn bool_and_empty_events_with_planes_from_pauses() {
    for touch in ["topic:/planecal/contact", "topic:/planecal/bump"] {
        let x = extract("string_zstd.mcap", &options("/joint_states", touch, Some("gap:1.0"))).unwrap();
        assert_eq!((x.touches.len(), x.refused.len()), (6, 1), "{touch}: {}", x.summary());
        check_against_truth(touch, &x, "string_zstd.mcap");
    }
}

#[test]
fn digital_input_on_lz4_mcap_with_joint_subsets_and_a_plane_topic() {
    let x = extract("io_lz4.mcap", &options("/joint_states", "io:/io_states:pin=4", Some("topic:/planecal/plane")))
        .unwrap();
    assert_eq!((x.touches.len(), x.refused.len()), (3, 0), "{}", x.summary());
    check_against_truth("io", &x, "io_lz4.mcap");
    // Another pin never rises: no events.
    let e = extract("io_lz4.mcap", &options("/joint_states", "io:/io_states:pin=3", Some("topic:/planecal/plane")))
        .unwrap_err();
    assert!(e.to_string().contains("no touch events"), "{e}");
}

#[test]
fn wrench_threshold_on_sqlite3_with_zero_stamps() {
    for path in ["wrench_sqlite", "wrench_sqlite/wrench_sqlite.db3"] {
        let x = extract(path, &options("/joint_states", "wrench:/ft_sensor/wrench:fz>15", Some("gap:1.0"))).unwrap();
        assert_eq!((x.events, x.touches.len()), (2, 2), "{path}: {}", x.summary());
        check_against_truth(path, &x, "wrench_sqlite");
        // The norm crosses too; a threshold above the peak finds nothing.
        let x = extract(path, &options("/joint_states", "wrench:/ft_sensor/wrench:norm>20", Some("gap:1.0"))).unwrap();
        assert_eq!(x.touches.len(), 2, "{}", x.summary());
        let e =
            extract(path, &options("/joint_states", "wrench:/ft_sensor/wrench:fz>50", Some("gap:1.0"))).unwrap_err();
        assert!(e.to_string().contains("no touch events"), "{e}");
    }
}

fn model_debug(m: &Model) -> String {
    format!("{m:?}")
}

#[test]
fn calibrating_from_the_bag_equals_calibrating_from_the_extracted_log_bit_for_bit() {
    let model = scara_rrp().unwrap();
    let planes_file = load_planes_file(&planes()).unwrap();
    for (name, o) in [
        ("string_zstd.mcap", options("/joint_states", "topic:/planecal/touch", None)),
        ("io_lz4.mcap", options("/joint_states", "io:/io_states:pin=4", Some("topic:/planecal/plane"))),
    ] {
        let (loaded, x) = rosbag::read_bag(&bag(name), &model, &planes(), &o, None).unwrap();
        let dir = std::env::temp_dir().join(format!("planecal-rosbag-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let csv = dir.join("touches.csv");
        rosbag::write_touches_csv(&csv, &model, &planes_file, &x).unwrap();
        let from_csv = load_data(&model, Some(&planes()), &[csv], &[]).unwrap();
        assert_eq!(loaded.data, from_csv.data, "{name}");
        let a = calibrate(&model, &loaded.data, &FitOptions::default()).unwrap();
        let b = calibrate(&model, &from_csv.data, &FitOptions::default()).unwrap();
        assert_eq!(model_debug(a.calibrated_model()), model_debug(b.calibrated_model()), "{name}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

fn input_error(e: Error) -> (PathBuf, String, String) {
    match e {
        Error::Input { path, field, message, .. } => (path, field, message),
        other => panic!("expected an input error, got {other:?}"),
    }
}

#[test]
fn bad_recordings_are_clear_errors_naming_file_topic_and_time() {
    let o = options("/joint_states", "topic:/planecal/touch", None);
    let (p, f, m) = input_error(extract("bad_backwards.mcap", &o).unwrap_err());
    assert!(
        p.ends_with("bad_backwards.mcap") && f.contains("/joint_states") && f.contains(" s") && m.contains("backwards"),
        "{f}: {m}"
    );
    let (_, f, m) = input_error(extract("bad_skew.mcap", &o).unwrap_err());
    assert!(f.contains("/joint_states") && m.contains("clock skew"), "{f}: {m}");
    let (_, f, m) = input_error(
        extract("bad_no_events.mcap", &options("/joint_states", "topic:/planecal/contact", Some("gap:1"))).unwrap_err(),
    );
    assert!(f.contains("/planecal/contact") && m.contains("no touch events"), "{f}: {m}");
    // The joint-state topic pointed at the event topic: the type is named.
    let (_, f, m) = input_error(
        extract("string_zstd.mcap", &options("/planecal/touch", "topic:/planecal/touch", None)).unwrap_err(),
    );
    assert!(f.contains("/planecal/touch") && m.contains("JointState"), "{f}: {m}");
    // A topic the bag lacks: its topics are listed.
    let (_, _, m) =
        input_error(extract("string_zstd.mcap", &options("/joints", "topic:/planecal/touch", None)).unwrap_err());
    assert!(m.contains("/joint_states (sensor_msgs/msg/JointState)"), "{m}");
    // No joint state within the gap tolerance of any event: each refused, then an error.
    let mut tight = options("/joint_states", "topic:/planecal/touch", None);
    tight.max_gap = 1e-4;
    tight.still_speed = 1e-9;
    let (_, _, m) = input_error(extract("string_zstd.mcap", &tight).unwrap_err());
    assert!(m.contains("none of the 7 touch events") && m.contains("no joint state of"), "{m}");
    // A model joint the topic lacks is named.
    let puma = planecal_core::puma560(Default::default()).unwrap();
    let e = rosbag::extract(&bag("string_zstd.mcap"), &puma, &load_planes_file(&planes()).unwrap(), &o).unwrap_err();
    let (_, f, m) = input_error(e);
    assert!(f.contains("/joint_states") && m.contains("no position of model joint"), "{f}: {m}");
}

#[test]
fn unknown_storage_and_compression_are_refused() {
    let dir = std::env::temp_dir().join(format!("planecal-rosbag-meta-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let meta = std::fs::read_to_string(bag("wrench_sqlite/metadata.yaml")).unwrap();
    let o = options("/joint_states", "wrench:/ft_sensor/wrench:fz>15", Some("gap:1.0"));
    let model = scara_rrp().unwrap();
    let pf = load_planes_file(&planes()).unwrap();
    for (from, to, field) in [
        ("storage_identifier: sqlite3", "storage_identifier: rocksdb", "storage_identifier"),
        ("compression_format: ''", "compression_format: zstd", "compression_format"),
    ] {
        assert!(meta.contains(from), "{meta}");
        std::fs::write(dir.join("metadata.yaml"), meta.replace(from, to)).unwrap();
        let (p, f, m) = input_error(rosbag::extract(&dir, &model, &pf, &o).unwrap_err());
        assert!(p.ends_with("metadata.yaml") && f == field, "{f}: {m}");
    }
    std::fs::write(dir.join("not-a-bag.mcap"), b"hello").unwrap();
    let (_, _, m) = input_error(rosbag::extract(&dir.join("not-a-bag.mcap"), &model, &pf, &o).unwrap_err());
    assert!(m.contains("neither an MCAP nor a sqlite3"), "{m}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn truncated_and_corrupt_bags_are_errors_never_panics() {
    let model = scara_rrp().unwrap();
    let pf = load_planes_file(&planes()).unwrap();
    let o = options("/joint_states", "topic:/planecal/touch", None);
    let dir = std::env::temp_dir().join(format!("planecal-rosbag-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["string_zstd.mcap", "wrench_sqlite/wrench_sqlite.db3"] {
        let bytes = std::fs::read(bag(name)).unwrap();
        let o = if name.ends_with("db3") {
            options("/joint_states", "wrench:/ft_sensor/wrench:fz>15", Some("gap:1.0"))
        } else {
            o.clone()
        };
        let path = dir.join(Path::new(name).file_name().unwrap());
        // Cut at many points, and with bytes overwritten at many places.
        let n = bytes.len();
        for k in 1..24 {
            let cut = n * k / 24;
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let r = rosbag::extract(&path, &model, &pf, &o);
            assert!(r.is_err(), "{name} cut to {cut} bytes gave {:?}", r.map(|x| x.summary()));
            let mut bad = bytes.clone();
            for b in &mut bad[cut..(cut + 64).min(n)] {
                *b ^= 0x5a;
            }
            std::fs::write(&path, &bad).unwrap();
            // Either an error or touches: never a panic.
            let _ = rosbag::extract(&path, &model, &pf, &o);
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
