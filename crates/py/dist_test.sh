#!/usr/bin/env bash
# The Python package as a user gets it. The source distribution is built,
# and from it alone, offline, pip builds the wheel through maturin's PEP 517
# backend exactly as `pip install tractive-*.tar.gz` does (cargo offline,
# from the crates already fetched for this workspace): a manylinux2014
# wheel (glibc 2.17: RHEL 7/8, Ubuntu 18.04 and later; linked with zig,
# from PyPI's ziglang). The wheel is installed into a fresh venv with no
# package index and every example is run. Both carry the licences. The
# wheel and the sdist are left in target/dist/ for
#   TRACTIVE_PY_WHEEL=target/dist/tractive-*.whl bash crates/py/test.sh
# (pytest on that very wheel; .ci/run does so): one build of the extension.
#   bash crates/py/dist_test.sh
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
source "$here/venv.sh"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$root"
dist="$root/target/dist"
rm -rf "$dist"
mkdir -p "$dist"
version=$(cargo metadata --no-deps --format-version 1 --locked \
    | "$venv/bin/python" -c 'import json,sys; print(next(p["version"] for p in json.load(sys.stdin)["packages"] if p["name"] == "tractive-py"))')

"$venv/bin/maturin" sdist --out "$dist" >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
sdist=$(ls "$dist"/tractive-*.tar.gz)
# What the fresh venvs may install: a local wheelhouse (from pip's cache
# when it has them), no index.
"$venv/bin/pip" download --quiet --dest "$work/wheels" "maturin>=1.9,<2" ziglang numpy pandas matplotlib

# The wheel from the sdist alone (no --locked: the sdist's lock file is the
# workspace's, which names members the sdist leaves out; cargo trims it
# offline, with every version as locked). Its own build directory, emptied first:
# cargo would take the workspace's artifacts as fresh, and the sdist's
# files carry the archive's fixed time stamps, older than an earlier
# build's artifacts.
python3 -m venv "$work/build"
"$work/build/bin/pip" install --quiet --no-index --find-links "$work/wheels" maturin ziglang
rm -rf "$root/target/sdist"
CARGO_NET_OFFLINE=true CARGO_TARGET_DIR="$root/target/sdist" PATH="$work/build/bin:$PATH" \
    MATURIN_PEP517_ARGS="--zig --compatibility manylinux2014" \
    "$work/build/bin/pip" wheel --quiet --no-deps --no-build-isolation --no-index \
    --wheel-dir "$dist" "$sdist" >"$work/build.log" 2>&1 || { cat "$work/build.log"; exit 1; }
wheel=$(ls "$dist"/tractive-*.whl)
in_wheel=$("$venv/bin/python" -m zipfile -l "$wheel")
in_sdist=$(tar tzf "$sdist")
for f in LICENSE-MIT LICENSE-APACHE NOTICE; do
    grep -q "dist-info/licenses/$f " <<<"$in_wheel" || { echo "the wheel lacks $f"; exit 1; }
    grep -qx "tractive-$version/$f" <<<"$in_sdist" || { echo "the sdist lacks $f"; exit 1; }
done
case "$wheel" in *manylinux2014_x86_64*) ;; *) echo "not a manylinux2014 wheel: $wheel"; exit 1 ;; esac
echo "sdist built, and from it offline the wheel: $(basename "$sdist"), $(basename "$wheel"), licences in both"

python3 -m venv "$work/fresh"
"$work/fresh/bin/pip" install --quiet --no-cache-dir --no-index --find-links "$work/wheels" "$wheel" pandas matplotlib
mkdir -p "$work/figures"
# From the repository root: the examples name its data by relative path.
(cd "$root" && TRACTIVE_EXAMPLE_OUT="$work/figures" MPLBACKEND=Agg \
    "$work/fresh/bin/python" - "$here/examples" "$version" <<'PY'
import pathlib, runpy, sys
import tractive
assert tractive.__version__ == sys.argv[2], (tractive.__version__, sys.argv[2])
for example in sorted(pathlib.Path(sys.argv[1]).glob("*.py")):
    runpy.run_path(str(example), run_name="__main__")
    print(f"ran {example.name}")
PY
) >"$work/fresh.log" || { cat "$work/fresh.log"; echo "the examples failed"; exit 1; }
echo "the wheel installed offline into a fresh venv, version $version, $(grep -c '^ran ' "$work/fresh.log") examples ran"
echo "left in target/dist: $(basename "$sdist"), $(basename "$wheel")"
