# Sourced by the two-build benchmarks (bench-ab.sh, bench-stage.sh): works from the repository
# root, builds aomap-eval, makes a temporary folder `$work` (removed on exit) and there the
# synthetic RGB8 PNG normal map of `$size`² that both builds read, `$input`.
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
cargo build --release -q -p aomap-eval
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
input=$work/normal.png
target/release/aomap-eval sample --size "$size" --out "$input" >/dev/null 2>&1
