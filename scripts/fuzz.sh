#!/usr/bin/env bash
# The fuzz campaign (not in CI): runs every cargo-fuzz target of fuzz/ for SECONDS each and prints
# the executions libFuzzer counted. New inputs that raise coverage are added to fuzz/corpus/<target>
# (hundreds of files a minute: commit only the few small seeds worth keeping, the repository keeps
# tens of KB); a crash is written to fuzz/artifacts/<target>/ — fix it and commit the file:
# tests/core/fuzz_corpus.rs replays both directories in every `cargo test`.
#
#   cargo install cargo-fuzz          # once
#   scripts/fuzz.sh                   # 60 s per target
#   scripts/fuzz.sh 600 urdf          # 10 min, one target
#
# cargo fuzz needs nightly features; on a stable toolchain RUSTC_BOOTSTRAP=1 enables them.
set -euo pipefail
cd "$(dirname "$0")/../fuzz"
SECONDS_PER_TARGET="${1:-60}"
shift || true
TARGETS=("$@")
if [ ${#TARGETS[@]} -eq 0 ]; then
    TARGETS=(csv_logs planes_toml model_toml model_json scenario_toml urdf)
fi
TOOLCHAIN=()
if rustup toolchain list 2>/dev/null | grep -q '^nightly'; then
    TOOLCHAIN=(+nightly)
else
    export RUSTC_BOOTSTRAP=1
fi
# Inputs up to 64 KiB; one input may take 10 s before libFuzzer calls it a hang.
for t in "${TARGETS[@]}"; do
    mkdir -p "corpus/$t" "artifacts/$t"
    log="$(mktemp)"
    cargo "${TOOLCHAIN[@]}" fuzz run "$t" "corpus/$t" -- \
        -max_total_time="$SECONDS_PER_TARGET" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
        -artifact_prefix="artifacts/$t/" -print_final_stats=1 2>&1 | tee "$log" | grep -E "^#[0-9]+ +(DONE|INITED)|ERROR|panicked" || true
    execs="$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' || echo '?')"
    crashes="$(find "artifacts/$t" -type f | wc -l)"
    echo "$t: ${SECONDS_PER_TARGET} s, ${execs} executions, ${crashes} file(s) in artifacts/$t"
    rm -f "$log"
done
