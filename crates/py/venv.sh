# Sourced by test.sh and dist_test.sh: the venv the Python checks use
# (.venv-py at the repository root, made once, or $TRACTIVE_PY_VENV) with
# the build backend and the test dependencies. Sets $root, $venv.
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
venv="${TRACTIVE_PY_VENV:-$root/.venv-py}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet "maturin>=1.9,<2" ziglang numpy pandas pytest matplotlib "dask[distributed]" mypy
