#!/usr/bin/env bash
# What the design step and the feedback add to a run: `hawkmoth scenario` of Model 2 on the time-periodic
# model (its hover designed, then flown closed loop under the beat-map servo) against `hawkmoth simulate` of
# the same vehicle for the same time, open loop; whole processes timed in CPU seconds, alternating, 7 pairs;
# prints the medians and their ratio. Both write one sample in 10⁵ (else CSV formatting is what is timed).
# Usage: bench/closed_loop.sh [DURATION]
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${1:-5}"
cargo build --release -q -p hawkmoth-service --bins
. bench/cpu.sh
hawkmoth=target/release/hawkmoth
declare -a closed open
for i in 1 2 3 4 5 6 7; do
  closed+=("$(cpu "$hawkmoth" scenario --model m2 --fidelity periodic --duration "$duration" --decimate 100000)")
  open+=("$(cpu "$hawkmoth" simulate --model m2 --fidelity periodic --duration "$duration" --decimate 100000)")
done
mc=$(median "${closed[@]}"); mo=$(median "${open[@]}")
awk -v c="$mc" -v o="$mo" -v d="$duration" 'BEGIN {
  printf "CPU of a %s s run of Model 2, periodic (median of 7 whole processes each):\n", d
  printf "  closed loop (hawkmoth scenario, design included)   %.1f ms\n", 1e3 * c
  printf "  open loop (hawkmoth simulate)                      %.1f ms   closed / open = %.2f\n", 1e3 * o, c / o
}'
