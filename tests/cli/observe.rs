//! `planecal observe` / `calibrate` on issue 14's case 4: the SCARA fixture with the horizontal
//! `table` estimated from a guess 20 mm off. `link3.d` and the table offset move the tool
//! identically — a missing reference, not a gauge — and `calibrate` must not ship it.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_planecal");

fn cli_data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/cli").join(name).display().to_string()
}

/// A planes file: the two walls known, the table estimated from `offset` (mm).
fn planes_with_estimated_table(offset: f64) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("planecal-tests-cli-observe-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("planes_{offset}.toml"));
    std::fs::write(
        &path,
        format!(
            "units = {{ length = \"mm\" }}\n\n[[plane]]\nname = \"x_wall\"\nnormal = [1, 0, 0]\noffset = -450\n\n[[plane]]\nname = \"y_wall\"\nnormal = [0, 1, 0]\noffset = -250\n\n[[plane]]\nname = \"table\"\nestimated = true\nnormal = [0, 0, 1]\noffset = {offset}\n"
        ),
    )
    .unwrap();
    path
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("the binary runs")
}

#[test]
fn an_estimated_table_is_a_missing_reference_and_calibrate_does_not_ship_it() {
    let planes = planes_with_estimated_table(-140.0);
    let planes = planes.display().to_string();
    let touches = cli_data("touches.csv");
    let json = run(&["observe", "--builtin", "scara_rrp", "--planes", &planes, "--touches", &touches, "--json"]);
    assert_eq!(json.status.code(), Some(0), "{}", String::from_utf8_lossy(&json.stderr));
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let lost = v["report"]["lost"].as_array().unwrap();
    let missing: Vec<&serde_json::Value> = lost.iter().filter(|l| l["kind"] == "missing_reference").collect();
    assert_eq!(missing.len(), 1, "{lost:#?}");
    assert!(missing[0]["tool_motion"].as_f64().unwrap() > 1e-3, "{:?}", missing[0]);
    assert!(lost.iter().all(|l| l["kind"] != "gauge"), "{lost:#?}");

    let text = run(&["observe", "--builtin", "scara_rrp", "--planes", &planes, "--touches", &touches]);
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(out.contains("missing reference"), "{out}");

    let cal = run(&["calibrate", "--builtin", "scara_rrp", "--planes", &planes, "--touches", &touches]);
    assert_ne!(
        cal.status.code(),
        Some(0),
        "calibrate shipped a missing reference:\n{}",
        String::from_utf8_lossy(&cal.stdout)
    );

    // The selection does not ship it either: the guard refuses (exit 3), names the missing
    // reference, and writes no model.
    let out = std::env::temp_dir().join(format!("planecal-tests-cli-observe-{}/selected.toml", std::process::id()));
    let out_s = out.display().to_string();
    let sel = run(&[
        "calibrate",
        "--builtin",
        "scara_rrp",
        "--planes",
        &planes,
        "--touches",
        &touches,
        "--select",
        "--out",
        &out_s,
    ]);
    let text = String::from_utf8_lossy(&sel.stdout);
    assert_eq!(sel.status.code(), Some(3), "{text}\n{}", String::from_utf8_lossy(&sel.stderr));
    assert!(text.contains("missing reference"), "{text}");
    assert!(!out.exists(), "--select wrote a model with a missing reference");
}

/// Issue 17: `--scaling` reads the core's one spelling (`unit_columns`, what the JSON report
/// writes) and the CLI's old one (`unit-columns`); both give the same report.
#[test]
fn scaling_is_read_in_the_cores_spelling_and_the_old_one() {
    let planes = planes_with_estimated_table(-140.0).display().to_string();
    let touches = cli_data("touches.csv");
    let report = |scaling: &str| {
        let o = run(&[
            "observe",
            "--builtin",
            "scara_rrp",
            "--planes",
            &planes,
            "--touches",
            &touches,
            "--json",
            "--scaling",
            scaling,
        ]);
        assert_eq!(o.status.code(), Some(0), "{scaling}: {}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).unwrap()["report"].clone()
    };
    let new = report("unit_columns");
    assert_eq!(new["scaling"], "unit_columns");
    assert_eq!(new, report("unit-columns"));
    let o = run(&["observe", "--builtin", "scara_rrp", "--planes", &planes, "--touches", &touches, "--scaling", "mm"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unit_columns"));
}
