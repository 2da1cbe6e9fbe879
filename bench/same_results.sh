#!/usr/bin/env bash
# Are two builds' results the same, byte for byte? Every bundled scenario,
# and every vehicle preset on every bundled cycle (quasi-static, and dynamic
# for the presets with a physical machine): each run's summary.json and
# timeseries.csv from BASE and NEW compared. For refactors that must not
# change a number.
#
#   bash bench/same_results.sh /tmp/base/tractive target/release/tractive
set -euo pipefail
base=$(realpath "${1:?the tractive binary of the base build}")
new=$(realpath "${2:?the tractive binary of the new build}")
cd "$(dirname "$0")/.."
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
presets=$("$new" vehicles list | tail -n +2 | awk '{print $1}')
cycles=$("$new" cycles list | tail -n +2 | awk '{print $1}')
differ=0
runs=0
compare() { # label, then the run's arguments
  local label=$1; shift
  for which in base new; do
    local bin=$base; [ "$which" = new ] && bin=$new
    rm -rf "$work/$which"
    "$bin" run "$@" --out "$work/$which" >/dev/null 2>"$work/$which.err" || echo "failed" > "$work/$which.failed"
  done
  runs=$((runs + 1))
  for f in summary.json timeseries.csv; do
    if ! cmp -s "$work/base/$f" "$work/new/$f"; then
      echo "DIFFERS: $label: $f"
      differ=$((differ + 1))
    fi
  done
  rm -f "$work"/*.failed
}
for s in data/scenarios/*.toml; do
  compare "$s" "$s"
done
for p in $presets; do
  machine=$("$new" vehicles show "$p" | grep -c '^\[machine' || true)
  for c in $cycles; do
    compare "$p on $c" --vehicle "$p" --cycle "$c"
    if [ "$machine" -gt 0 ]; then
      compare "$p on $c, dynamic" --vehicle "$p" --cycle "$c" --mode dynamic
    fi
  done
done
echo "$runs runs compared, $differ files differ"
[ "$differ" -eq 0 ]
