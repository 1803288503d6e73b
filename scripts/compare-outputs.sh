#!/usr/bin/env bash
# Writes every kind of output two `aomap` binaries can produce and compares them byte for byte:
# each method, each output format and bit depth, DDS encodings, packing (new and existing
# targets), `aomap height`, bent normals, presets and the JSON report (timings removed).
#
#   scripts/compare-outputs.sh OLD_AOMAP NEW_AOMAP [MATERIALS_DIR]
#
# The sample map (examples/bricks_normal.png) gets the full matrix; with MATERIALS_DIR (a folder
# of material folders, e.g. the ten development materials), every normal map in it gets every
# method at PNG and a packing run. OpenEXR outputs are compared by their decoded texels
# (`aomap-eval same-exr`), the others byte for byte. Exit status 1 when any output differs.
set -euo pipefail
old=$(realpath "$1")
new=$(realpath "$2")
materials=${3:-}
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
(cd "$root" && cargo build --release -q -p aomap-eval)

# run LABEL ARGS...: runs both binaries with ARGS, in $work/old and $work/new, where `OUT`
# in ARGS stands for that side's output folder.
run() {
  local label=$1
  shift
  for side in old new; do
    local bin=${!side} dir="$work/$side/$label"
    mkdir -p "$dir"
    local args=()
    for a in "$@"; do args+=("${a//OUT/$dir}"); done
    (cd "$dir" && "$bin" "${args[@]}" >"$dir/stdout" 2>"$dir/stderr") || echo "exit $?" >>"$dir/stderr"
    # Timings differ from run to run, and each side has its own folder: normalise both (the
    # per-stage times, in the JSON report and in -v's stage line, are dropped).
    sed -E -i -e 's/"(read|compute|write)":[0-9.e+-]+/"\1":0/g' -e 's/,"stages":\{[^}]*\}//g' \
      -e 's/ in [0-9.]+ s$/ in 0 s/' -e "s|$dir|OUT|g" -e '/^[^ ]+: ([a-z ]+ [0-9]+ ms(, )?)+$/d' \
      "$dir/stdout" "$dir/stderr"
  done
}

sample="$root/examples/bricks_normal.png"
fast_rt=(--rays 8 --radius 8)
for method in differential horizon raytrace combined; do
  extra=()
  [ "$method" = raytrace ] && extra=("${fast_rt[@]}")
  for out in ao.png ao.tif ao.tga ao.exr ao.dds; do
    run "sample-$method-$out" "$sample" --method "$method" "${extra[@]}" -o "OUT/$out" --json
  done
  for out in ao16.png ao16.tif ao16.dds; do
    run "sample-$method-$out" "$sample" --method "$method" "${extra[@]}" --bits 16 -o "OUT/$out"
  done
  run "sample-$method-clamp" "$sample" --method "$method" "${extra[@]}" --wrap clamp -o OUT/ao.png
  run "sample-$method-auto" "$sample" --method "$method" "${extra[@]}" --wrap auto \
    --convention directx -o OUT/ao.png --json -v
  run "sample-$method-post" "$sample" --method "$method" "${extra[@]}" --black 0.1 --white 0.9 \
    --gamma 1.4 --invert -o OUT/ao.png
  run "sample-$method-height" "$sample" --method "$method" "${extra[@]}" -o OUT/ao.png \
    --height-out OUT/h.exr
done
for f in bc4 r8 r16; do
  run "sample-dds-$f" "$sample" --dds-format "$f" -o OUT/ao.dds
done
for m in horizon combined; do
  run "sample-bent-$m" "$sample" --method "$m" -o OUT/ao.png --bent-normals-out OUT/bent.png
  run "sample-bent-$m-tif16" "$sample" --method "$m" --bits 16 -o OUT/ao.png \
    --bent-normals-out OUT/bent.tif
done
for out in h.exr h.png h.tif h.tga h.dds; do
  run "sample-height-$out" height "$sample" -o "OUT/$out" --json
done
for ch in r g b a; do
  run "sample-pack-new-$ch" "$sample" --pack-into OUT/orm.png --channel "$ch"
done
for side in old new; do
  mkdir -p "$work/$side/sample-pack-existing"
  cp "$sample" "$work/$side/sample-pack-existing/target.png"
done
run sample-pack-existing "$sample" --method horizon --pack-into OUT/target.png --channel b
run preset-default preset
run preset-flags preset --method combined --mix 0.3 --radius 16 --bits 16 --wrap auto

if [ -n "$materials" ]; then
  while IFS= read -r -d '' input; do
    name=$(basename "$(dirname "$input")")
    for method in differential horizon combined raytrace; do
      extra=()
      [ "$method" = raytrace ] && extra=(--rays 4 --radius 4)
      run "mat-$name-$method" "$input" --method "$method" "${extra[@]}" -o OUT/ao.png --json
    done
    run "mat-$name-pack" "$input" --method combined --pack-into OUT/orm.tga --channel g
  done < <(find "$materials" -type f \( -iname '*normal*' -o -iname '*nor_gl*' -o -iname '*nrm*' \) \
    \( -iname '*.png' -o -iname '*.jpg' \) -print0 | sort -z)
fi

status=0
count=0
while IFS= read -r -d '' f; do
  rel=${f#"$work/old/"}
  count=$((count + 1))
  if [[ "$f" == *.exr ]]; then
    # The texels, not the bytes: the same values compressed at another level still match.
    if ! "$root/target/release/aomap-eval" same-exr "$f" "$work/new/$rel" >/dev/null 2>&1; then
      echo "differs: $rel"
      status=1
    fi
  elif ! cmp -s "$f" "$work/new/$rel"; then
    echo "differs: $rel"
    status=1
  fi
done < <(find "$work/old" -type f -print0 | sort -z)
missing=$(cd "$work/new" && find . -type f | sort | comm -13 <(cd "$work/old" && find . -type f | sort) -)
if [ -n "$missing" ]; then
  echo "only in the new run: $missing"
  status=1
fi
echo "$count files compared"
exit $status
