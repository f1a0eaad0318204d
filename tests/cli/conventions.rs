//! CLI: `--joints` conventions, the diagnosis before the fit and the sanity checks, in the text
//! report and in `--json`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_planecal");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn data(rel: &str) -> String {
    root().join("tests/data").join(rel).display().to_string()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planecal-cli-conv-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("the binary runs")
}

#[track_caller]
fn ok(args: &[&str]) -> String {
    let o = run(args);
    let out = String::from_utf8_lossy(&o.stdout).into_owned();
    assert_eq!(
        o.status.code(),
        Some(0),
        "planecal {args:?}\nstdout:\n{out}\nstderr:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    out
}

#[track_caller]
fn ok_json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    serde_json::from_str(&ok(&a)).expect("valid JSON on stdout")
}

fn mate(cmd: &str) -> Vec<String> {
    [
        cmd,
        "--urdf",
        &data("mate/mate.urdf"),
        "--base",
        "Base",
        "--tip",
        "end_effector",
        "--planes",
        &data("mate/planes.toml"),
        "--touches",
        &data("mate/touches.csv"),
    ]
    .map(String::from)
    .to_vec()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

#[test]
fn mate_unconverted_observe_names_q1_and_applies_nothing() {
    let args = mate("observe");
    let text = ok(&strs(&args));
    assert!(text.contains("FINDING: `q_1` reversed"), "{text}");
    assert!(text.contains("joint.q_1 = { sign = -1 }") && text.contains("not applied"), "{text}");
    assert!(
        text.contains("indistinguishable with a free base") && text.contains("`q_1` zero offset +90 deg"),
        "{text}"
    );
    let v = ok_json(&strs(&args));
    let f = &v["checks_before_fit"]["diagnosis"]["finding"];
    assert_eq!(f["declare"], serde_json::json!(["joint.q_1 = { sign = -1 }"]));
    assert!(f["rms_declared"].as_f64().unwrap() > 3.0 * f["rms_under_hypothesis"].as_f64().unwrap());
    assert!(v["checks_before_fit"]["joint_conventions"].is_null());
}

#[test]
fn mate_with_the_declared_convention_reports_it_and_finds_nothing_more() {
    let dir = temp_dir("mate");
    let joints = dir.join("joints.toml");
    std::fs::write(&joints, "# the MATE log's q_1 turns the other way from the URDF axis\njoint.q_1 = { sign = -1 }\n")
        .unwrap();
    let mut args = mate("calibrate");
    args.extend(["--joints", &joints.display().to_string(), "--free", "base.*"].map(String::from));
    let text = ok(&strs(&args));
    assert!(text.contains("line 2: joint.q_1 = { sign = -1 }"), "{text}");
    assert!(text.contains("no convention error found"), "{text}");
    let v = ok_json(&strs(&args));
    let c = &v["checks_before_fit"];
    assert_eq!(c["joint_conventions"]["joints"][0]["sign"], -1.0);
    assert_eq!(c["joint_conventions"]["joints"][0]["line"], 2);
    assert!(c["diagnosis"]["finding"].is_null());
    assert!(c["diagnosis"]["details"]["declared_rms"].as_f64().unwrap() < 0.01);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_conventions_file_exits_2_naming_file_line_and_key() {
    let dir = temp_dir("bad");
    let cases = [
        ("[joint.q_9]\nsign = -1\n", ":1: joint.q_9:"),
        ("[joint.q_1]\nscale = 0\n", ":2: joint.q_1.scale:"),
        ("[joint.q_2]\nsign = 3\n", ":2: joint.q_2.sign:"),
        ("[joint.q_3]\n# which unit?\nunit = \"gon\"\n", ":3: joint.q_3.unit:"),
    ];
    for (text, expect) in cases {
        let joints = dir.join("j.toml");
        std::fs::write(&joints, text).unwrap();
        let mut args = mate("observe");
        args.extend(["--joints".to_string(), joints.display().to_string()]);
        let o = run(&strs(&args));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text:?}: {err}");
        assert!(err.contains(&format!("j.toml{expect}")), "{text:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn sanity_checks_list_limits_duplicates_and_large_residuals_with_their_lines() {
    let dir = temp_dir("sanity");
    let src = std::fs::read_to_string(data("cli/touches.csv")).unwrap();
    let lines: Vec<&str> = src.lines().collect();
    // The log with its first touch repeated at the end, one touch whose link1 reads 400°
    // (beyond ±170°) and one touch 10 cm off its plane.
    let first_touch = lines.iter().position(|l| l.starts_with("x_wall")).unwrap();
    let first_table = lines.iter().position(|l| l.starts_with("table")).unwrap();
    let dup = lines[first_touch];
    let mut fields: Vec<String> = lines[first_touch + 1].split(',').map(String::from).collect();
    fields[2] = "400".into();
    let beyond = fields.join(",");
    // The vertical axis link3 moves the tool off the horizontal table by 100 mm.
    let mut off: Vec<String> = lines[first_table].split(',').map(String::from).collect();
    off[1] = format!("{}", off[1].parse::<f64>().unwrap() + 100.0);
    let mut text: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    text[first_table] = off.join(",");
    text.push(dup.to_string());
    text.push(beyond);
    let off_line = first_table + 1;
    let log = dir.join("t.csv");
    std::fs::write(&log, text.join("\n") + "\n").unwrap();
    let n = text.len();
    let args = [
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &data("cli/planes.toml"),
        "--touches",
        &log.display().to_string(),
    ];
    let o = run(&args);
    let out = String::from_utf8_lossy(&o.stdout);
    let t = log.display().to_string();
    assert!(
        out.contains("outside the model's joint limits") && out.contains(&format!("{t}:{n}: link1 = 400.000°")),
        "{out}"
    );
    assert!(
        out.contains("duplicated row") && out.contains(&format!("{t}:{} repeats {t}:{}", n - 1, first_touch + 1)),
        "{out}"
    );
    assert!(
        out.contains("under the squared loss")
            && out.contains(&format!("{t}:{off_line}: "))
            && out.contains("robust loss"),
        "{out}"
    );
    let mut ja = args.to_vec();
    ja.push("--json");
    let v: Value = serde_json::from_str(&String::from_utf8_lossy(&run(&ja).stdout)).unwrap();
    assert_eq!(v["checks_before_fit"]["data_checks"]["outside_limits"][0]["source"], format!("{t}:{n}"));
    assert_eq!(v["checks_before_fit"]["data_checks"]["duplicates"][0]["first"], format!("{t}:{}", first_touch + 1));
    let large = v["checks_after_fit"]["large_residuals"].as_array().unwrap();
    assert!(large.iter().any(|r| r["source"] == format!("{t}:{off_line}")), "{large:?}");
    assert!(v["checks_after_fit"]["hint"].as_str().unwrap().contains("--loss huber"));
    std::fs::remove_dir_all(&dir).unwrap();
}
