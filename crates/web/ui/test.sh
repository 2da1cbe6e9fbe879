#!/usr/bin/env bash
# The page's end-to-end tests in a real browser: installs Debian's Chromium
# (and Node.js/npm) when missing, playwright-core from the lock file, builds
# the release binary and runs e2e.mjs (screenshots go to a temporary folder;
# TRACTIVE_SCREENSHOTS=docs bash crates/web/ui/test.sh refreshes docs/screenshots/).
set -euo pipefail
cd "$(dirname "$0")"
root=$(cd ../../.. && pwd)

as_root() { if [ "$(id -u)" = 0 ]; then "$@"; else sudo "$@"; fi; }
need=()
command -v chromium >/dev/null || need+=(chromium)
command -v node >/dev/null || need+=(nodejs)
command -v npm >/dev/null || need+=(npm)
if [ ${#need[@]} -gt 0 ]; then
  echo "installing ${need[*]} from Debian"
  as_root apt-get update -qq
  as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
fi
npm ci --no-audit --no-fund --loglevel=error
(cd "$root" && cargo build --release --locked -q -p tractive-cli)
TRACTIVE_BIN="$root/target/release/tractive" node e2e.mjs
