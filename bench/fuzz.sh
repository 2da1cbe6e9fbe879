#!/usr/bin/env bash
# The long fuzzing run: every target of crates/fuzz under libFuzzer
# (cargo-fuzz, nightly toolchain), SECONDS each (default 600), two at a time
# on the two cores, starting from fuzz/corpus (seeded from the bundled data)
# and leaving it minimised there, so the next run continues where this one
# stopped. A crash is saved in fuzz/artifacts/TARGET/; minimise it
# (`cargo +nightly fuzz tmin TARGET FILE`), fix it, and commit the
# minimised input under fuzz/regressions/TARGET/ (the tests replay it).
#
#   bash bench/fuzz.sh            # 10 minutes per target
#   SECONDS_PER_TARGET=30 bash bench/fuzz.sh
#   FUZZ_TARGETS="cycle log" bash bench/fuzz.sh   # some targets only
#   FUZZ_SCRATCH=1 bash bench/fuzz.sh   # on a copy of the corpora (CI: the tree stays as committed)
set -euo pipefail
cd "$(dirname "$0")/.."
corpus=fuzz/corpus
if [ -n "${FUZZ_SCRATCH:-}" ]; then
  corpus=$(mktemp -d)
  trap 'rm -rf "$corpus"' EXIT
  cp -r fuzz/corpus/. "$corpus"
fi
export corpus
per=${SECONDS_PER_TARGET:-600}
jobs=${FUZZ_JOBS:-2}
command -v cargo-fuzz >/dev/null || cargo install cargo-fuzz --locked
cargo run -q -p tractive-fuzz --example seeds -- "$corpus"
targets=${FUZZ_TARGETS:-$(grep -o '^name = "[a-z_]*"' fuzz/Cargo.toml | sed 's/name = "\(.*\)"/\1/' | grep -v tractive)}
cargo +nightly fuzz build -O
log=fuzz/last-run.txt
: > "$log"
run() {
  local t=$1
  mkdir -p "fuzz/artifacts/$t"
  # -rss_limit_mb: an input must not take the process past 2 GB;
  # -timeout: nor take more than 10 s.
  if cargo +nightly fuzz run -O "$t" "$corpus/$t" -- \
      -max_total_time="$per" -rss_limit_mb=2048 -timeout=10 -print_final_stats=1 \
      >"fuzz/artifacts/$t/log.txt" 2>&1; then
    echo "$t: ok, $(grep -o 'stat::number_of_executed_units: [0-9]*' "fuzz/artifacts/$t/log.txt" | grep -o '[0-9]*$') runs in ${per} s" >> "$log"
  else
    echo "$t: FAILED, see fuzz/artifacts/$t/" >> "$log"
  fi
}
export -f run; export per log
printf '%s\n' $targets | xargs -P "$jobs" -I{} bash -c 'run {}'
# Keep the corpora small: only the inputs that add coverage.
if [ -z "${FUZZ_SCRATCH:-}" ]; then
  for t in $targets; do
    cargo +nightly fuzz cmin -O "$t" "fuzz/corpus/$t" >/dev/null 2>&1 || true
  done
fi
cat "$log"
! grep -q FAILED "$log"
