#!/usr/bin/env bash
# Installs Eclipse SUMO 1.28.0 (the `sumo` and `netconvert` binaries) from PyPI into a venv at
# the repository root, `.venv-sumo` (git-ignored, about 530 MB), and links its SUMO_HOME to the
# fixed path `.venv-sumo/sumo-home`. Idempotent: run again, it only checks and prints the paths.
#
#   scripts/install-sumo.sh                 # install (or check) and print how to use it
#   export SUMO_HOME="$(scripts/install-sumo.sh --print-home)"
#
# The wheel's binaries find their bundled libraries through their RPATH
# ($ORIGIN/../../eclipse_sumo.libs), so no LD_LIBRARY_PATH is needed; they do link the system's
# libGL, libX11, libXext and libXrender even for the GUI-less `sumo`. Use `$SUMO_HOME/bin/sumo`
# rather than the venv's `bin/sumo`, which is a Python wrapper around the same binary.
set -euo pipefail
cd "$(dirname "$0")/.."
version="1.28.0"
venv=".venv-sumo"
python="${PYTHON:-python3}"

installed() {
  [ -x "$venv/bin/python" ] &&
    [ "$("$venv/bin/python" -c 'import importlib.metadata as m; print(m.version("eclipse-sumo"))' 2>/dev/null)" = "$version" ]
}

if ! installed; then
  [ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --no-cache-dir --disable-pip-version-check "eclipse-sumo==$version" >&2
fi
# SUMO_HOME as the wheel lays it out: <site-packages>/sumo, with bin/ and data/ inside.
site_home="$("$venv/bin/python" -c 'import sumo, os; print(os.path.dirname(sumo.__file__))')"
ln -sfn "$site_home" "$venv/sumo-home"
home="$(cd "$venv/sumo-home" && pwd)"
if [ "${1:-}" = "--print-home" ]; then
  echo "$home"
  exit 0
fi
if ldd "$home/bin/sumo" | grep -q "not found"; then
  echo "sumo is missing system libraries (on Debian: apt-get install libgl1 libx11-6 libxext6 libxrender1):" >&2
  ldd "$home/bin/sumo" | grep "not found" >&2
  exit 1
fi
# sed reads to the end: head would close the pipe early and, under pipefail, fail the script.
"$home/bin/sumo" --version | sed -n 1p >&2
echo "SUMO $version is installed. Use it with:" >&2
echo "  export SUMO_HOME=$home" >&2
echo "(binaries: \$SUMO_HOME/bin/sumo and \$SUMO_HOME/bin/netconvert)" >&2
