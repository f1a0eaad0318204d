//! cargo fuzz target: `entries::urdf` (see fuzz/entries.rs and scripts/fuzz.sh).
#![no_main]

// Each target calls one of the shared entries.
#[allow(dead_code)]
#[path = "../entries.rs"]
mod entries;

libfuzzer_sys::fuzz_target!(|data: &[u8]| entries::urdf(data));
