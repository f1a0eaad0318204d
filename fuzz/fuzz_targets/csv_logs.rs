//! cargo fuzz target: `entries::csv_logs` (see fuzz/entries.rs and scripts/fuzz.sh).
#![no_main]

#[path = "../entries.rs"]
mod entries;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entries::csv_logs(data));
