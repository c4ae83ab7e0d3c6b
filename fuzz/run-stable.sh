#!/usr/bin/env bash
# Coverage-guided fuzzing on a stable toolchain: every target as a plain libFuzzer binary
# (libfuzzer-sys builds libFuzzer from source), mirrorvis and the targets instrumented with
# rustc's stable SanitizerCoverage flags through ./instrument-rustc. No nightly, no cargo-fuzz.
#
#   fuzz/run-stable.sh [SECONDS_PER_TARGET] [TARGET...]     (default 20 s, every target)
#
# Each target starts from its corpus, fuzz/corpus/<target>/ (kept in the repository: the inputs
# earlier runs found that reach new code), and adds what it finds there. A panic, a crash, an
# input that runs past -timeout or allocates past -rss_limit_mb stops the run with a
# non-zero exit and leaves the input as fuzz/artifacts/<target>/crash-* (or timeout-*, oom-*).
# The build shares ../target with `cargo test`: only mirrorvis and the targets are compiled
# again, with coverage counters; every dependency is reused.
set -euo pipefail
cd "$(dirname "$0")"
seconds="${1:-20}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(manifest_parse obj_load database_decode database_structured beam_patch_math tolerances_parse snapshot_spec_parse stats_json_camera)
fi
export CARGO_TARGET_DIR="$PWD/../target"
export RUSTC_WRAPPER="$PWD/instrument-rustc"
cargo build --locked --bins --features mirrorvis/coverage-instrumented
for target in "${targets[@]}"; do
    mkdir -p "corpus/$target" "artifacts/$target"
    echo "fuzzing $target for ${seconds} s (corpus: fuzz/corpus/$target, $(ls "corpus/$target" | wc -l) inputs)"
    log="artifacts/$target/last-run.log"
    rc=0
    "$CARGO_TARGET_DIR/debug/$target" "corpus/$target" \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
        -artifact_prefix="artifacts/$target/" -print_final_stats=1 >"$log" 2>&1 || rc=$?
    grep -E '^#[0-9]+[[:space:]]+(INITED|DONE)|^stat::(number_of_executed_units|new_units_added|peak_rss_mb)' "$log" || true
    if [ "$rc" -ne 0 ]; then
        tail -n 60 "$log"
        echo "fuzz target $target failed (exit $rc): the input is in fuzz/artifacts/$target/"
        exit 1
    fi
done
