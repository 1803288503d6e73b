#!/usr/bin/env bash
# Whole-command wall time of two `aomap` binaries, interleaved run by run so that both see the
# same machine load; prints the median of each and their ratio per method.
#
#   scripts/compare-speed.sh OLD_AOMAP NEW_AOMAP INPUT [RUNS]
#
# INPUT is a normal map (for example a 4096² PNG written by `aomap-eval sample`).
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
input=$(realpath "$3")
runs=${4:-5}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

seconds() {
  local start end
  start=$(date +%s.%N)
  "$@" >/dev/null 2>&1
  end=$(date +%s.%N)
  echo "$end - $start" | bc -l
}

median() {
  sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'
}

printf '%-14s %10s %10s %8s\n' method old_s new_s new/old
for method in differential horizon combined; do
  : >"$work/old" && : >"$work/new"
  for _ in $(seq "$runs"); do
    seconds "$old" "$input" --method "$method" -o "$work/o.png" --overwrite -q >>"$work/old"
    seconds "$new" "$input" --method "$method" -o "$work/n.png" --overwrite -q >>"$work/new"
  done
  o=$(median <"$work/old")
  n=$(median <"$work/new")
  printf '%-14s %10.3f %10.3f %8.3f\n' "$method" "$o" "$n" "$(echo "$n / $o" | bc -l)"
done
