#!/usr/bin/env bash
# One vehicle, whole process: `hawkmoth simulate` of 200 s of periodic Model 1 (100 RK4 steps per beat, from
# the averaged hover trim) beside the same run in C (bench/native, the field reduced per phase and as written
# from the equations), each process timed in CPU seconds, alternating, 7 times; prints the medians per
# simulated second and their ratios. Usage: bench/native.sh [DURATION]
set -euo pipefail
cd "$(dirname "$0")/.."
duration="${1:-200}"
cargo build --release -q -p hawkmoth-service -p hawkmoth-native-bench --bins
hawkmoth=target/release/hawkmoth
c=target/release/c-model1
. bench/cpu.sh
declare -a ours reduced plain
for i in 1 2 3 4 5 6 7; do
  ours+=("$(cpu "$hawkmoth" simulate --model m1 --duration "$duration" --decimate 100000000)")
  reduced+=("$(cpu "$c" --duration "$duration" --field reduced)")
  plain+=("$(cpu "$c" --duration "$duration" --field plain)")
done
mo=$(median "${ours[@]}"); mr=$(median "${reduced[@]}"); mp=$(median "${plain[@]}")
awk -v o="$mo" -v r="$mr" -v p="$mp" -v d="$duration" 'BEGIN {
  printf "CPU per simulated second (median of 7 whole processes, %s s each):\n", d
  printf "  hawkmoth simulate   %.3f ms\n", 1e3 * o / d
  printf "  C, reduced field    %.3f ms   hawkmoth / C = %.2f\n", 1e3 * r / d, o / r
  printf "  C, plain field      %.3f ms   hawkmoth / C = %.2f\n", 1e3 * p / d, o / p
}'
