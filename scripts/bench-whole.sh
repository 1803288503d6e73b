#!/usr/bin/env bash
# Whole-process wall time and peak memory of `aomap` per method, as a user runs it: one file
# in (a synthetic RGB8 PNG normal map), the AO PNG out, default settings.
#
#   scripts/bench-whole.sh [SIZES] [RUNS] [METHODS]
#
# SIZES (default "4096") are square map sizes; RUNS (default 3) runs per method and size,
# the methods interleaved, so that a drift of the machine shows in every method alike;
# METHODS defaults to "differential horizon combined". Prints one Markdown row per size and
# method: the median wall time, its ratio to differential's median at the same size (the
# baseline measured in the same sitting), and the largest peak resident set of the runs
# (`/usr/bin/time`'s maximum RSS), also per texel. AOMAP=/path/to/aomap measures another
# build (an older commit's, for a before/after table) on the same inputs.
set -euo pipefail
sizes=${1:-4096}
runs=${2:-3}
methods=${3:-differential horizon combined}
# shellcheck source=bench-prelude.sh
source "$(dirname "$0")/bench-prelude.sh"

echo "| size | method | median wall | ÷ differential | peak RSS | bytes per texel |"
echo "| ---: | --- | ---: | ---: | ---: | ---: |"
for size in $sizes; do
  input=$work/normal_$size.png
  sample "$size" "$input"
  declare -A walls=() peaks=()
  for ((r = 0; r < runs; r++)); do
    for m in $methods; do
      /usr/bin/time -f "%e %M" -o "$work/time" \
        "$aomap" "$input" -o "$work/ao.png" --method "$m" --overwrite -q
      read -r wall kib <"$work/time"
      walls[$m]="${walls[$m]:-} $wall"
      if ((kib > ${peaks[$m]:-0})); then peaks[$m]=$kib; fi
    done
  done
  median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{v[NR]=$1} END {print (NR%2) ? v[(NR+1)/2] : (v[NR/2]+v[NR/2+1])/2}'; }
  base=$(echo "${walls[differential]:-}" | median)
  for m in $methods; do
    med=$(echo "${walls[$m]}" | median)
    awk -v s="$size" -v m="$m" -v t="$med" -v b="${base:-0}" -v k="${peaks[$m]}" 'BEGIN {
      ratio = (b > 0) ? sprintf("%.2f", t / b) : "—"
      printf "| %d² | %s | %.2f s | %s | %.0f MiB | %.1f |\n", s, m, t, ratio, k / 1024, k * 1024 / (s * s)
    }'
  done
  rm -f "$input"
  unset walls peaks
done
