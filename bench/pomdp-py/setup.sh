#!/usr/bin/env bash
# Creates the Python environment of the pomdp-py side-by-side benchmark: a venv at the
# repository root (.venv-pomdp-py, git-ignored) holding pomdp-py 1.3.5.1, the version whose
# rules bench/pomdp-py/README.md describes. Run from anywhere; rerunning it is harmless.
# VENV=/some/dir overrides the location.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/../.." && pwd)
venv=${VENV:-$root/.venv-pomdp-py}
python=${PYTHON:-python3}
if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet "pomdp-py==1.3.5.1"
"$venv/bin/python" -c 'import pomdp_py; from pomdp_py.problems.tiger import tiger_problem; from pomdp_py.problems.rocksample import rocksample_problem' \
    || { echo "pomdp-py installed but does not import" >&2; exit 1; }
echo "ready: $venv/bin/python bench/pomdp-py/pomdp_py_bench.py --help"
