#!/bin/bash
# Alternated A/B of the fast Jacobi sweep: `suav bench --sweep-only --json --quick` of a
# baseline binary and of a new one, N times each, one after the other; prints per run the
# baseline's fast sweep [ms] and the new build's default, stored and separable sweeps [ms],
# its ns per state and whether its default sweep equals the stored one to the bit.
# Usage: scripts/bench-ab.sh BASE_SUAV NEW_SUAV [N=5]
set -euo pipefail
base=$1; new=$2; n=${3:-5}
field() {
  python3 -c 'import json, sys
d = json.load(sys.stdin)["sweep"]
print(" ".join(str(d.get(k)) for k in sys.argv[1:]))' "$@"
}
for r in $(seq 1 "$n"); do
  b=$("$base" bench --sweep-only --json --quick 2>/dev/null | field fast_s)
  x=$("$new" bench --sweep-only --json --quick 2>/dev/null |
    field fast_s stored_s separable_s fast_ns_per_state fast_same_bits_as_stored)
  echo "run $r load $(cut -d' ' -f1 /proc/loadavg): base fast_s $b | new fast_s stored_s separable_s ns_per_state same_bits $x"
done
