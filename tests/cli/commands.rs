//! The `planecal` binary on small fixtures (tests/data/cli, tests/data/mate) and on bad input:
//! every subcommand, every input error (exit code 2, one message naming file:line and the
//! column/key, no output file created, an existing output file unchanged), URDF export round
//! trips, and — when ../shared/data/ctu_motoman_ma1400 is present — the CTU Motoman data.
//!
//! The SCARA fixtures come from tests/data/cli/make_fixtures.py: the actual robot has joint
//! offset errors link1.theta +0.8°, link2.theta −0.5°, link3.d +3 mm and exact readings.

use planecal_core::kinematics::tool_pose;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use planecal_core::Model;
use planecal_core::io::{TOOL_LINK, load_model_file, load_urdf};
use serde_json::Value;

use crate::ctu;

const BIN: &str = env!("CARGO_BIN_EXE_planecal");

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn cli_data(name: &str) -> String {
    root().join("tests/data/cli").join(name).display().to_string()
}

fn mate(name: &str) -> String {
    root().join("tests/data/mate").join(name).display().to_string()
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planecal-tests-cli-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("the binary runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[track_caller]
fn ok(args: &[&str]) -> String {
    let o = run(args);
    assert_eq!(o.status.code(), Some(0), "planecal {args:?}\nstdout:\n{}\nstderr:\n{}", stdout(&o), stderr(&o));
    stdout(&o)
}

#[track_caller]
fn ok_json(args: &[&str]) -> Value {
    let mut a = args.to_vec();
    a.push("--json");
    serde_json::from_str(&ok(&a)).expect("valid JSON on stdout")
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

const DEG: f64 = PI / 180.0;

// ---------------------------------------------------------------------------------------------
// observe

#[test]
fn observe_one_plane_names_the_invisible_prismatic_offset() {
    let out = ok(&[
        "observe",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches_x_only.csv"),
    ]);
    assert!(out.contains("rank 2"), "{out}");
    assert!(out.contains("not identifiable: link3.d"), "{out}");
    assert!(out.contains("unobservable"), "{out}");
    assert!(out.contains("ignored column(s) comment"), "{out}");
    assert!(out.contains("plane `y_wall` has no touches"), "{out}");
}

#[test]
fn observe_three_planes_json() {
    let v = ok_json(&[
        "observe",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
    ]);
    assert_eq!(v["touches"], 18);
    assert_eq!(v["report"]["rank"], 3);
    assert_eq!(v["report"]["lost"].as_array().unwrap().len(), 0);
    assert_eq!(v["report"]["scaling"], "si");
}

#[test]
fn observe_with_free_patterns_and_set() {
    // Free the base too: with three known planes a base translation is seen, but base.yaw
    // and link1.theta turn about the same axis.
    let v = ok_json(&[
        "observe",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--free",
        "base.*",
        "--free",
        "link*.theta",
        "--fix",
        "base.roll",
        "--set",
        "base.z=1mm",
    ]);
    let free: Vec<&str> = v["free"].as_array().unwrap().iter().map(|x| x.as_str().unwrap()).collect();
    assert_eq!(
        free,
        ["base.x", "base.y", "base.z", "base.yaw", "base.pitch", "link1.theta", "link2.theta", "link3.theta"]
    );
    let lost: Vec<&str> =
        v["report"]["lost"].as_array().unwrap().iter().map(|l| l["parameter"].as_str().unwrap()).collect();
    assert!(lost.contains(&"link3.theta"), "{lost:?}");
    assert!(lost.contains(&"link1.theta") || lost.contains(&"base.yaw"), "{lost:?}");
}

// ---------------------------------------------------------------------------------------------
// calibrate

#[test]
fn calibrate_recovers_the_offsets_and_writes_the_model() {
    let d = temp_dir("cal");
    let out = d.join("cal.toml");
    let planes_out = d.join("planes_after.toml");
    let report = d.join("report.json");
    let v = ok_json(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--out",
        &s(&out),
        "--planes-out",
        &s(&planes_out),
        "--report-out",
        &s(&report),
    ]);
    assert_eq!(v["is_calibration"], true);
    assert_eq!(v["written"].as_array().unwrap().len(), 3);
    let m = load_model_file(&out).unwrap();
    assert!((m.value("link1.theta").unwrap() - 0.8 * DEG).abs() < 1e-6);
    assert!((m.value("link2.theta").unwrap() + 0.5 * DEG).abs() < 1e-6);
    assert!((m.value("link3.d").unwrap() - 0.103).abs() < 1e-6);
    let after = &v["calibration"]["residuals_after"];
    for r in after.as_array().unwrap() {
        assert!(r["rms"].as_f64().unwrap() < 1e-5, "{r}");
    }
    let rep: Value = serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap();
    assert_eq!(rep["model"], "scara_rrp");
    // The planes file written back reads as a planes file.
    ok(&["verify", "--model", &s(&out), "--planes", &s(&planes_out), "--touches", &cli_data("heldout.csv")]);

    // Human output: units printed, before/after table.
    let text = ok(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
    ]);
    assert!(text.contains("RMS mm") && text.contains("before") && text.contains("after"), "{text}");
    assert!(text.contains("+0.80000 deg") && text.contains("+3.0000 mm"), "{text}");
}

#[test]
fn calibrate_without_full_information_writes_nothing() {
    let d = temp_dir("cal-incomplete");
    let out = d.join("cal.toml");
    let args = [
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches_x_only.csv"),
        "--out",
        &s(&out),
    ];
    let o = run(&args);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a calibration") && stderr(&o).contains("link3.d"), "{}", stderr(&o));
    assert!(!out.exists());
    // An existing file stays as it was.
    std::fs::write(&out, "sentinel").unwrap();
    assert_eq!(run(&args).status.code(), Some(1));
    assert_eq!(std::fs::read_to_string(&out).unwrap(), "sentinel");
    // Accepting the incomplete result writes it.
    let mut a = args.to_vec();
    a.push("--accept-incomplete");
    ok(&a);
    assert!(load_model_file(&out).is_ok());
}

#[test]
fn calibrate_checks_all_output_paths_before_writing() {
    let d = temp_dir("cal-paths");
    let out = d.join("cal.toml");
    let o = run(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--out",
        &s(&out),
        "--report-out",
        &s(&d.join("missing/report.json")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("report.json"), "{}", stderr(&o));
    assert!(!out.exists(), "no output file may be written when another one cannot be");
}

#[test]
fn calibrate_with_estimated_planes_and_a_robust_loss() {
    let v = ok_json(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes_estimated.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--loss",
        "huber",
    ]);
    // With only the table known, the x and y walls are estimated: the offsets are still seen.
    assert_eq!(v["is_calibration"], true, "{}", v["calibration"]["termination"]);
    let planes = v["calibration"]["planes"].as_array().unwrap();
    assert_eq!(planes[0]["estimated"], true);
    let notes = v["notes"].as_array().unwrap();
    assert!(notes.iter().any(|n| n.as_str().unwrap().contains("initial guess fitted")));
}

// ---------------------------------------------------------------------------------------------
// verify

#[test]
fn verify_points_fits_the_tracker_frame() {
    let d = temp_dir("verify");
    let cal = d.join("cal.toml");
    ok(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--out",
        &s(&cal),
    ]);
    let nominal = ok_json(&["verify", "--builtin", "scara_rrp", "--points", &cli_data("points.csv"), "--fit-base"]);
    let calibrated = ok_json(&["verify", "--model", &s(&cal), "--points", &cli_data("points.csv"), "--fit-base"]);
    let rms = |v: &Value| v["point_errors"]["rms"].as_f64().unwrap();
    assert!(rms(&nominal) > 5e-4, "the offsets cost about a millimetre: {}", rms(&nominal));
    assert!(rms(&calibrated) < 1e-6, "{}", rms(&calibrated));
    let b = calibrated["fit_base"]["base"].as_array().unwrap();
    let b: Vec<f64> = b.iter().map(|x| x.as_f64().unwrap()).collect();
    for (got, want) in b.iter().zip([1.0, -2.0, 0.5, 2.0 * DEG, 0.0, 30.0 * DEG]) {
        assert!((got - want).abs() < 1e-6, "{b:?}");
    }
    assert_eq!(calibrated["points"].as_array().unwrap().len(), 12);
    // Without the frame fit the tracker frame is 2 m away.
    let raw = ok_json(&["verify", "--model", &s(&cal), "--points", &cli_data("points.csv")]);
    assert!(rms(&raw) > 1.0);
    let text = ok(&["verify", "--model", &s(&cal), "--points", &cli_data("points.csv"), "--fit-base"]);
    assert!(text.contains("point errors") && text.contains("mm") && text.contains("yaw 30.0000 deg"), "{text}");
}

#[test]
fn verify_held_out_touches() {
    let d = temp_dir("verify-touches");
    let cal = d.join("cal.json");
    ok(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--out",
        &s(&cal),
    ]);
    let before = ok_json(&[
        "verify",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("heldout.csv"),
    ]);
    let after = ok_json(&[
        "verify",
        "--model",
        &s(&cal),
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("heldout.csv"),
    ]);
    let worst = |v: &Value| {
        v["plane_residuals"].as_array().unwrap().iter().map(|r| r["max"].as_f64().unwrap()).fold(0.0, f64::max)
    };
    assert!(worst(&before) > 1e-3);
    assert!(worst(&after) < 1e-6);
    assert_eq!(after["touches"].as_array().unwrap().len(), 9);
    assert!(after["touches"][0]["source"].as_str().unwrap().ends_with("heldout.csv:4"));
    // Estimated planes are re-fitted through the held-out touches.
    let est = ok_json(&[
        "verify",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes_estimated.toml"),
        "--touches",
        &cli_data("heldout.csv"),
    ]);
    assert_eq!(est["planes"][0]["estimated"], true);
}

// ---------------------------------------------------------------------------------------------
// URDF in and out, export

fn fk_agree(a: &Model, b: &Model, tol: f64) {
    assert_eq!(a.n_joints(), b.n_joints());
    for k in 0..20 {
        let q: Vec<f64> = (0..a.n_joints()).map(|j| 1.3 * ((0.7 + j as f64) * (k as f64 + 0.3)).sin()).collect();
        let (pa, pb) =
            (tool_pose(a, a.values(), &q).unwrap().translation, tool_pose(b, b.values(), &q).unwrap().translation);
        assert!((pa - pb).norm() < tol, "q = {q:?}: {pa:?} vs {pb:?}");
    }
}

#[test]
fn mate_calibrate_writes_a_urdf_that_loads_back_with_the_calibrated_fk() {
    let d = temp_dir("mate");
    let (cal, urdf_out) = (d.join("mate_cal.toml"), d.join("mate_cal.urdf"));
    let urdf = mate("mate.urdf");
    let args = [
        "calibrate",
        "--urdf",
        &urdf,
        "--base",
        "Base",
        "--tip",
        "end_effector",
        "--planes",
        &mate("planes.toml"),
        "--touches",
        &mate("touches.csv"),
        "--free",
        "base.*",
        "--free",
        "*.offset",
        "--max-length-change",
        "1000",
        "--out",
        &s(&cal),
        "--urdf-out",
        &s(&urdf_out),
    ];
    let v = ok_json(&args);
    assert_eq!(v["is_calibration"], true, "{}", v["calibration"]["termination"]);
    let fixed: Vec<&str> =
        v["calibration"]["fixed"].as_array().unwrap().iter().map(|f| f[0].as_str().unwrap()).collect();
    assert_eq!(fixed, ["q_1.offset"], "base.yaw and q_1.offset turn about the same axis");
    let model = load_model_file(&cal).unwrap();
    assert!(model.value("q_2.offset").unwrap() != 0.0);
    let back = load_urdf(&urdf_out, "Base", TOOL_LINK, [0.0; 3]).unwrap();
    fk_agree(&model, &back, 1e-9);
    let back_tip = load_urdf(&urdf_out, "Base", "end_effector", [0.0; 3]).unwrap();
    fk_agree(&model, &back_tip, 1e-9);

    // `export` from the nominal URDF and the calibrated model file gives the same chain.
    let (exp, params) = (d.join("exported.urdf"), d.join("params.json"));
    let p = ok_json(&[
        "export",
        "--urdf",
        &urdf,
        "--base",
        "Base",
        "--tip",
        "end_effector",
        "--calibrated",
        &s(&cal),
        "--urdf-out",
        &s(&exp),
        "--params-out",
        &s(&params),
    ]);
    let exported = load_urdf(&exp, "Base", TOOL_LINK, [0.0; 3]).unwrap();
    fk_agree(&model, &exported, 1e-9);
    let list = p["parameters"].as_array().unwrap();
    let bx = list.iter().find(|x| x["name"] == "base.x").unwrap();
    assert_eq!(bx["nominal"], 0.0);
    assert!((bx["calibrated"].as_f64().unwrap() - model.value("base.x").unwrap()).abs() < 1e-15);
    assert_eq!(bx["unit"], "m");
    let file: Value = serde_json::from_str(&std::fs::read_to_string(&params).unwrap()).unwrap();
    assert_eq!(file, p);
    let text = ok(&["export", "--urdf", &urdf, "--base", "Base", "--tip", "end_effector", "--calibrated", &s(&cal)]);
    assert!(text.contains("parameters differ") && text.contains("deg") && text.contains("mm"), "{text}");
}

#[test]
fn export_errors() {
    let d = temp_dir("export-err");
    let out = d.join("x.urdf");
    // --urdf-out without a URDF model.
    let o = run(&["export", "--builtin", "scara_rrp", "--urdf-out", &s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--urdf"), "{}", stderr(&o));
    assert!(!out.exists());
    // A calibrated model of another robot.
    let cal = d.join("scara.toml");
    ok(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--out",
        &s(&cal),
    ]);
    let o = run(&[
        "export",
        "--urdf",
        &mate("mate.urdf"),
        "--base",
        "Base",
        "--tip",
        "end_effector",
        "--calibrated",
        &s(&cal),
        "--urdf-out",
        &s(&out),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("scara.toml") && stderr(&o).contains("does not have the parameters"), "{}", stderr(&o));
    assert!(!out.exists());
}

// ---------------------------------------------------------------------------------------------
// Bad input: one clear message, exit code 2, no output file.

struct Case {
    name: &'static str,
    file: &'static str,
    text: String,
    /// `line` and column/key that the message must name.
    line: usize,
    field: &'static str,
}

fn touches_with(edit: impl Fn(&mut Vec<String>)) -> String {
    let text = std::fs::read_to_string(cli_data("touches.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    edit(&mut lines);
    lines.join("\n") + "\n"
}

#[test]
fn bad_input_names_file_line_and_column_and_writes_nothing() {
    let planes = std::fs::read_to_string(cli_data("planes.toml")).unwrap();
    let cases = vec![
        Case {
            name: "missing column",
            file: "touches.csv",
            text: touches_with(|l| l[2] = "plane,link3,link1,comment".into()),
            line: 3,
            field: "link2",
        },
        Case {
            name: "missing plane column",
            file: "touches.csv",
            text: touches_with(|l| l[2] = l[2].replace("plane", "surface")),
            line: 3,
            field: "plane",
        },
        Case {
            name: "unknown plane",
            file: "touches.csv",
            text: touches_with(|l| l[6] = l[6].replace("x_wall", "floor")),
            line: 7,
            field: "plane",
        },
        Case {
            name: "not a number",
            file: "touches.csv",
            text: touches_with(|l| l[5] = "x_wall,12.5.3,10,20,x".into()),
            line: 6,
            field: "link3",
        },
        Case {
            name: "NaN",
            file: "touches.csv",
            text: touches_with(|l| l[8] = "y_wall,100,NaN,20,x".into()),
            line: 9,
            field: "link1",
        },
        Case {
            name: "too few fields",
            file: "touches.csv",
            text: touches_with(|l| l[9] = "y_wall,100,20".into()),
            line: 10,
            field: "link2",
        },
        Case {
            name: "too many fields",
            file: "touches.csv",
            text: touches_with(|l| l[10] = format!("{},7", l[10])),
            line: 11,
            field: "column 6",
        },
        Case {
            name: "empty value",
            file: "touches.csv",
            text: touches_with(|l| l[4] = "x_wall,100,,20,x".into()),
            line: 5,
            field: "link1",
        },
        Case {
            name: "no units",
            file: "touches.csv",
            text: touches_with(|l| l[1] = "# no units here".into()),
            line: 1,
            field: "units",
        },
        Case {
            name: "bad unit",
            file: "touches.csv",
            text: touches_with(|l| l[1] = "# units: angle=gon, length=mm".into()),
            line: 2,
            field: "units",
        },
        Case {
            name: "plane: zero normal",
            file: "planes.toml",
            text: planes.replace("normal = [1, 0, 0]", "normal = [0, 0, 0]"),
            line: 4,
            field: "plane[x_wall].normal",
        },
        Case {
            name: "plane: unknown key",
            file: "planes.toml",
            text: planes.replace("offset = -450", "ofset = -450"),
            line: 7,
            field: "ofset",
        },
        Case {
            name: "plane: bad unit",
            file: "planes.toml",
            text: planes.replace("\"mm\"", "\"km\""),
            line: 2,
            field: "units",
        },
        Case {
            name: "plane: collinear points",
            file: "planes.toml",
            text: planes.replace("[0, 100, 120]]", "[200, 0, 120]]"),
            line: 14,
            field: "plane[table].points",
        },
    ];
    let d = temp_dir("bad");
    for case in cases {
        let dir = d.join(case.name.replace([' ', ':'], "_"));
        std::fs::create_dir_all(&dir).unwrap();
        let touches = dir.join("touches.csv");
        let planes_path = dir.join("planes.toml");
        std::fs::copy(cli_data("touches.csv"), &touches).unwrap();
        std::fs::copy(cli_data("planes.toml"), &planes_path).unwrap();
        let bad = dir.join(case.file);
        std::fs::write(&bad, &case.text).unwrap();
        let out = dir.join("cal.toml");
        let existing = dir.join("existing.toml");
        std::fs::write(&existing, "sentinel").unwrap();
        let want = format!("{}:{}: {}", bad.display(), case.line, case.field);
        for cmd in ["observe", "calibrate", "verify"] {
            for target in [&out, &existing] {
                let mut args = vec![
                    cmd,
                    "--builtin",
                    "scara_rrp",
                    "--planes",
                    planes_path.to_str().unwrap(),
                    "--touches",
                    touches.to_str().unwrap(),
                ];
                if cmd == "calibrate" {
                    args.extend(["--out", target.to_str().unwrap()]);
                }
                let o = run(&args);
                let err = stderr(&o);
                assert_eq!(o.status.code(), Some(2), "{}: {cmd}: {err}", case.name);
                assert!(err.contains(&want), "{}: {cmd}: expected `{want}` in:\n{err}", case.name);
                assert_eq!(err.trim().lines().count(), 1, "{}: one message: {err}", case.name);
                assert!(!err.contains("panicked"), "{}: {err}", case.name);
                assert!(stdout(&o).is_empty(), "{}: nothing on stdout", case.name);
            }
            assert!(!out.exists(), "{}: no output file", case.name);
            assert_eq!(
                std::fs::read_to_string(&existing).unwrap(),
                "sentinel",
                "{}: existing output unchanged",
                case.name
            );
        }
    }
}

#[test]
fn bad_point_logs_and_models() {
    let d = temp_dir("bad-points");
    let pts = std::fs::read_to_string(cli_data("points.csv")).unwrap();
    let write = |name: &str, text: &str| {
        let p = d.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let cases = [
        (write("no_z.csv", &pts.replace("link3,x,y,z", "link3,x,y,w")), 3, "z"),
        (write("no_length.csv", &pts.replace("# units: angle=deg, length=mm", "# units: angle=deg")), 1, "units"),
        (write("inf.csv", &pts.replacen("741.393050", "inf", 1)), 4, "x"),
    ];
    for (path, line, field) in &cases {
        let o = run(&["verify", "--builtin", "scara_rrp", "--points", &s(path), "--fit-base"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        let want = format!("{}:{line}: {field}", path.display());
        assert!(stderr(&o).contains(&want), "expected `{want}` in {}", stderr(&o));
    }
    // A model file with a bad key: its own file, line and key.
    let model = write(
        "model.toml",
        "name = \"m\"\nunits = { length = \"mm\", angle = \"deg\" }\n\n[[link]]\nname = \"l1\"\nconvention = \"dh\"\njoint = \"revolute\"\ntheta = 0\nd = 100\na = 0\nalpha = 0\nbeta = 3\n",
    );
    let o = run(&["observe", "--model", &s(&model), "--points", &cli_data("points.csv")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains(&format!("{}:12", model.display())), "{}", stderr(&o));
    // An unknown parameter pattern, a bad --set, a URDF link that does not exist.
    let o = run(&["observe", "--builtin", "scara_rrp", "--points", &cli_data("points.csv"), "--free", "link9.*"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("link9.*"), "{}", stderr(&o));
    let o =
        run(&["observe", "--builtin", "scara_rrp", "--points", &cli_data("points.csv"), "--set", "link1.theta=3mm"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("link1.theta"), "{}", stderr(&o));
    let o = run(&[
        "observe",
        "--urdf",
        &mate("mate.urdf"),
        "--base",
        "Base",
        "--tip",
        "hand",
        "--touches",
        &mate("touches.csv"),
        "--planes",
        &mate("planes.toml"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("mate.urdf") && stderr(&o).contains("hand"), "{}", stderr(&o));
    // Missing files and missing arguments.
    let o = run(&[
        "observe",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        "/nonexistent/t.csv",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent/t.csv"), "{}", stderr(&o));
    let o = run(&["observe", "--builtin", "scara_rrp", "--touches", &cli_data("touches.csv")]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("touches.csv:4: plane") && stderr(&o).contains("planes file"), "{}", stderr(&o));
    let o = run(&["observe", "--touches", &cli_data("touches.csv")]);
    assert_eq!(o.status.code(), Some(2), "a model source is required");
    let o = run(&["observe", "--builtin", "scara_rrp", "--model", "m.toml", "--touches", &cli_data("touches.csv")]);
    assert_eq!(o.status.code(), Some(2), "only one model source");
}

/// Mutated logs never panic: every run ends with exit code 0, 1 or 2.
#[test]
fn mutated_logs_never_panic() {
    let d = temp_dir("mutate");
    let text = std::fs::read(cli_data("touches.csv")).unwrap();
    let planes = std::fs::read(cli_data("planes.toml")).unwrap();
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let junk = b",\"#\n\r 0.-e9xNaN\xff";
    for k in 0..40 {
        let (src, name) = if k % 4 == 3 { (&planes, "planes.toml") } else { (&text, "touches.csv") };
        let mut m = src.clone();
        for _ in 0..1 + next() % 4 {
            let i = (next() as usize) % m.len();
            match next() % 3 {
                0 => m[i] = junk[(next() as usize) % junk.len()],
                1 => {
                    m.remove(i);
                }
                _ => m.insert(i, junk[(next() as usize) % junk.len()]),
            }
        }
        let (t, p) = (d.join("touches.csv"), d.join("planes.toml"));
        std::fs::write(&t, if name == "touches.csv" { &m } else { &text }).unwrap();
        std::fs::write(&p, if name == "planes.toml" { &m } else { &planes }).unwrap();
        let o = run(&[
            "calibrate",
            "--builtin",
            "scara_rrp",
            "--planes",
            &s(&p),
            "--touches",
            &s(&t),
            "--out",
            &s(&d.join("out.toml")),
        ]);
        let code = o.status.code();
        assert!(matches!(code, Some(0..=2)), "mutation {k}: exit {code:?}\n{}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"), "mutation {k}: {}", stderr(&o));
        let _ = std::fs::remove_file(d.join("out.toml"));
    }
}

#[test]
fn study_and_simulate_are_still_there() {
    ok(&["study", "--help"]);
    ok(&["simulate", "--help"]);
    let o = run(&["study", "nope"]);
    assert_eq!(o.status.code(), Some(2));
}

// ---------------------------------------------------------------------------------------------
// The CTU Motoman MA1400 data (read from ../shared at run time, never copied; skipped when absent).

#[test]
fn ctu_motoman_planes_and_tracker() {
    let Some(src) = ctu::data_dir() else {
        eprintln!("skipped: ../shared/data/ctu_motoman_ma1400 is not there");
        return;
    };
    let d = temp_dir("ctu");
    let [x, y, z] = ctu::convert(&src, &d);
    let tool = format!("{x:?},{y:?},{z:?}");
    let (model, planes, touches) = (s(&d.join("model.toml")), s(&d.join("planes.toml")), s(&d.join("touches.csv")));
    let free = [
        "--free", "S.*", "--free", "L.*", "--free", "U.*", "--free", "R.*", "--free", "B.*", "--free", "T.*", "--free",
        "tool.x", "--free", "tool.y", "--free", "tool.z",
    ];
    // What is observable: with a tolerance above the torso-jitter level, the rotation about the S
    // axis (every plane estimated and no base free: nothing ties the arm to its base frame, so it is
    // a missing reference, not a gauge) and the scale are named, and neither is called harmless.
    let mut args =
        vec!["observe", "--model", &model, "--planes", &planes, "--touches", &touches, "--rank-tolerance", "1e-4"];
    args.extend(free);
    let v = ok_json(&args);
    assert_eq!(v["touches"], 552);
    let kinds: Vec<(&str, &str)> = v["report"]["lost"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| (l["parameter"].as_str().unwrap(), l["kind"].as_str().unwrap()))
        .collect();
    assert!(kinds.contains(&("S.theta", "missing_reference")), "{kinds:?}");
    assert!(kinds.iter().any(|k| k.1 == "scale"), "{kinds:?}");
    assert!(kinds.iter().filter(|k| k.1 != "redundant" && k.1 != "gauge").count() >= 2, "{kinds:?}");

    // Calibrate with the gauge (S.theta, S.d), the scale (L.a) and the tool length (tool.z, T.d) held.
    let cal = d.join("cal.toml");
    let mut args = vec!["calibrate", "--model", &model, "--planes", &planes, "--touches", &touches];
    args.extend(free);
    let cal_s = s(&cal);
    args.extend([
        "--fix", "S.theta", "--fix", "S.d", "--fix", "L.a", "--fix", "tool.z", "--fix", "T.d", "--out", &cal_s,
    ]);
    let v = ok_json(&args);
    assert_eq!(v["is_calibration"], true, "{}", v["calibration"]["termination"]);
    let c = &v["calibration"];
    for (b, a) in c["residuals_before"].as_array().unwrap().iter().zip(c["residuals_after"].as_array().unwrap()) {
        let (b, a) = (b["rms"].as_f64().unwrap(), a["rms"].as_f64().unwrap());
        assert!(b > 0.8e-3 && a < 0.6 * b, "planarity before {b} after {a}");
    }
    // Held-out plane touches (the leica_* files) lie closer to planes with the calibrated model.
    let held = s(&d.join("touches_leica.csv"));
    let rms = |v: &Value| -> Vec<f64> {
        v["plane_residuals"].as_array().unwrap().iter().map(|r| r["rms"].as_f64().unwrap()).collect()
    };
    let before = rms(&ok_json(&["verify", "--model", &model, "--planes", &planes, "--touches", &held]));
    let after = rms(&ok_json(&["verify", "--model", &cal_s, "--planes", &planes, "--touches", &held]));
    assert!(after.iter().sum::<f64>() < before.iter().sum::<f64>(), "{before:?} → {after:?}");
    // The tracker grid: the nominal model is at a third of a millimetre after the frame fit.
    let grid = s(&d.join("grid.csv"));
    let nominal = ok_json(&["verify", "--model", &model, "--tool-point", &tool, "--points", &grid, "--fit-base"]);
    let n = nominal["point_errors"]["rms"].as_f64().unwrap();
    assert!((0.30e-3..0.37e-3).contains(&n), "{n}");
    assert_eq!(nominal["point_errors"]["count"], 212);
    let calibrated = ok_json(&["verify", "--model", &cal_s, "--tool-point", &tool, "--points", &grid, "--fit-base"]);
    let c = calibrated["point_errors"]["rms"].as_f64().unwrap();
    // Recorded, not judged here: see docs/real-data.md (the planes-only fit does not improve it).
    eprintln!("CTU grid RMS: nominal {:.3} mm, plane-calibrated {:.3} mm", n * 1e3, c * 1e3);
}

// ---------------------------------------------------------------------------------------------
// calibrate --select and compensate

#[test]
fn calibrate_select_chooses_the_offsets_and_the_guard_refuses_a_useless_model() {
    let d = temp_dir("select");
    let out = d.join("cal.toml");
    let args = [
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--select",
        "--folds",
        "5",
    ];
    let mut with_out: Vec<&str> = args.to_vec();
    let out_s = s(&out);
    with_out.extend(["--out", &out_s]);
    let text = ok(&with_out);
    assert!(text.contains("model selection (5-fold over poses)") && text.contains("chosen: joint offsets"), "{text}");
    assert!(out.exists());

    // The nominal model set to the actual offsets: no candidate can beat it, the guard fires,
    // exit code 3, nothing written; --force writes it.
    let _ = std::fs::remove_file(&out);
    let mut truth: Vec<&str> = with_out.clone();
    truth.extend(["--set", "link1.theta=0.8deg", "--set", "link2.theta=-0.5deg", "--set", "link3.d=103mm"]);
    let o = run(&truth);
    assert_eq!(o.status.code(), Some(3), "stdout:\n{}\nstderr:\n{}", stdout(&o), stderr(&o));
    assert!(stderr(&o).contains("not shipped") && stderr(&o).contains("--force"), "{}", stderr(&o));
    assert!(!out.exists());
    truth.push("--force");
    ok(&truth);
    assert!(out.exists());
}

fn write(path: &Path, text: &str) {
    std::fs::write(path, text).unwrap();
}

#[test]
fn compensate_reaches_targets_and_reports_unreachable_ones() {
    let d = temp_dir("comp");
    let cal = d.join("cal.toml");
    let cal_s = s(&cal);
    ok(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &cli_data("planes.toml"),
        "--touches",
        &cli_data("touches.csv"),
        "--out",
        &cal_s,
    ]);
    let targets = d.join("targets.csv");
    write(&targets, "# units: length=mm\nx,y,z\n500,100,200\n400,-200,150\n2000,0,0\n");
    let out = d.join("joints.csv");
    let o = run(&[
        "compensate",
        "--builtin",
        "scara_rrp",
        "--calibrated",
        &cal_s,
        "--targets",
        &s(&targets),
        "--home",
        "0.3,0.5,0.1",
        "--out",
        &s(&out),
    ]);
    assert_eq!(o.status.code(), Some(1), "one target is out of reach: {}", stdout(&o));
    assert!(stdout(&o).contains("targets.csv:5"), "{}", stdout(&o));
    let csv = std::fs::read_to_string(&out).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows[1].split(',').nth(2) == Some("ok") && rows[3].split(',').nth(2) == Some("failed"), "{csv}");
    // The calibrated model at the compensated joints is on the target.
    let m = load_model_file(&cal).unwrap();
    let q: Vec<f64> = rows[1].split(',').skip(3).take(3).map(|v| v.parse().unwrap()).collect();
    let p = tool_pose(&m, m.values(), &q).unwrap().translation;
    assert!((p - nalgebra::Vector3::new(0.5, 0.1, 0.2)).norm() < 1e-9, "{p}");

    // Round trip: the nominal model as the "calibrated" one returns the targets unchanged.
    let nominal = d.join("nominal.toml");
    planecal_core::io::save_model_file(&planecal_core::model::scara_rrp().unwrap(), &nominal).unwrap();
    write(&targets, "# units: length=mm\nx,y,z\n500,100,200\n400,-200,150\n");
    ok(&[
        "compensate",
        "--builtin",
        "scara_rrp",
        "--calibrated",
        &s(&nominal),
        "--targets",
        &s(&targets),
        "--home",
        "0.3,0.5,0.1",
        "--out",
        &s(&out),
    ]);
    let csv = std::fs::read_to_string(&out).unwrap();
    for (row, want) in csv.lines().skip(1).zip([[500.0, 100.0, 200.0], [400.0, -200.0, 150.0]]) {
        let xyz: Vec<f64> = row.split(',').skip(6).take(3).map(|v| v.parse().unwrap()).collect();
        for a in 0..3 {
            assert!((xyz[a] - want[a]).abs() < 1e-6, "{row}");
        }
    }
}

#[test]
fn compensate_bad_targets_name_file_line_and_column() {
    let d = temp_dir("comp-bad");
    let nominal = d.join("nominal.toml");
    planecal_core::io::save_model_file(&planecal_core::model::scara_rrp().unwrap(), &nominal).unwrap();
    let targets = d.join("targets.csv");
    write(&targets, "# units: length=mm\nx,y,z\n500,abc,200\n");
    let o = run(&["compensate", "--builtin", "scara_rrp", "--calibrated", &s(&nominal), "--targets", &s(&targets)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("targets.csv:3: y:"), "{}", stderr(&o));
}
