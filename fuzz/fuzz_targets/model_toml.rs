//! cargo fuzz target: `entries::model_toml` (see fuzz/entries.rs and scripts/fuzz.sh).
#![no_main]

#[path = "../entries.rs"]
mod entries;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entries::model_toml(data));
