#!/usr/bin/env bash
# Whole-command wall time and peak memory of two `aomap` builds, alternating run by run, so that
# a drift of the machine (these are shared virtual machines) shows in both alike.
#
#   scripts/bench-ab.sh OLD_AOMAP NEW_AOMAP SIZE RUNS [ARGS...]
#
# One synthetic RGB8 PNG normal map of SIZE² (`aomap-eval sample`); each run times
# `aomap INPUT -o OUT.png --overwrite -q ARGS...` with the old build, then with the new one
# (`aomap height INPUT ...` when ARGS begins with `height`). Prints, per build, the median and
# the smallest wall time of the RUNS runs and the largest peak resident set (`/usr/bin/time`),
# then the change of the median. `EXT=exr` (or tif, tga, dds) writes that format instead of PNG;
# `HEIGHT_MAP=1` puts the map's true height beside it as a 16-bit PNG, for `--height auto`.
# Examples:
#
#   scripts/bench-ab.sh old/aomap target/release/aomap 4096 7 --method horizon
#   scripts/bench-ab.sh old/aomap target/release/aomap 2048 8 --method horizon --directions 8
#   scripts/bench-ab.sh old/aomap target/release/aomap 4096 8 height
#   EXT=exr scripts/bench-ab.sh old/aomap target/release/aomap 4096 7 --method differential
#   HEIGHT_MAP=1 scripts/bench-ab.sh old/aomap target/release/aomap 4096 7 --method combined
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
size=$3
runs=$4
shift 4
sub=()
if [[ "${1:-}" == height ]]; then
  sub=(height)
  shift
fi
# shellcheck source=bench-common.sh
source "$(dirname "$0")/bench-common.sh"

for ((r = 0; r < runs; r++)); do
  for side in old new; do
    /usr/bin/time -f "$side %e %M" -a -o "$work/times" \
      "${!side}" "${sub[@]}" "$input" -o "$work/out_$side.${EXT:-png}" --overwrite -q "$@"
  done
done

awk '
  { t[$1] = t[$1] " " $2; if ($3 > peak[$1]) peak[$1] = $3 }
  function median(list,   v, n, i, j, x) {
    n = split(list, v, " ")
    for (i = 2; i <= n; i++) { x = v[i]; for (j = i - 1; j >= 1 && v[j] + 0 > x + 0; j--) v[j + 1] = v[j]; v[j + 1] = x }
    return (n % 2) ? v[(n + 1) / 2] : (v[n / 2] + v[n / 2 + 1]) / 2
  }
  function least(list,   v, n, i, m) {
    n = split(list, v, " "); m = v[1]
    for (i = 2; i <= n; i++) if (v[i] + 0 < m + 0) m = v[i]
    return m
  }
  END {
    for (s = 1; s <= 2; s++) {
      side = (s == 1) ? "old" : "new"
      med[side] = median(t[side])
      printf "%s: median %.3f s, least %.3f s, peak %.0f MiB (runs:%s)\n", side, med[side], least(t[side]), peak[side] / 1024, t[side]
    }
    printf "change of the median: %+.1f %%\n", (med["new"] / med["old"] - 1) * 100
  }
' "$work/times"
