#!/usr/bin/env bash
# The core's criterion benchmarks of this checkout beside those of another revision, run in alternation
# (REV, here, REV, here, ...) so that both sides see the same machine: this 2-core machine's speed moves by
# up to 2x within an hour, and a baseline saved earlier is not a ratio. Prints each benchmark's median time
# on both sides (the median of the rounds' criterion estimates) and their ratio.
# Usage: bench/against.sh REV [ROUNDS] [REGEX...]   (default: 3 rounds, the stepper and design benchmarks)
set -euo pipefail
cd "$(dirname "$0")/.."
rev="${1:?usage: bench/against.sh REV [ROUNDS] [REGEX...]}"
rounds="${2:-3}"
shift $(( $# >= 2 ? 2 : 1 ))
filters=("$@")
if [ ${#filters[@]} -eq 0 ]; then
  filters=('^simulate/m1_periodic_1s_100_steps_per_beat$' '^simulate/m2_periodic_1s_100_steps_per_beat$'
    '^periodic/m1_any_stepper_1s_100_steps_per_beat$' '^control/scenario_m1_periodic_5s_100_steps_per_beat$'
    '^hover/lift_peak_m2$' '^hover/design_hover_m2$' '^hover/exact_trim_m2_100_steps_per_beat$'
    '^hover/fly_m2_beat_map_5s$')
fi
work="${TMPDIR:-/tmp}/hawkmoth-against-$(git rev-parse --short "$rev")"
[ -d "$work" ] || git worktree add -f --detach "$work" "$rev" >/dev/null
build() { # the core bench binary of the checkout $1, built into $2
  (cd "$1" && CARGO_TARGET_DIR="$2" cargo bench -p hawkmoth --bench core --no-run --message-format=json 2>/dev/null) |
    python3 -c 'import json, sys
for line in sys.stdin:
    m = json.loads(line)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "core" and m.get("executable"):
        print(m["executable"])'
}
theirs=$(build "$work" "$work/target" | tail -1)
ours=$(build "$PWD" "$PWD/target" | tail -1)
one() { # median estimate (s) of benchmark $2 by binary $1
  "$1" --bench --measurement-time 2 --warm-up-time 1 --sample-size 20 "$2" 2>/dev/null | python3 -c 'import re, sys
unit = {"ps": 1e-12, "ns": 1e-9, "µs": 1e-6, "us": 1e-6, "ms": 1e-3, "s": 1.0}
for line in sys.stdin:
    m = re.search(r"time:\s+\[\S+ \S+ (\S+) (\S+)", line)
    if m:
        print(float(m.group(1)) * unit[m.group(2)])'
}
printf '%-55s %12s %12s %8s\n' "benchmark ($rounds rounds, alternating)" "$(git rev-parse --short "$rev")" "here" "here/rev"
for f in "${filters[@]}"; do
  a=(); b=()
  for _ in $(seq "$rounds"); do a+=("$(one "$theirs" "$f")"); b+=("$(one "$ours" "$f")"); done
  python3 -c 'import statistics, sys
n = int(sys.argv[2]); a = [float(v) for v in sys.argv[3:3 + n] if v]; b = [float(v) for v in sys.argv[3 + n:] if v]
# A benchmark one side does not have (added or renamed since) is shown as absent there.
ms = lambda v: f"{statistics.median(v) * 1e3:10.3f}ms" if v else "absent".rjust(12)
ratio = f"{statistics.median(b) / statistics.median(a):8.3f}" if a and b else "-".rjust(8)
print(f"{sys.argv[1]:55s} {ms(a)} {ms(b)} {ratio}")' "$f" "$rounds" "${a[@]}" "${b[@]}"
done
