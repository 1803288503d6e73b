"""aomap's horizon AO against snowy's `compute_skylight` on the same height field, one run.

    pip install snowy pillow
    cargo build --release -p aomap-eval
    python3 crates/aomap-eval/bench/snowy_compare.py

Generates a 2048² synthetic bricks height field with `aomap-eval sample`, times snowy's
`compute_skylight` (16 sweep directions over the full circle; its numba kernels are compiled on
a small warm-up call first, so compilation is not timed) and then aomap's horizon stage with 8
slices (the same 16 azimuths: each slice has two sides) and 16 slices (the default, 32 azimuths).
Both use every core they can; the medians of a few runs are printed with the ratio.

Last, the whole `aomap` command as a user runs it (`target/release/aomap`: decode the 2048²
normal map of the same sample, detect its convention, integrate its height, sweep 8 slices,
encode the PNG) against the same snowy sweep, which is given the height field in memory.
`--height none` keeps the command from taking the sample's height map, which lies next to the
normal map, in place of the integration.
"""
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from PIL import Image
import snowy

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
EVAL = os.path.join(ROOT, "target", "release", "aomap-eval")
AOMAP = os.path.join(ROOT, "target", "release", "aomap")
SIZE = 2048
RELIEF = 64.0  # texels between black and white

def main():
    tmp = tempfile.mkdtemp()
    height_png = os.path.join(tmp, "height.png")
    subprocess.run([EVAL, "sample", "--size", str(SIZE), "--out", os.path.join(tmp, "n.png"),
                    "--height-out", height_png], check=True, capture_output=True)
    h = np.asarray(Image.open(height_png), dtype=np.float64) / 65535.0 * RELIEF
    elevation = h[:, :, None]

    snowy.compute_skylight(elevation[:64, :64].copy())  # compile the numba kernels
    times = []
    for _ in range(3):
        t = time.perf_counter()
        snowy.compute_skylight(elevation)
        times.append(time.perf_counter() - t)
    snowy_s = sorted(times)[len(times) // 2]
    print(f"snowy compute_skylight {SIZE}x{SIZE} (16 sweep directions): median {snowy_s:.3f} s")

    for slices in (8, 16):
        out = subprocess.run([EVAL, "horizon-time", height_png, "--directions", str(slices),
                              "--relief", str(RELIEF), "--runs", "5"],
                             check=True, capture_output=True, text=True).stdout.strip()
        print(out)
        aomap_s = float(out.split("median ")[1].split(" s")[0])
        print(f"  ratio snowy / aomap ({2 * slices} azimuths): {snowy_s / aomap_s:.1f}x")

    whole = []
    for _ in range(5):
        t = time.perf_counter()
        subprocess.run([AOMAP, os.path.join(tmp, "n.png"), "-o", os.path.join(tmp, "ao.png"),
                        "--method", "horizon", "--directions", "8", "--height", "none",
                        "--overwrite", "-q"],
                       check=True)
        whole.append(time.perf_counter() - t)
    whole_s = sorted(whole)[len(whole) // 2]
    print(f"aomap, whole command, horizon, 8 slices (16 azimuths): median {whole_s:.3f} s")
    print(f"  ratio snowy sweep / aomap whole command: {snowy_s / whole_s:.1f}x")

if __name__ == "__main__":
    sys.exit(main())
