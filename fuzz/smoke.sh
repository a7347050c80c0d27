#!/usr/bin/env bash
# Short fuzz smoke run for CI: each cargo-fuzz target for FUZZ_SECONDS (default 20) s,
# starting from the committed seeds. Exits 0 with a message when cargo-fuzz is not
# installed (it is optional: the fuzz cores also run as proptest properties in the
# ordinary test suite). cargo-fuzz needs nightly compiler flags; RUSTC_BOOTSTRAP=1 lets
# the stable toolchain accept them. `-s none`: the crates have no unsafe code, so the
# address sanitizer would only slow the run down. Exit status: non-zero on a crash, with
# the crashing input in fuzz/artifacts/<target>/.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz/smoke.sh: cargo-fuzz not installed, skipping (cargo install cargo-fuzz --locked)"
    exit 0
fi
secs="${FUZZ_SECONDS:-20}"
export RUSTC_BOOTSTRAP=1
root="$PWD"
for target in config_parse model_step; do
    dict=()
    if [ -f "fuzz/$target.dict" ]; then
        dict=("-dict=$root/fuzz/$target.dict")
    fi
    mkdir -p "fuzz/corpus/$target"
    echo "fuzz/smoke.sh: $target for ${secs} s"
    log="$(mktemp)"
    set +e
    cargo fuzz run -s none "$target" "$root/fuzz/corpus/$target" "$root/fuzz/seeds/$target" \
        -- -max_total_time="$secs" -print_final_stats=1 "${dict[@]}" >"$log" 2>&1
    rc=$?
    set -e
    grep -E '^(stat::number_of_executed_units|Done)' "$log" || true
    if [ "$rc" -ne 0 ]; then
        tail -n 60 "$log"
        echo "fuzz/smoke.sh: $target FAILED (exit $rc); input in fuzz/artifacts/$target/"
        exit "$rc"
    fi
    rm -f "$log"
done
echo "fuzz/smoke.sh: no crash"
