#!/usr/bin/env bash
# The Python package's tests: a venv (.venv-py, crates/py/venv.sh), the
# package in it, the CLI it is compared with, then pytest. Run from
# anywhere: bash crates/py/test.sh
#
# The package: the wheel $TRACTIVE_PY_WHEEL names when set (CI tests the
# very wheel crates/py/dist_test.sh built from the sdist: one build of the
# extension for every Python check), else built into the venv by `maturin
# develop`, which as a member of the cargo workspace reuses the release
# build of every crate it shares with the CLI.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/venv.sh"
cd "$root"
cargo build --release --locked --quiet -p tractive-cli
if [ -n "${TRACTIVE_PY_WHEEL+set}" ]; then
    [ -f "$TRACTIVE_PY_WHEEL" ] || { echo "TRACTIVE_PY_WHEEL: no wheel at '$TRACTIVE_PY_WHEEL'"; exit 1; }
    "$venv/bin/pip" install --quiet --force-reinstall --no-deps --no-index "$TRACTIVE_PY_WHEEL"
else
    VIRTUAL_ENV="$venv" PATH="$venv/bin:$PATH" \
        "$venv/bin/maturin" develop --release --locked --quiet
fi
"$venv/bin/python" -m pytest -q "$here/tests"
