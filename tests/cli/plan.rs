//! `planecal plan` end to end: the touch program and the plan written as one set and read back
//! by `observe`, the layout ranking with the reason of a rejection, and bad input (exit 2, the
//! item named, nothing written; an output never replaces an input).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_planecal");

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planecal-tests-plan-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The study's set-up planes (height mm, tilts about x and y in deg), as a planes file.
fn planes_file(dir: &Path, name: &str, planes: &[(f64, f64, f64)]) -> PathBuf {
    let mut s = String::from("units = { length = \"mm\" }\n");
    for (i, &(h, ax, ay)) in planes.iter().enumerate() {
        let (a, b) = (ax.to_radians(), ay.to_radians());
        let n = [b.sin(), -a.sin() * b.cos(), a.cos() * b.cos()];
        s += &format!("\n[[plane]]\nname = \"P{i}\"\nnormal = [{}, {}, {}]\npoint = [0, 0, {h}]\n", n[0], n[1], n[2]);
    }
    let p = dir.join(name);
    std::fs::write(&p, s).unwrap();
    p
}

const SETUP_I: [(f64, f64, f64); 3] = [(0.0, 0.0, 0.0), (300.0, 10.0, 0.0), (500.0, -10.0, 5.0)];
const SETUP_IV: [(f64, f64, f64); 3] = [(0.0, 0.0, 0.0), (300.0, 0.0, 0.0), (500.0, 0.0, 0.0)];
/// A small pool: the test binary is a debug build.
const CHEAP: [&str; 6] = ["--pool", "40", "--restarts", "0", "--budget", "40"];

#[test]
fn plan_writes_a_program_that_observe_reads_back() {
    let dir = temp_dir("program");
    let planes = planes_file(&dir, "planes.toml", &SETUP_I);
    let out = dir.join("out");
    let mut args = vec!["plan", "--builtin", "puma560", "--planes", planes.to_str().unwrap()];
    args.extend(CHEAP);
    args.extend(["--out", out.to_str().unwrap()]);
    let o = run(&args);
    let stdout = text(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{}", text(&o.stderr));
    for words in ["identifiable (23)", "planned", "random", "95th percentile", "condition number (SI)", "mm:"] {
        assert!(stdout.contains(words), "{words}: {stdout}");
    }
    let plan: Value = serde_json::from_str(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap();
    assert_eq!(plan["plan"]["touches"].as_array().unwrap().len(), 40);
    let program = std::fs::read_to_string(out.join("touches.csv")).unwrap();
    let run_id = plan["run_id"].as_str().unwrap();
    assert!(program.starts_with(&format!("# planecal run-id: {run_id}\n# units: angle=deg, length=mm\n")), "{program}");
    let o = run(&[
        "observe",
        "--builtin",
        "puma560",
        "--planes",
        planes.to_str().unwrap(),
        "--touches",
        out.join("touches.csv").to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let v: Value = serde_json::from_str(&text(&o.stdout)).unwrap();
    assert_eq!(v["touches"], 40);
    assert_eq!(v["report"]["rank"], plan["plan"]["rank"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn parallel_plates_are_rejected_with_the_reason() {
    let dir = temp_dir("layouts");
    planes_file(&dir, "i.toml", &SETUP_I);
    planes_file(&dir, "iv.toml", &SETUP_IV);
    let layouts = dir.join("layouts.toml");
    std::fs::write(
        &layouts,
        "[[layout]]\nname = \"IV\"\nplanes = \"iv.toml\"\n\n[[layout]]\nname = \"I\"\nplanes = \"i.toml\"\n",
    )
    .unwrap();
    let mut args = vec!["plan", "--builtin", "puma560", "--layouts", layouts.to_str().unwrap()];
    args.extend(CHEAP);
    let o = run(&args);
    let stdout = text(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{stdout}\n{}", text(&o.stderr));
    let rows: Vec<&str> = stdout.lines().filter(|l| l.starts_with("  I ") || l.starts_with("  IV ")).collect();
    assert!(
        rows[0].starts_with("  I ") && rows[1].contains("rejected") && rows[1].contains("unobservable"),
        "{stdout}"
    );
    assert!(stdout.contains("best: `I`"), "{stdout}");
    // Only the rejected layout: nothing to write, exit 1.
    std::fs::write(&layouts, "[[layout]]\nname = \"IV\"\nplanes = \"iv.toml\"\n").unwrap();
    let mut args = vec!["plan", "--builtin", "puma560", "--layouts", layouts.to_str().unwrap()];
    args.extend(CHEAP);
    args.extend(["--out", dir.to_str().unwrap()]);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o.stderr));
    assert!(!dir.join("touches.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_names_the_item_and_writes_nothing() {
    let dir = temp_dir("bad");
    let planes = planes_file(&dir, "planes.toml", &SETUP_I);
    let p = planes.to_str().unwrap();
    let out = dir.join("out");
    let o_flag = out.to_str().unwrap();
    // A budget below the identifiable set.
    let o = run(&["plan", "--builtin", "puma560", "--planes", p, "--pool", "30", "--budget", "10", "--out", o_flag]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("`budget` = 10"), "{}", text(&o.stderr));
    assert!(!out.exists(), "nothing written");
    // An options file with a bad value: file, line, key.
    let options = dir.join("plan.toml");
    std::fs::write(&options, "budget = 40\n[sampling]\nmax_tilt = -1\n").unwrap();
    let o = run(&["plan", "--builtin", "puma560", "--planes", p, "--options", options.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("plan.toml:3: sampling.max_tilt"), "{}", text(&o.stderr));
    // An output that is an input: the planes file saved as the program's name.
    let clash = dir.join("touches.csv");
    std::fs::copy(&planes, &clash).unwrap();
    let mut args = vec!["plan", "--builtin", "puma560", "--planes", clash.to_str().unwrap()];
    args.extend(CHEAP);
    args.extend(["--out", dir.to_str().unwrap()]);
    let o = run(&args);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("never overwrites its inputs"), "{}", text(&o.stderr));
    assert_eq!(std::fs::read_to_string(&clash).unwrap(), std::fs::read_to_string(&planes).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--joints` writes the program in the controller's conventions: the file differs from the
/// model's joints where a convention is declared, and `observe --joints` with the same file
/// reads back the data the plan was made of (same touches, same rank).
#[test]
fn plan_writes_the_program_in_the_declared_joint_conventions() {
    let dir = temp_dir("conventions");
    let planes = planes_file(&dir, "planes.toml", &SETUP_I);
    let joints = dir.join("joints.toml");
    std::fs::write(&joints, "joint.link2 = { sign = -1 }\n[joint.link3]\noffset = 90.0\n").unwrap();
    let (plain, conv) = (dir.join("plain"), dir.join("conv"));
    for (out, extra) in [(&plain, None), (&conv, Some(&joints))] {
        let mut args = vec!["plan", "--builtin", "puma560", "--planes", planes.to_str().unwrap()];
        args.extend(CHEAP);
        args.extend(["--out", out.to_str().unwrap()]);
        if let Some(j) = extra {
            args.extend(["--joints", j.to_str().unwrap()]);
        }
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}\n{}", text(&o.stdout), text(&o.stderr));
    }
    let rows = |dir: &Path| -> Vec<Vec<f64>> {
        let t = std::fs::read_to_string(dir.join("touches.csv")).unwrap();
        t.lines()
            .filter(|l| !l.starts_with('#'))
            .skip(1)
            .map(|l| l.split(',').skip(2).take(6).map(|v| v.parse().unwrap()).collect())
            .collect()
    };
    let (a, b) = (rows(&plain), rows(&conv));
    assert_eq!(a.len(), 40);
    for (x, y) in a.iter().zip(&b) {
        assert!((x[0] - y[0]).abs() < 1e-9, "link1 has no convention: {x:?} {y:?}");
        assert!((x[1] + y[1]).abs() < 1e-9, "link2 is reversed: {x:?} {y:?}");
        assert!((x[2] - (y[2] + 90.0)).abs() < 1e-9, "link3 is offset by 90°: {x:?} {y:?}");
    }
    let program = std::fs::read_to_string(conv.join("touches.csv")).unwrap();
    assert!(program.contains("# joints in the controller's conventions"), "{program}");
    let observe = |out: &Path, joints: Option<&Path>| -> Value {
        let touches = out.join("touches.csv");
        let mut args = vec!["observe", "--builtin", "puma560", "--planes", planes.to_str().unwrap()];
        args.extend(["--touches", touches.to_str().unwrap(), "--json", "--no-diagnosis"]);
        if let Some(j) = joints {
            args.extend(["--joints", j.to_str().unwrap()]);
        }
        let o = run(&args);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        serde_json::from_str(&text(&o.stdout)).unwrap()
    };
    let (p, c) = (observe(&plain, None), observe(&conv, Some(&joints)));
    assert_eq!(c["touches"], 40);
    assert_eq!(c["report"]["rank"], p["report"]["rank"]);
    // The same readings up to the last bits of the conventions' arithmetic.
    let cond = |v: &Value| v["report"]["condition_number"].as_f64().unwrap();
    assert!((cond(&c) / cond(&p) - 1.0).abs() < 1e-9, "{} vs {}", cond(&c), cond(&p));
    let _ = std::fs::remove_dir_all(&dir);
}
