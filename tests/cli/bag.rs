//! `planecal bag inspect|extract` and `--bag` on `observe` and `calibrate`, on the bags of
//! tests/data/rosbag (written by the Python mcap and rosbags packages).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_planecal");

fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data").join(name).display().to_string()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planecal-tests-cli-bag-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("the binary runs")
}

#[track_caller]
fn ok(args: &[&str]) -> (String, String) {
    let o = run(args);
    let (out, err) = (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned());
    assert_eq!(o.status.code(), Some(0), "planecal {args:?}\nstdout:\n{out}\nstderr:\n{err}");
    (out, err)
}

#[test]
fn inspect_lists_topics_and_points_at_joint_states_and_contact_signals() {
    let (out, _) = ok(&["bag", "inspect", &data("rosbag/wrench_sqlite")]);
    assert!(out.contains("sqlite3"), "{out}");
    let js = out.lines().find(|l| l.starts_with("/joint_states")).unwrap();
    assert!(js.contains("sensor_msgs/msg/JointState") && js.contains("joint states"), "{out}");
    assert!(out.lines().any(|l| l.starts_with("/ft_sensor/wrench") && l.contains("contact")), "{out}");
    assert!(out.contains("/robot_description: absent"), "{out}");
}

#[test]
fn extract_writes_a_touch_log_and_calibrate_from_it_equals_calibrate_from_the_bag() {
    let dir = temp_dir("extract");
    let csv = dir.join("touches.csv").display().to_string();
    let bag = data("rosbag/string_zstd.mcap");
    let planes = data("cli/planes.toml");
    let (out, err) = ok(&[
        "bag",
        "extract",
        &bag,
        "--builtin",
        "scara_rrp",
        "--planes",
        &planes,
        "--touch",
        "topic:/planecal/touch",
        "--out",
        &csv,
    ]);
    assert!(out.contains("wrote 6 touches"), "{out}");
    assert!(err.contains("1 refused") && err.contains("moving"), "{err}");
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(
        text.starts_with("# units: angle=rad, length=m\n") && text.contains("plane,pose,time,link1,link2,link3"),
        "{text}"
    );
    let from_bag = dir.join("bag.toml").display().to_string();
    let from_log = dir.join("log.toml").display().to_string();
    let common = ["calibrate", "--builtin", "scara_rrp", "--planes", &planes];
    let mut a: Vec<&str> = common.to_vec();
    a.extend(["--bag", &bag, "--touch", "topic:/planecal/touch", "--out", &from_bag]);
    ok(&a);
    let mut b: Vec<&str> = common.to_vec();
    b.extend(["--touches", &csv, "--out", &from_log]);
    ok(&b);
    let strip = |p: &str| {
        std::fs::read_to_string(p).unwrap().lines().filter(|l| !l.starts_with('#')).collect::<Vec<_>>().join("\n")
    };
    assert_eq!(strip(&from_bag), strip(&from_log));
    // observe reads the bag as well.
    let (out, _) = ok(&[
        "observe",
        "--builtin",
        "scara_rrp",
        "--planes",
        &planes,
        "--bag",
        &bag,
        "--touch",
        "topic:/planecal/touch",
    ]);
    assert!(!out.is_empty());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_failed_extraction_writes_nothing_and_says_why() {
    let dir = temp_dir("fail");
    let csv = dir.join("touches.csv");
    let planes = data("cli/planes.toml");
    let cases: [(&str, &[&str], &str); 4] = [
        ("rosbag/bad_backwards.mcap", &["--touch", "topic:/planecal/touch"], "backwards"),
        ("rosbag/bad_skew.mcap", &["--touch", "topic:/planecal/touch"], "clock skew"),
        ("rosbag/bad_no_events.mcap", &["--touch", "topic:/planecal/contact", "--plane", "gap:1"], "no touch events"),
        ("rosbag/string_zstd.mcap", &["--touch", "wrench:/planecal/touch:fz>1"], "WrenchStamped"),
    ];
    for (bag, extra, want) in cases {
        let bag = data(bag);
        let mut args =
            vec!["bag", "extract", &bag, "--builtin", "scara_rrp", "--planes", &planes, "--out", csv.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = run(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{bag}: {err}");
        assert!(err.contains(want) && err.contains(&bag), "{bag}: {err}");
        assert!(!csv.exists(), "{bag}: a failed extraction wrote {}", csv.display());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
