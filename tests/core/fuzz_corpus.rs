//! The fuzz corpus and every crash the fuzzer found, replayed as plain tests: each file under
//! `fuzz/corpus/<target>/` and `fuzz/artifacts/<target>/` goes through the entry its target
//! fuzzes (`fuzz/entries.rs`, the same code), which must return without a panic. The fuzzing
//! itself is `scripts/fuzz.sh` (nightly features, not in CI).

#[path = "../../fuzz/entries.rs"]
mod entries;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Longest time one input may take: far above what any seed needs (milliseconds), so only a hang
/// or a quadratic blow-up fails it.
const PER_INPUT: Duration = Duration::from_secs(10);

fn fuzz_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz")
}

/// Every file of `fuzz/corpus/<target>` and `fuzz/artifacts/<target>`; the corpus must not be empty.
fn inputs(target: &str) -> Vec<PathBuf> {
    let mut files = vec![];
    for kind in ["corpus", "artifacts"] {
        if let Ok(dir) = std::fs::read_dir(fuzz_dir().join(kind).join(target)) {
            files.extend(dir.map(|e| e.unwrap().path()).filter(|p| p.is_file()));
        }
    }
    files.sort();
    assert!(!files.is_empty(), "no inputs for fuzz target `{target}` under {}", fuzz_dir().display());
    files
}

fn replay(target: &str, entry: fn(&[u8])) {
    for path in inputs(target) {
        let data = std::fs::read(&path).unwrap();
        let t0 = Instant::now();
        let outcome = std::panic::catch_unwind(|| entry(&data));
        assert!(outcome.is_ok(), "fuzz target `{target}` panics on {}", path.display());
        assert!(t0.elapsed() < PER_INPUT, "fuzz target `{target}` took {:?} on {}", t0.elapsed(), path.display());
    }
}

#[test]
fn csv_logs() {
    replay("csv_logs", entries::csv_logs);
}

#[test]
fn planes_toml() {
    replay("planes_toml", entries::planes_toml);
}

#[test]
fn model_toml() {
    replay("model_toml", entries::model_toml);
}

#[test]
fn model_json() {
    replay("model_json", entries::model_json);
}

#[test]
fn scenario_toml() {
    replay("scenario_toml", entries::scenario_toml);
}

#[test]
fn urdf() {
    replay("urdf", entries::urdf);
}
