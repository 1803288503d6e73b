#!/usr/bin/env bash
# The Python package's tests, on a clean machine: builds the aomap wheel with maturin, installs it
# into a fresh virtual environment (with the test dependencies and the `dask` extra), runs pytest
# against the release `aomap` binary, then the Blender add-on's tests with the same wheel.
#
#   bash tests/python/run.sh            # everything
#   AOMAP_SKIP_BLENDER=1 bash tests/python/run.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
root=$PWD
venv=${AOMAP_PY_VENV:-$root/target/py-venv}
wheels=$root/target/wheels
python=${PYTHON:-python3}

echo "-- fresh virtual environment: $venv"
rm -rf "$venv"
"$python" -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check maturin pytest pillow "numpy>=1.21"

echo "-- wheel (maturin build --release)"
rm -f "$wheels"/aomap-*.whl
"$venv/bin/maturin" build --quiet --release -m crates/aomap-py/Cargo.toml -o "$wheels"
wheel=$(ls "$wheels"/aomap-*.whl)
echo "   $(basename "$wheel"): $(du -k "$wheel" | cut -f1) KiB"
"$venv/bin/pip" install --quiet --disable-pip-version-check "$wheel[dask]"

cargo build --release --quiet -p aomap-cli
echo "-- pytest crates/aomap-py/tests"
# Run from outside the source tree so `import aomap` is the installed wheel.
(cd "$root/target" && AOMAP_BIN="$root/target/release/aomap" "$venv/bin/python" -m pytest -q \
    -p no:cacheprovider "$root/crates/aomap-py/tests")

if [ -z "${AOMAP_SKIP_BLENDER:-}" ] && [ -f tests/blender/run.sh ]; then
  echo "-- Blender add-on"
  AOMAP_WHEEL="$wheel" bash tests/blender/run.sh
fi
