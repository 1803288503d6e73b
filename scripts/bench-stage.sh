#!/usr/bin/env bash
# One stage's time (from the `--json` report) of two `aomap` builds, alternating run by run.
#
#   scripts/bench-stage.sh OLD_AOMAP NEW_AOMAP SIZE RUNS STAGE [ARGS...]
#
# One synthetic RGB8 PNG normal map of SIZE² (`aomap-eval sample`); each run calls
# `aomap INPUT -o OUT.png --overwrite -q --json ARGS...` with the old build, then with the new
# one, and reads `ms.stages.STAGE` (e.g. horizon, integrate, cavity; or `read`, `compute`,
# `write`, the report's three parts) and the whole report's read + compute + write. Prints,
# per build, the median and the least of the stage's times, the median of the whole, and the
# change of the stage's median. Example:
#
#   scripts/bench-stage.sh old/aomap target/release/aomap 4096 11 horizon --method horizon
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
size=$3
runs=$4
stage=$5
shift 5
# shellcheck source=bench-common.sh
source "$(dirname "$0")/bench-common.sh"

for ((r = 0; r < runs; r++)); do
  for side in old new; do
    # The report goes to a file and is read after the run: a reader started in a pipe would
    # compete with the command for the cores it is timing.
    "${!side}" "$input" -o "$work/out.png" --overwrite -q --json "$@" >"$work/report.json"
    python3 -c '
import json, sys
side, stage = sys.argv[1], sys.argv[2]
ms = json.load(sys.stdin)["ms"]
part = ms[stage] if stage in ("read", "compute", "write") else ms["stages"][stage]
print(side, part, ms["read"] + ms["compute"] + ms["write"])
' "$side" "$stage" <"$work/report.json" >>"$work/times"
  done
done

python3 - "$work/times" "$stage" <<'PY'
import statistics, sys
runs = {"old": [], "new": []}
for line in open(sys.argv[1]):
    side, st, whole = line.split()
    runs[side].append((float(st), float(whole)))
med = {}
for side in ("old", "new"):
    st = [s for s, _ in runs[side]]
    med[side] = statistics.median(st)
    print(f"{side}: {sys.argv[2]} median {med[side]:.0f} ms, least {min(st):.0f} ms; "
          f"whole median {statistics.median(w for _, w in runs[side]):.0f} ms")
print(f"change of the stage's median: {(med['new'] / med['old'] - 1) * 100:+.1f} %")
PY
