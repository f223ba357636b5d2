#!/usr/bin/env bash
# Times the generated C controller of `suav export` on this machine: compiles PREFIX.c with
# a small benchmark (gcc/cc -std=c99 -O2) that calls PREFIX_decide (one hysteresis filter) on
# N states drawn uniformly (a fixed 64-bit LCG) from the box SOC [0.2, 0.8], M_FR [2, 9] g,
# P_FC [0, 300] W (inside G for every climb angle of the paper's parameters), motor power
# [0, 400] W and climb angle [-20, 20] deg (measurements outside the chain's range clamp to
# its outer cells), and prints the mean time per decision and the share of OK returns.
#
#   scripts/bench-c.sh EXPORT_DIR [PREFIX] [N]
set -euo pipefail
dir=${1:?usage: scripts/bench-c.sh EXPORT_DIR [PREFIX] [N]}
prefix=${2:-suav_policy}
n=${3:-200000}
[ -f "$dir/$prefix.c" ] || { echo "no $dir/$prefix.c (write it with suav export --format c)" >&2; exit 1; }
cc=${CC:-cc}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/bench.c" <<C
#define _POSIX_C_SOURCE 199309L
#include "$prefix.h"
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static unsigned long long s = 88172645463325252ull;
static float uni(float lo, float hi) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * (float)((s >> 40) & 0xFFFFFFu) / 16777216.0f;
}

int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 200000, k, ok = 0;
    float *v = malloc(sizeof(float) * 5u * (size_t)n);
    ${prefix}_filter_t f;
    struct timespec t0, t1;
    int8_t u = 0;
    long sum = 0;
    if (v == NULL) { return 2; }
    for (k = 0; k < n; ++k) {
        v[5 * k] = uni(0.2f, 0.8f); v[5 * k + 1] = uni(2.0f, 9.0f);
        v[5 * k + 2] = uni(0.0f, 300.0f); v[5 * k + 3] = uni(0.0f, 400.0f);
        v[5 * k + 4] = uni(-20.0f, 20.0f);
    }
    ${prefix}_filter_init(&f);
    clock_gettime(CLOCK_MONOTONIC, &t0);
    for (k = 0; k < n; ++k) {
        if (${prefix}_decide(&f, v + 5 * k, v + 5 * k + 3, &u) == 0) { ++ok; sum += u; }
    }
    clock_gettime(CLOCK_MONOTONIC, &t1);
    printf("%.1f ns per decision (%ld decisions, %.1f%% OK, checksum %ld)\n",
        ((double)(t1.tv_sec - t0.tv_sec) * 1e9 + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)n,
        n, 100.0 * (double)ok / (double)n, sum);
    free(v);
    return 0;
}
C
"$cc" -std=c99 -Wall -Wextra -Werror -pedantic -O2 -I "$dir" "$dir/$prefix.c" "$tmp/bench.c" -o "$tmp/bench" -lm
"$tmp/bench" "$n"
