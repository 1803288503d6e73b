#!/usr/bin/env bash
# Tests of the Blender add-on (integrations/blender), headless, with Blender as a Python
# module, then the extension zip.
#
#   AOMAP_WHEEL=target/wheels/aomap-0.1.0-cp39-abi3-manylinux_2_28_x86_64.whl bash tests/blender/run.sh
#
# AOMAP_WHEEL: the aomap wheel to test and to pack (maturin build --release -m
#   crates/aomap-py/Cargo.toml). Required.
# AOMAP_BLENDER_VENV: the virtual environment, kept between runs (default target/blender-venv);
#   bpy (about 370 MB) is installed into it only when missing.
# AOMAP_BLENDER_PYTHON: the interpreter that creates it (default python3.11: bpy 5.0.1 is
#   built for CPython 3.11 only).
set -euo pipefail

BPY_VERSION="5.0.1"

if [ -z "${AOMAP_WHEEL:-}" ]; then
  echo "blender: set AOMAP_WHEEL to the path of an aomap wheel" >&2
  exit 2
fi
if [ ! -f "$AOMAP_WHEEL" ]; then
  echo "blender: no wheel at $AOMAP_WHEEL" >&2
  exit 2
fi
AOMAP_WHEEL="$(cd "$(dirname "$AOMAP_WHEEL")" && pwd)/$(basename "$AOMAP_WHEEL")"
export AOMAP_WHEEL

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
cd "$ROOT"

VENV="${AOMAP_BLENDER_VENV:-target/blender-venv}"
PYTHON="${AOMAP_BLENDER_PYTHON:-python3.11}"
if ! command -v "$PYTHON" >/dev/null 2>&1; then
  PYTHON=python3
fi
if [ ! -x "$VENV/bin/python" ]; then
  if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 11))'; then
    echo "blender: bpy $BPY_VERSION needs CPython 3.11; set AOMAP_BLENDER_PYTHON" >&2
    exit 2
  fi
  echo "blender: creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi
PY="$VENV/bin/python"

if ! "$PY" -c "import sys, bpy; sys.exit(bpy.app.version_string != '$BPY_VERSION')" >/dev/null 2>&1; then
  echo "blender: installing bpy $BPY_VERSION"
  "$PY" -m pip install -q "bpy==$BPY_VERSION"
fi
"$PY" -m pip install -q numpy pytest pillow
"$PY" -m pip install -q --force-reinstall --no-deps "$AOMAP_WHEEL"

echo "blender: pytest tests/blender"
"$PY" -m pytest -q tests/blender

echo "blender: packing the extension"
ZIP="$("$PY" integrations/blender/build.py --wheel "$AOMAP_WHEEL")"
"$PY" - "$ZIP" "$(basename "$AOMAP_WHEEL")" <<'PYCHECK'
import sys, tomllib, zipfile

zip_path, wheel = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(zip_path) as zf:
    names = set(zf.namelist())
    manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
missing = {"blender_manifest.toml", "__init__.py", f"wheels/{wheel}"} - names
if missing:
    sys.exit(f"blender: {zip_path} lacks {sorted(missing)}")
if manifest["wheels"] != [f"./wheels/{wheel}"]:
    sys.exit(f"blender: the manifest lists {manifest['wheels']}, not the wheel")
print(f"blender: {zip_path} ({len(names)} files, wheel {wheel})")
PYCHECK
