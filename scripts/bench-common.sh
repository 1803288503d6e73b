# Sourced by the two-build benchmarks (bench-ab.sh, bench-stage.sh): works from the repository
# root, builds aomap-eval, makes a temporary folder `$work` (removed on exit) and there the
# synthetic RGB8 PNG normal map of `$size`² that both builds read, `$input`. With
# `HEIGHT_MAP=1`, also its true height as a 16-bit PNG beside it (`height.png`, which
# `--height auto` finds for `normal.png`).
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
cargo build --release -q -p aomap-eval
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
input=$work/normal.png
height=()
if [[ -n "${HEIGHT_MAP:-}" ]]; then
  height=(--height-out "$work/height.png")
fi
target/release/aomap-eval sample --size "$size" --out "$input" "${height[@]}" >/dev/null 2>&1
