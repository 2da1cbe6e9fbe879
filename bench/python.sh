#!/usr/bin/env bash
# The Python package against the Rust engine and FASTSim 3.1.0: a venv
# (.venv-bench-py, made once) with maturin, numpy and fastsim, tractive built
# into it, then bench/python_overhead.py (arguments go to it: --rounds N).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=.venv-bench-py
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "maturin>=1.5,<2" numpy fastsim==3.1.0
cargo build --release --locked -q
(cd crates/py && VIRTUAL_ENV="$PWD/../../$venv" PATH="$PWD/../../$venv/bin:$PATH" \
    CARGO_TARGET_DIR="$PWD/../../target/py" maturin develop --release --locked --quiet)
exec "$venv/bin/python" bench/python_overhead.py "$@"
