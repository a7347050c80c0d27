#!/usr/bin/env bash
# Reproducibility check on real trials (the reproducibility standard: bit-for-bit whatever the thread count): the same experiment at 1 and 2
# threads, killed with SIGKILL and resumed (taking over the killed run's lock), and run as 3
# shards merged must give the same trials.csv (sorted, planning-time columns aside) and
# summary.json (wall time and planning times aside: both are wall-clock measurements).
# Usage: scripts/check-reproducibility.sh [TRIALS]
set -euo pipefail
cd "$(dirname "$0")/.."
trials="${1:-40}"
cargo build --release --bin mergeplan
bin="${CARGO_TARGET_DIR:-target}/release/mergeplan"
work="$(mktemp -d)"
run() { "$bin" experiment --trials "$trials" --no-progress --no-plots "$@" >/dev/null; }
run --threads 1 --out "$work/t1"
run --threads 2 --out "$work/t2"
python3 scripts/compare_runs.py "$work/t1" "$work/t2"
for k in 1 2 3; do run --shard "$k/3" --out "$work/s$k"; done
"$bin" merge "$work/s1" "$work/s2" "$work/s3" --out "$work/merged" >/dev/null
python3 scripts/compare_runs.py "$work/t2" "$work/merged"
# The binary itself in the background (not the shell function), so that $! is its pid.
"$bin" experiment --trials "$trials" --no-progress --no-plots --out "$work/killed" >/dev/null &
pid=$!
# Kill once roughly half the trials are in (5 strategies x trials rows).
rows_in() { if [ -f "$1" ]; then wc -l < "$1"; else echo 0; fi; }
while [ "$(rows_in "$work/killed/trials.csv")" -lt $((5 * trials / 2)) ]; do sleep 0.05; done
kill -9 "$pid"; wait "$pid" 2>/dev/null || true
echo "rows when killed: $(($(wc -l < "$work/killed/trials.csv") - 1)) of $((5 * trials))"
# The killed run's lock file stays behind, naming it; --resume takes it over (one stderr line)
# and removes it when done.
grep -qx "pid $pid" "$work/killed/mergeplan.lock"
note="$("$bin" experiment --trials "$trials" --no-progress --no-plots --out "$work/killed" \
  --resume 2>&1 >/dev/null)"
grep -q "taking over the stale lock .* of pid $pid" <<<"$note"
[ ! -e "$work/killed/mergeplan.lock" ]
python3 scripts/compare_runs.py "$work/t2" "$work/killed"
rm -rf "$work"
