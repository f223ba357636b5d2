#!/usr/bin/env bash
# Runs every fuzz target for SECONDS (default 60) on the stable toolchain, with a 2 GiB memory
# limit per run, and prints each target's executions and findings. Installs cargo-fuzz when
# missing. Inputs that crash land in fuzz/artifacts/<target>/; copy the ones worth keeping
# into fuzz/corpus/<target>/, which the regular test suite replays
# (crates/suav/tests/fuzz_corpus.rs). FUZZ_TARGETS="manifest checkpoint" runs only those.
set -euo pipefail
cd "$(dirname "$0")"
secs="${1:-60}"
command -v cargo-fuzz >/dev/null 2>&1 || cargo install cargo-fuzz --locked
targets=(${FUZZ_TARGETS:-config speed_csv elevation_csv power_trace gpx ulog chain_json solution sweep_spec manifest checkpoint_json checkpoint})
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "work/$t"
  echo "== $t ($secs s)"
  # the committed corpus seeds a scratch copy, so the run's own additions stay out of git
  cp -n "corpus/$t/"* "work/$t/" 2>/dev/null || true
  cargo fuzz run -s none "$t" "work/$t" -- -max_total_time="$secs" -rss_limit_mb=2048 \
    -print_final_stats=1 2>&1 | grep -E "stat::number_of_executed_units|stat::peak_rss_mb|SUMMARY|panicked|ERROR" || true
done
