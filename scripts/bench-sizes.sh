#!/usr/bin/env bash
# The horizon stage's time per texel and slice across map sizes: whether the sweep waits on
# main memory (its cost per texel would fall once the map's planes fit in the caches).
#
#   scripts/bench-sizes.sh [SIZES] [RUNS] [ARGS...]
#
# One synthetic RGB8 PNG normal map per size (`aomap-eval sample`, default sizes
# "512 1024 2048 4096"), RUNS runs each (default 7) of `aomap INPUT --method horizon
# --directions 16 -o OUT.png --overwrite -q --json ARGS...`; prints per size the median of
# `ms.stages.horizon` divided by texels × 16 slices, the least, and the planes' size at 14
# bytes per texel (docs/horizon.md, "Planes"). AOMAP=/path/to/aomap measures another build.
set -euo pipefail
sizes=${1:-512 1024 2048 4096}
runs=${2:-7}
shift $(($# < 2 ? $# : 2))
# shellcheck source=bench-prelude.sh
source "$(dirname "$0")/bench-prelude.sh"

echo "| size | horizon stage per texel and slice (median) | least | planes |"
echo "| ---: | ---: | ---: | ---: |"
for size in $sizes; do
  input=$work/normal_$size.png
  sample "$size" "$input"
  : >"$work/times"
  for ((r = 0; r < runs; r++)); do
    # The report goes to a file and is read after the run (a reader in a pipe would compete
    # with the command for the cores).
    "$aomap" "$input" --method horizon --directions 16 -o "$work/ao.png" --overwrite -q --json \
      "$@" >"$work/report.json"
    python3 -c 'import json, sys; print(json.load(sys.stdin)["ms"]["stages"]["horizon"])' \
      <"$work/report.json" >>"$work/times"
  done
  python3 - "$work/times" "$size" <<'PY'
import statistics, sys
ms = [float(l) for l in open(sys.argv[1])]
n = int(sys.argv[2])
per = [m * 1e6 / (n * n * 16) for m in ms]
print(f"| {n}² | {statistics.median(per):.2f} ns | {min(per):.2f} ns | {n * n * 14 / 1e6:.1f} MB |")
PY
  rm -f "$input"
done
