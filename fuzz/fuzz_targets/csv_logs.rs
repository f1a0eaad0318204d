//! cargo fuzz target: `entries::csv_logs` (see fuzz/entries.rs and scripts/fuzz.sh).
#![no_main]

// Each target calls one of the shared entries.
#[allow(dead_code)]
#[path = "../entries.rs"]
mod entries;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entries::csv_logs(data));
