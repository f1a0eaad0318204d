//! `planecal observe` / `calibrate` with a gauge block (issue 18): the UR5 with four estimated
//! planes loses the scale and the report offers the fixes with their predicted effect; with a
//! `[[gauge]]` in the planes file and touches on its faces the report lists the block as the
//! length reference and `calibrate` ships a calibration.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::Vector3;
use planecal_core::io::load_urdf;
use planecal_core::measure::{Plane, PlaneEntry};
use planecal_core::plan::{PlanOptions, candidate_pool};

const BIN: &str = env!("CARGO_BIN_EXE_planecal");
/// Touches per plane or face of the logs written here.
const PER_PLANE: usize = 25;

fn urdf() -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/urdf/ur5_robot.urdf").display().to_string()
}

const MODEL_ARGS: [&str; 12] = [
    "--base",
    "base_link",
    "--tip",
    "tool0",
    "--tool-point",
    "0.1,0,0.05",
    "--free",
    "shoulder_*",
    "--free",
    "elbow_*",
    "--free",
    "wrist_*",
];

/// The four planes of the core tests and the faces of a 300 mm bar (normal −x first).
fn planes() -> Vec<PlaneEntry> {
    let p = |name: &str, n: [f64; 3], through: [f64; 3]| {
        let n = Vector3::from(n).normalize();
        PlaneEntry {
            name: name.into(),
            plane: Plane::new(n, -n.dot(&Vector3::from(through))).unwrap(),
            estimated: true,
        }
    };
    let first = p("bar.a", [-1.0, 0.0, 0.0], [-0.15, 0.0, 0.0]);
    let second = PlaneEntry { name: "bar.b".into(), plane: first.plane.opposite_face(0.3), estimated: true };
    vec![
        p("floor", [0.0, 0.0, 1.0], [0.0, 0.0, 0.15]),
        p("wall_x", [1.0, 0.0, 0.0], [0.45, 0.0, 0.0]),
        p("wall_y", [0.0, 1.0, 0.0], [0.0, 0.45, 0.0]),
        p("slope", [1.0, 1.0, 1.0], [0.35, 0.35, 0.45]),
        first,
        second,
    ]
}

/// A touch log (rad) of exact touches on the planes, drawn by the plan's candidate pool; and
/// the planes file (all estimated, with the bar as a `[[gauge]]` when `with_gauge`).
fn files(with_gauge: bool) -> (String, String) {
    let model = load_urdf(Path::new(&urdf()), "base_link", "tool0", [0.1, 0.0, 0.05]).unwrap();
    let mut planes = planes();
    if !with_gauge {
        planes.truncate(4);
    }
    let pool = candidate_pool(&model, &planes, &PlanOptions { pool: 3 * PER_PLANE, ..PlanOptions::default() }, &|| {})
        .unwrap();
    let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    let mut log = format!("# units: angle=rad\nplane,{}\n", names.join(","));
    let mut placed = vec![0; planes.len()];
    for c in pool.iter().filter(|c| {
        placed[c.plane] += 1;
        placed[c.plane] <= PER_PLANE
    }) {
        let q: Vec<String> = c.joints.iter().map(|v| format!("{v:?}")).collect();
        let _ = writeln!(log, "{},{}", planes[c.plane].name, q.join(","));
    }
    let mut toml = String::from("units = { length = \"mm\" }\n");
    for p in planes.iter().take(4) {
        let _ = write!(toml, "\n[[plane]]\nname = \"{}\"\nestimated = true\n", p.name);
    }
    if with_gauge {
        toml += "\n[[gauge]]\nname = \"bar\"\nseparation = 300\ntolerance = 0.002\n";
    }
    let dir = std::env::temp_dir().join(format!("planecal-tests-cli-gauge-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, text: &str| -> String {
        let path: PathBuf = dir.join(format!("{}_{name}", if with_gauge { "gauge" } else { "planes" }));
        std::fs::write(&path, text).unwrap();
        path.display().to_string()
    };
    (write("planes.toml", &toml), write("touches.csv", &log))
}

fn run(cmd: &str, planes: &str, touches: &str, extra: &[&str]) -> Output {
    let u = urdf();
    let mut args = vec![cmd, "--urdf", u.as_str()];
    args.extend(MODEL_ARGS);
    args.extend(["--planes", planes, "--touches", touches]);
    args.extend(extra);
    Command::new(BIN).args(&args).output().expect("the binary runs")
}

#[test]
fn observe_offers_priced_fixes_for_a_lost_scale() {
    let (planes, touches) = files(false);
    let out = run("observe", &planes, &touches, &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("the data lose the robot's scale"), "{text}");
    for fix in ["measure the planes' poses", "hold a known length fixed", "add a gauge block"] {
        let line = text.lines().find(|l| l.contains(fix)).unwrap_or_else(|| panic!("no `{fix}` in\n{text}"));
        assert!(line.contains("predicted tool-point error"), "{line}");
    }
    let json = run("observe", &planes, &touches, &["--json"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let lr = &v["report"]["length_reference"];
    assert_eq!(lr["scale_lost"], true);
    let kinds: Vec<&str> = lr["fixes"].as_array().unwrap().iter().map(|f| f["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["known_plane", "known_length", "gauge_block"]);
    assert!(lr["fixes"].as_array().unwrap().iter().all(|f| f["predicted"]["mean"].as_f64().unwrap() > 0.0));
}

#[test]
fn a_gauge_in_the_planes_file_is_the_length_reference_and_calibrate_ships() {
    let (planes, touches) = files(true);
    let out = run("observe", &planes, &touches, &[]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("gauge block `bar`: faces bar.a and bar.b, 300.0000 mm apart ± 0.0020 mm"), "{text}");
    assert!(text.contains("length reference: gauge block `bar`"), "{text}");
    assert!(!text.contains("lose the robot's scale"), "{text}");

    let html = std::env::temp_dir().join(format!("planecal-tests-cli-gauge-{}/report.html", std::process::id()));
    let html_arg = html.display().to_string();
    let cal = run("calibrate", &planes, &touches, &["--json", "--report-html", &html_arg]);
    assert_eq!(cal.status.code(), Some(0), "{}", String::from_utf8_lossy(&cal.stderr));
    let v: serde_json::Value = serde_json::from_slice(&cal.stdout).unwrap();
    let gauges = &v["calibration"]["observability"]["length_reference"]["gauges"];
    assert_eq!(gauges[0]["name"], "bar", "{v:#}");
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("Length reference") && page.contains("gauge block `bar`"));
}

/// Model selection fits its candidates on training folds: they keep the gauge block (its faces
/// re-indexed), so no candidate loses the scale there. (The exact data give nothing to beat the
/// nominal model by, so the guard withholds the model: exit 3.)
#[test]
fn calibrate_select_keeps_the_gauge_in_its_training_folds() {
    let (planes, touches) = files(true);
    let out = run("calibrate", &planes, &touches, &["--select", "--json"]);
    assert_eq!(out.status.code(), Some(3), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let scores = v["selection"]["scores"].as_array().unwrap();
    assert!(scores.len() > 1);
    for s in scores {
        assert!(s["problem"].is_null(), "{}: {}", s["candidate"]["name"], s["problem"]);
        assert_eq!(s["usable"], true);
    }
}
