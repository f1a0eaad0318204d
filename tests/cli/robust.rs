//! The `planecal` binary under hostile use and faults (issue 16, output side): a closed stdout
//! or stderr, outputs that are inputs or each other, a set of outputs with one that cannot be
//! written, links as outputs, run-ids, NaN and negative numeric flags, and the wording of the
//! messages that end a run. Fixtures: tests/data/cli (a SCARA, see tests/cli/commands.rs).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_planecal");

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/cli").join(name)
}

/// A fresh directory with copies of the fixtures (so a test that fails cannot harm them).
fn workdir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("planecal-tests-robust-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    for f in ["planes.toml", "touches.csv", "points.csv"] {
        std::fs::copy(data(f), d.join(f)).unwrap();
    }
    d
}

fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(BIN).current_dir(dir).args(args).output().expect("the binary runs")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The directory's entries, sorted (to see that no temporary file is left).
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

const CALIBRATE: [&str; 7] =
    ["calibrate", "--builtin", "scara_rrp", "--planes", "planes.toml", "--touches", "touches.csv"];

fn calibrate(dir: &Path, extra: &[&str]) -> Output {
    run(dir, &[&CALIBRATE[..], extra].concat())
}

#[track_caller]
fn assert_refused(o: &Output, needles: &[&str]) {
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}\nstdout: {}", text(&o.stdout));
    for n in needles {
        assert!(err.contains(n), "expected `{n}` in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

// ---------------------------------------------------------------------------------------------
// A closed stdout.

#[test]
fn a_closed_pipe_ends_the_output_quietly_with_the_commands_own_exit_code() {
    let d = workdir("pipe");
    // A large log, so the report overflows any pipe buffer: 20 000 copies of the touch rows.
    let src = std::fs::read_to_string(d.join("touches.csv")).unwrap();
    let (head, rows): (Vec<&str>, Vec<&str>) = src.lines().partition(|l| l.starts_with('#') || l.starts_with("plane,"));
    let mut big = head.join("\n") + "\n";
    for _ in 0..1000 {
        big += &(rows.join("\n") + "\n");
    }
    std::fs::write(d.join("big.csv"), big).unwrap();
    for args in [
        vec!["verify", "--builtin", "scara_rrp", "--planes", "planes.toml", "--touches", "big.csv", "--json"],
        vec!["calibrate", "--builtin", "scara_rrp", "--planes", "planes.toml", "--touches", "big.csv", "--json"],
    ] {
        let mut child = Command::new(BIN)
            .current_dir(&d)
            .args(&args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // `| head -0`: the reader goes away before the first line.
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: nothing on stderr, got: {err}");
    }
}

/// The runs of [`a_closed_stderr_is_not_a_panic`]: an error message (exit 2) and a study's
/// progress lines (exit 0), each with its exit code.
const STDERR_WRITERS: [(&[&str], i32); 2] = [
    (&["calibrate", "--builtin", "scara_rrp", "--planes", "missing.toml", "--touches", "touches.csv"], 2),
    (&["study", "paper", "--seeds", "1", "--out", "out", "--progress-every", "0.001"], 0),
];

#[test]
#[cfg(unix)]
fn a_closed_stderr_is_not_a_panic() {
    let d = workdir("stderr");
    for (args, code) in STDERR_WRITERS {
        // A pipe whose reader is gone before the child starts (`planecal … 2>&1 | true` after
        // `true` ended): every write to stderr fails with EPIPE.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(BIN).current_dir(&d).args(args).stderr(writer).output().unwrap();
        assert_eq!(o.status.code(), Some(code), "{args:?}, stderr a pipe without reader; stdout: {}", text(&o.stdout));
        // `2>&-`: no stderr at all.
        let o = Command::new("sh")
            .current_dir(&d)
            .arg("-c")
            .arg("exec \"$0\" \"$@\" 2>&-")
            .arg(BIN)
            .args(args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(code), "{args:?}, stderr closed; stdout: {}", text(&o.stdout));
    }
}

// ---------------------------------------------------------------------------------------------
// Outputs that are inputs, or each other.

#[test]
fn an_output_that_is_an_input_is_refused_before_any_work_and_the_input_is_untouched() {
    let d = workdir("in-out");
    std::os::unix::fs::symlink(d.join("touches.csv"), d.join("link-to-touches.csv")).unwrap();
    std::fs::hard_link(d.join("planes.toml"), d.join("hard-planes.toml")).unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["--report-out", "touches.csv"], "--touches"),
        (&["--out", "planes.toml"], "--planes"),
        (&["--planes-out", "planes.toml"], "--planes"),
        (&["--planes-out", "./planes.toml"], "--planes"),
        (&["--report-out", "link-to-touches.csv"], "--touches"),
        (&["--out", "hard-planes.toml"], "--planes"),
    ];
    let before = |f: &str| std::fs::read(d.join(f)).unwrap();
    let (touches, planes) = (before("touches.csv"), before("planes.toml"));
    for (extra, input_flag) in cases {
        let o = calibrate(&d, extra);
        assert_refused(&o, &[extra[0], input_flag, "never overwrites its inputs"]);
        assert!(o.stdout.is_empty(), "{extra:?}: refused before any work: {}", text(&o.stdout));
        assert_eq!(before("touches.csv"), touches, "{extra:?}");
        assert_eq!(before("planes.toml"), planes, "{extra:?}");
    }
    // The other commands: --urdf-out = --urdf, compensate --out = --targets, --calibrated.
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/urdf");
    let ur5 = std::fs::read_dir(&urdf)
        .unwrap()
        .map(|e| e.unwrap().path())
        .find(|p| p.to_string_lossy().contains("ur5"))
        .expect("a UR5 URDF");
    std::fs::copy(&ur5, d.join("robot.urdf")).unwrap();
    let o = run(
        &d,
        &["export", "--urdf", "robot.urdf", "--base", "base_link", "--tip", "tool0", "--urdf-out", "robot.urdf"],
    );
    assert_refused(&o, &["--urdf-out", "--urdf"]);
    assert_eq!(std::fs::read(d.join("robot.urdf")).unwrap(), std::fs::read(&ur5).unwrap());
    std::fs::write(d.join("targets.csv"), "# units: length=mm\nx,y,z\n500,100,200\n").unwrap();
    let o = run(
        &d,
        &[
            "compensate",
            "--builtin",
            "scara_rrp",
            "--calibrated",
            "planes.toml",
            "--targets",
            "targets.csv",
            "--out",
            "targets.csv",
        ],
    );
    assert_refused(&o, &["--out", "--targets"]);
    let o = run(
        &d,
        &[
            "compensate",
            "--builtin",
            "scara_rrp",
            "--calibrated",
            "planes.toml",
            "--targets",
            "targets.csv",
            "--out",
            "planes.toml",
        ],
    );
    assert_refused(&o, &["--out", "--calibrated"]);
}

#[test]
fn two_outputs_on_one_file_are_refused_and_nothing_is_written() {
    let d = workdir("same-out");
    for extra in
        [&["--out", "same.json", "--report-out", "same.json"][..], &["--out", "m.toml", "--planes-out", "./m.toml"]]
    {
        let o = calibrate(&d, extra);
        assert_refused(&o, &["name the same file"]);
        assert!(!d.join("same.json").exists() && !d.join("m.toml").exists());
    }
}

// ---------------------------------------------------------------------------------------------
// All or nothing.

#[test]
fn one_target_that_cannot_be_written_leaves_every_output_and_the_directory_as_they_were() {
    let d = workdir("all-or-nothing");
    std::fs::write(d.join("cal.toml"), "sentinel").unwrap();
    // A name the file system takes but whose temporary (`.NAME.PID.N.tmp`) it cannot: the
    // second output fails while being written, after the first one's checks passed. (A
    // read-only directory would not do: the tests may run as root.)
    let long = format!("{}.json", "r".repeat(240));
    let before = entries(&d);
    let o = calibrate(&d, &["--out", "cal.toml", "--report-out", &long]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("rrr"), "the message names the file: {}", text(&o.stderr));
    assert_eq!(std::fs::read_to_string(d.join("cal.toml")).unwrap(), "sentinel", "the first output was replaced alone");
    assert_eq!(entries(&d), before, "no file created, no temporary left");
}

#[test]
fn every_output_of_a_run_carries_the_same_run_id_and_runs_differ() {
    let d = workdir("run-id");
    let id_of = |f: &str| -> String {
        let t = std::fs::read_to_string(d.join(f)).unwrap();
        if f.ends_with(".json") {
            let v: serde_json::Value = serde_json::from_str(&t).unwrap();
            v["run_id"].as_str().expect("a run_id key").to_string()
        } else {
            t.lines()
                .next()
                .and_then(|l| l.strip_prefix("# planecal run-id: "))
                .expect("a run-id first line")
                .to_string()
        }
    };
    let mut ids = vec![];
    for _ in 0..2 {
        let o = calibrate(&d, &["--out", "cal.toml", "--planes-out", "after.toml", "--report-out", "report.json"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        let id = id_of("cal.toml");
        assert_eq!(id_of("after.toml"), id);
        assert_eq!(id_of("report.json"), id);
        ids.push(id);
        // A JSON model file (no comments) carries it as a field.
        let o = calibrate(&d, &["--out", "cal.json", "--report-out", "report2.json"]);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        assert_eq!(id_of("cal.json"), id_of("report2.json"));
    }
    assert_ne!(ids[0], ids[1]);
    // The stamped files are still valid inputs.
    for model in ["cal.toml", "cal.json"] {
        let o = run(&d, &["verify", "--model", model, "--planes", "after.toml", "--touches", "touches.csv"]);
        assert_eq!(o.status.code(), Some(0), "{model}: {}", text(&o.stderr));
    }
}

#[test]
fn an_output_that_is_a_link_is_replaced_and_what_it_points_to_is_kept() {
    let d = workdir("links");
    std::fs::write(d.join("elsewhere.toml"), "kept").unwrap();
    std::os::unix::fs::symlink(d.join("elsewhere.toml"), d.join("sym.toml")).unwrap();
    std::fs::hard_link(d.join("elsewhere.toml"), d.join("hard.toml")).unwrap();
    for out in ["sym.toml", "hard.toml"] {
        let o = calibrate(&d, &["--out", out]);
        // A link to a file that is not an input is an ordinary target.
        assert_eq!(o.status.code(), Some(0), "{out}: {}", text(&o.stderr));
        let meta = std::fs::symlink_metadata(d.join(out)).unwrap();
        assert!(meta.file_type().is_file(), "{out} is now a regular file");
        assert!(std::fs::read_to_string(d.join(out)).unwrap().contains("planecal model file"));
    }
    assert_eq!(std::fs::read_to_string(d.join("elsewhere.toml")).unwrap(), "kept");
}

#[test]
fn the_study_writes_its_four_files_as_one_set_with_one_run_id() {
    let d = workdir("study");
    let o = run(&d, &["study", "paper", "--seeds", "1", "--out", "out", "--progress-every", "0.001"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    // stderr is a pipe here, not a terminal: progress comes as lines.
    assert!(text(&o.stderr).contains("repetitions"), "a progress line: {}", text(&o.stderr));
    let out = d.join("out");
    assert_eq!(entries(&out), ["paper-figure.csv", "paper-runs.csv", "paper-table.csv", "paper.json"]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("paper.json")).unwrap()).unwrap();
    let id = json["run_id"].as_str().unwrap();
    for f in ["paper-figure.csv", "paper-runs.csv", "paper-table.csv"] {
        let first = std::fs::read_to_string(out.join(f)).unwrap().lines().next().unwrap().to_string();
        assert_eq!(first, format!("# planecal run-id: {id}"), "{f}");
    }
}

// ---------------------------------------------------------------------------------------------
// Numeric flags that would switch a rule off.

#[test]
fn nan_negative_and_zero_numeric_flags_are_refused_naming_the_flag() {
    let d = workdir("flags");
    let cases: [&[&str]; 10] = [
        &["--max-angle-change", "nan"],
        &["--max-angle-change", "-5"],
        &["--max-length-change", "NaN"],
        &["--max-length-change", "0"],
        &["--loss", "huber", "--drop-beyond", "nan"],
        &["--loss", "huber", "--drop-beyond", "0"],
        &["--loss", "huber", "--drop-beyond", "-3"],
        &["--rank-tolerance", "nan"],
        &["--rank-tolerance", "2"],
        &["--max-iterations", "0"],
    ];
    for extra in cases {
        let flag = extra[extra.len() - 2];
        let o = calibrate(&d, &[extra, &["--out", "cal.toml"][..]].concat());
        assert_refused(&o, &[flag]);
        assert!(!d.join("cal.toml").exists(), "{extra:?}");
    }
    let o = run(
        &d,
        &[
            "observe",
            "--builtin",
            "scara_rrp",
            "--planes",
            "planes.toml",
            "--touches",
            "touches.csv",
            "--rank-tolerance",
            "nan",
        ],
    );
    assert_refused(&o, &["--rank-tolerance"]);
}

#[test]
fn drop_beyond_with_the_squared_loss_is_refused() {
    let d = workdir("drop-squared");
    let o = calibrate(&d, &["--drop-beyond", "3", "--out", "cal.toml"]);
    assert_refused(&o, &["--drop-beyond", "robust loss"]);
    assert!(!d.join("cal.toml").exists());
}

#[test]
fn drop_beyond_that_drops_every_touch_says_what_k_means() {
    let d = workdir("drop-all");
    // The fixture's readings are exact (residuals 0 after the fit): add a little joint noise.
    let src = std::fs::read_to_string(d.join("touches.csv")).unwrap();
    let noisy: Vec<String> = src
        .lines()
        .enumerate()
        .map(|(i, l)| match l.split(',').collect::<Vec<_>>().as_slice() {
            [plane, d3, q1, rest @ ..] if q1.parse::<f64>().is_ok() => {
                let e = 0.01 * ((i % 5) as f64 - 2.0);
                let (d3, q1) = (d3.parse::<f64>().unwrap() + e, q1.parse::<f64>().unwrap() + e);
                [&[*plane, &d3.to_string(), &q1.to_string()][..], rest].concat().join(",")
            }
            _ => l.to_string(),
        })
        .collect();
    std::fs::write(d.join("touches.csv"), noisy.join("\n") + "\n").unwrap();
    let o = calibrate(&d, &["--loss", "huber", "--drop-beyond", "1e-12"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("standardized residual") && err.contains("drops all"), "{err}");
    assert!(!err.contains("no touches and no points"), "{err}");
}

#[test]
fn compensate_refuses_non_finite_targets_naming_file_line_and_column() {
    let d = workdir("comp-nan");
    assert_eq!(calibrate(&d, &["--out", "cal.toml"]).status.code(), Some(0));
    std::fs::write(d.join("targets.csv"), "# units: length=mm\nx,y,z\n500,100,200\nnan,100,200\n").unwrap();
    let o = run(
        &d,
        &[
            "compensate",
            "--builtin",
            "scara_rrp",
            "--calibrated",
            "cal.toml",
            "--targets",
            "targets.csv",
            "--out",
            "joints.csv",
        ],
    );
    assert_refused(&o, &["targets.csv:4: x"]);
    assert!(!d.join("joints.csv").exists());
}

// ---------------------------------------------------------------------------------------------
// Messages.

#[test]
fn the_iteration_cap_hint_suggests_more_iterations_not_fixing_parameters() {
    let d = workdir("cap");
    let o = calibrate(&d, &["--max-iterations", "1", "--out", "cal.toml"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("iteration cap") && err.contains("raise --max-iterations"), "{err}");
    assert!(!err.contains("--fix"), "{err}");
}

#[test]
fn a_fit_diverged_by_wrong_units_hints_at_units_and_the_guards() {
    let d = workdir("units");
    let t = std::fs::read_to_string(d.join("touches.csv")).unwrap().replace("angle=deg", "angle=rad");
    std::fs::write(d.join("touches.csv"), t).unwrap();
    let o = calibrate(&d, &["--out", "cal.toml"]);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}\n{}", text(&o.stdout));
    assert!(err.contains("diverged") && err.contains("units") && err.contains("--max-length-change"), "{err}");
    assert!(!d.join("cal.toml").exists());
}

#[test]
fn verify_fit_base_says_how_it_ended_in_words() {
    let d = workdir("fit-base");
    // Two points leave the rotation about the line through them free: not a unique transform.
    let p = std::fs::read_to_string(d.join("points.csv")).unwrap();
    let two: Vec<&str> = p.lines().take(5).collect();
    std::fs::write(d.join("two.csv"), two.join("\n") + "\n").unwrap();
    let o = run(&d, &["verify", "--builtin", "scara_rrp", "--points", "two.csv", "--fit-base"]);
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    for s in [&out, &err] {
        assert!(
            !s.contains("(\"") && !s.contains("RankDeficient") && !s.contains("Diverged"),
            "Rust debug text in: {s}"
        );
    }
    assert!(err.contains("did not converge to a unique transform"), "{err}");
}
