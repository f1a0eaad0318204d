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
