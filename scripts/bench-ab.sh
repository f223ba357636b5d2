#!/bin/bash
# Alternated A/B of the fast Jacobi sweep: `suav bench --sweep-only --json --quick` of a
# baseline binary and of a new one, N times each, one after the other; prints per run the
# baseline's fast sweep [ms] and the new build's default, stored and separable sweeps [ms],
# its ns per state and whether its default sweep equals the stored one to the bit.
# Usage: scripts/bench-ab.sh BASE_SUAV NEW_SUAV [N=5]
set -euo pipefail
base=$1; new=$2; n=${3:-5}
for r in $(seq 1 "$n"); do
  b=$("$base" bench --sweep-only --json --quick 2>/dev/null |
    python3 -c 'import json,sys; d=json.load(sys.stdin)["sweep"]; print(f"{d[\"fast_s\"]*1e3:.2f}")')
  x=$("$new" bench --sweep-only --json --quick 2>/dev/null |
    python3 -c 'import json,sys; d=json.load(sys.stdin)["sweep"]; print(f"{d[\"fast_s\"]*1e3:.2f} {d[\"stored_s\"]*1e3:.2f} {d[\"separable_s\"]*1e3:.2f} {d[\"fast_ns_per_state\"]:.1f} {d[\"fast_same_bits_as_stored\"]}")')
  echo "run $r load $(cut -d' ' -f1 /proc/loadavg): base fast_ms $b | new fast_ms stored_ms separable_ms ns_per_state same_bits $x"
done
