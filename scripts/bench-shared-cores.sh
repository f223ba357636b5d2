#!/bin/bash
# Two solves sharing the cores: per round and per build, one solve of the paper grid at
# delta = 1 (policy iteration) alone, then two at once; prints the solve seconds of each
# (from solve.json). The builds alternate within a round.
# Usage: scripts/bench-shared-cores.sh ROUNDS SUAV [SUAV ...]
set -euo pipefail
rounds=$1; shift
here=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
sec() { python3 -c 'import json, sys; print(round(json.load(open(sys.argv[1]))["seconds"], 3))' "$1/solve.json"; }
solve() { "$1" solve --config "$here/configs/paper.toml" --delta 1 --out "$2" -q >/dev/null 2>&1; }
for r in $(seq 1 "$rounds"); do
  for b in "$@"; do
    rm -rf "$tmp"/a "$tmp"/p1 "$tmp"/p2
    solve "$b" "$tmp/a"
    solve "$b" "$tmp/p1" & solve "$b" "$tmp/p2" & wait
    echo "round $r $b load $(cut -d' ' -f1 /proc/loadavg): alone $(sec "$tmp/a") s | two at once $(sec "$tmp/p1") $(sec "$tmp/p2") s"
  done
done
