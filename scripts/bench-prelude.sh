# Sourced by the whole-command benchmarks (bench-whole.sh, bench-sizes.sh): works from the
# repository root, builds the release binaries, sets `$aomap` (the build measured:
# AOMAP=/path/to/aomap for another one) and a temporary folder `$work` (removed on exit), and
# defines `sample SIZE PATH`, which writes the synthetic RGB8 PNG normal map of SIZE²
# (`aomap-eval sample`) to PATH.
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
cargo build --release -q -p aomap-cli -p aomap-eval
aomap=${AOMAP:-$root/target/release/aomap}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
sample() { target/release/aomap-eval sample --size "$1" --out "$2" >/dev/null 2>&1; }
