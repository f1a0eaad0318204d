//! What the fuzz targets feed their input to, shared by `fuzz/fuzz_targets/*.rs` (cargo fuzz) and
//! `tests/core/fuzz_corpus.rs` (plain `cargo test`, over the corpus and every crash found), so the
//! regression tests run exactly what the fuzzer ran. Each entry must return — with an error or a
//! result — for any bytes: a panic or a hang is a bug.

use std::path::Path;

use planecal_core::io::{
    PlanesFile, export_urdf, model_from_json_str, model_from_toml_str, model_to_json_string, model_to_toml_string,
    planes_from_toml_str, planes_to_toml_string, point_log_from_str, target_log_from_str, touch_log_from_str,
    urdf_from_str,
};
use planecal_core::measure::PlaneEntry;
use planecal_core::model::scara_rrp;
use planecal_core::simulate::Scenario;

/// The planes the touch-log entry reads against (those of tests/data/cli).
const PLANES: &str = "units = { length = \"mm\" }\n[[plane]]\nname = \"x_wall\"\nnormal = [1, 0, 0]\noffset = -450\n\n[[plane]]\nname = \"y_wall\"\nestimated = true\n\n[[plane]]\nname = \"table\"\npoints = [[0, 0, 120], [100, 0, 120], [0, 100, 120]]\n";

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// The touch, point and target log readers (the built-in SCARA; its planes as in tests/data/cli).
pub fn csv_logs(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let model = scara_rrp().expect("the built-in model");
    let planes: PlanesFile = planes_from_toml_str(PLANES, "planes.toml").expect("the entry's planes file");
    if let Ok(log) = touch_log_from_str(t, "fuzz.csv", &model, Some(&planes)) {
        let _ = planecal_core::io::assemble(&model, Some(&planes), &[log], &[]);
    }
    let _ = touch_log_from_str(t, "fuzz.csv", &model, None);
    let _ = point_log_from_str(t, "fuzz.csv", &model);
    let _ = target_log_from_str(t, "fuzz.csv");
}

/// The planes file; a file that loads is written back and must load again.
pub fn planes_toml(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let Ok(planes) = planes_from_toml_str(t, "fuzz.toml") else { return };
    let entries: Vec<PlaneEntry> = planes
        .planes
        .iter()
        .filter_map(|p| Some(PlaneEntry { name: p.name.clone(), plane: p.plane?, estimated: p.estimated }))
        .collect();
    if !entries.is_empty() {
        let back = planes_to_toml_string(&entries, "fuzz");
        planes_from_toml_str(&back, "back.toml")
            .unwrap_or_else(|e| panic!("a written planes file does not load: {e}\n{back}"));
    }
}

/// The model file in TOML; a model that loads is written back in both formats and must load again.
pub fn model_toml(data: &[u8]) {
    let Some(t) = text(data) else { return };
    if let Ok(m) = model_from_toml_str(t, "fuzz.toml") {
        rewrite(&m);
    }
}

/// The model file in JSON, as [`model_toml`].
pub fn model_json(data: &[u8]) {
    let Some(t) = text(data) else { return };
    if let Ok(m) = model_from_json_str(t, "fuzz.json") {
        rewrite(&m);
    }
}

fn rewrite(m: &planecal_core::Model) {
    let toml = model_to_toml_string(m).expect("a loaded model writes");
    model_from_toml_str(&toml, "back.toml")
        .unwrap_or_else(|e| panic!("a written TOML model does not load: {e}\n{toml}"));
    let json = model_to_json_string(m).expect("a loaded model writes");
    model_from_json_str(&json, "back.json")
        .unwrap_or_else(|e| panic!("a written JSON model does not load: {e}\n{json}"));
}

/// The scenario file (parsing and its checks; no study is run).
pub fn scenario_toml(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let _ = Scenario::from_toml(t, Path::new("fuzz.toml"));
}

/// The URDF loader, for the chain from the first to the last `<link name=…>` of the text (and
/// `world` → `l3`, the hand-written test arm); a chain that loads is exported.
pub fn urdf(data: &[u8]) {
    let Some(t) = text(data) else { return };
    let names: Vec<&str> =
        t.match_indices("<link name=\"").filter_map(|(at, m)| t[at + m.len()..].split('"').next()).collect();
    let mut chains = vec![("world", "l3")];
    if let (Some(first), Some(last)) = (names.first(), names.last()) {
        chains.push((first, last));
    }
    for (base, tip) in chains {
        if let Ok(m) = urdf_from_str(t, "fuzz.urdf", base, tip, [0.0, 0.0, 0.05]) {
            let _ = export_urdf(&m, t, "fuzz.urdf", base, tip);
        }
    }
}
