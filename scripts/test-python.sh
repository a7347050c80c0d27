#!/usr/bin/env bash
# Builds the Python package `mergeplan` (crates/mergeplan-py) as a wheel, installs it into a
# virtual environment and runs its tests: `cargo test --workspace` never compiles the bindings (they sit behind the
# crate's `python` feature), so this script is what checks them.
#
#   scripts/test-python.sh            # venv in .venv-py, cargo's usual target directory
#   VENV=/tmp/v scripts/test-python.sh -k planner   # arguments go to pytest
#
# The tests that compare with the command itself use MERGEPLAN_BIN, or the debug binary that
# `cargo test --workspace` leaves in target/ (the README's test command runs that first).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [[ -z "${MERGEPLAN_BIN:-}" && -x "$root/target/debug/mergeplan" ]]; then
    export MERGEPLAN_BIN="$root/target/debug/mergeplan"
fi
venv="${VENV:-$root/.venv-py}"
python="${PYTHON:-python3}"
start=$(date +%s)

if [[ ! -x "$venv/bin/python" ]]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "maturin>=1.9.4,<2" numpy gymnasium pytest pandas

# The bindings are linted here, where a Python interpreter is at hand. Then maturin builds
# the wheel (with the `python` feature, pyproject.toml) that `pip install ./crates/mergeplan-py`
# would build, and the tests run on that wheel installed, as a user gets it.
cd "$root/crates/mergeplan-py"
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" cargo clippy -p mergeplan-py --features python --all-targets -- -D warnings
wheels="${WHEELS:-$root/target/wheels}"
rm -f "$wheels"/mergeplan-*.whl
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" "$venv/bin/maturin" build --release --quiet --out "$wheels"
wheel=$(ls "$wheels"/mergeplan-*.whl)
echo "test-python: built $(basename "$wheel") ($(du -k "$wheel" | cut -f1) kB)"
"$venv/bin/python" -m pip install --quiet --force-reinstall --no-deps "$wheel"
# A development build (maturin develop) leaves the extension in the source tree, where it
# would shadow the wheel's for an import from this directory.
rm -f python/mergeplan/_core*.so
"$venv/bin/python" -m pytest -q tests "$@"
echo "test-python: $(($(date +%s) - start)) s"
