#!/usr/bin/env bash
# The Python package's tests: a venv (.venv-py at the repository root, made
# once), the package built into it by maturin, the CLI it is compared with,
# then pytest. Run from anywhere: bash crates/py/test.sh
#
# One build: the extension is a member of the cargo workspace and builds into
# the workspace's target/, so it reuses the release build of every crate it
# shares with the CLI (core, io, studies and their dependencies).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${TRACTIVE_PY_VENV:-$root/.venv-py}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "maturin>=1.9,<2" numpy pandas pytest matplotlib "dask[distributed]" mypy
cd "$root"
cargo build --release --locked --quiet -p tractive-cli
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" \
    "$venv/bin/maturin" develop --release --locked --quiet
"$venv/bin/python" -m pytest -q "$here/tests"
