#!/usr/bin/env bash
# The Python package's tests: a venv (.venv-py at the repository root, made
# once), the package built into it by maturin, the CLI it is compared with,
# then pytest. Run from anywhere: bash crates/py/test.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
venv="${TRACTIVE_PY_VENV:-$root/.venv-py}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "maturin>=1.5,<2" numpy pandas pytest matplotlib "dask[distributed]"
cd "$here"
VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" CARGO_TARGET_DIR="$root/target/py" \
    "$venv/bin/maturin" develop --release --locked --quiet
cargo build --release --locked --quiet --manifest-path "$root/Cargo.toml" -p tractive-cli
"$venv/bin/python" -m pytest -q "$here/tests"
