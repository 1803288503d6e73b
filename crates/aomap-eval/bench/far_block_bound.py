"""How often an exact bound could skip the far part of the horizon's direct search.

    pip install numpy OpenEXR
    cargo build --release -p aomap-cli
    python3 crates/aomap-eval/bench/far_block_bound.py ../shared/testdata/materials

For each material's normal map, integrates its height with `aomap height` (OpenEXR, heights in
texels) and searches the axis directions (rows and columns, both sides, one texel per sample,
the tiling wrap) over a window of 32 samples. The first 8 offsets are searched in full; each
further block of 8 offsets `o0 .. o1` is bounded by its highest sample `M`:

    (z_j − z_i)/o ≤ (M − z_i)/o0   (M ≥ z_i),   ≤ (M − z_i)/o1   (M < z_i)

A block can be skipped, exactly, for a sample whose maximum so far is at least that bound. The
vector kernels search blocks of 8 lines × 8 samples together, so the script counts the blocks of
offsets that every texel of such a tile could skip. It prints, per material, that share, and the
share of texels whose horizon lies within the first 8 offsets.
"""
import os
import subprocess
import sys
import tempfile

import numpy as np
import OpenEXR

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
AOMAP = os.path.join(ROOT, "target", "release", "aomap")
WINDOW, NEAR, BLOCK, TILE = 32, 8, 8, 8


def heights(normal_map, out):
    subprocess.run([AOMAP, "height", normal_map, "-o", out, "--overwrite", "-q"], check=True)
    channels = OpenEXR.File(out).channels()
    z = np.asarray(next(iter(channels.values())).pixels, dtype=np.float32)
    return z[..., 0] if z.ndim == 3 else z


def one_side(z):
    """Shares for the search behind every texel of `z` along its rows (wrapping)."""
    h, w = z.shape
    pad = np.concatenate([z[:, -WINDOW:], z], axis=1)
    zi = pad[:, WINDOW:]
    inv = 1.0 / np.arange(1, WINDOW + 1, dtype=np.float32)
    slopes = np.stack([(pad[:, WINDOW - o:WINDOW - o + w] - zi) * inv[o - 1] for o in range(1, WINDOW + 1)])
    best = slopes[:NEAR].max(0)
    near = (best == slopes.max(0)).mean()
    skippable = []
    for o0 in range(NEAR, WINDOW, BLOCK):
        o1 = min(o0 + BLOCK, WINDOW)
        top = np.max(np.stack([pad[:, WINDOW - o:WINDOW - o + w] for o in range(o0 + 1, o1 + 1)]), 0)
        d = top - zi
        bound = np.where(d >= 0, d * inv[o0], d * inv[o1 - 1])
        ok = bound <= best
        hh, ww = h // TILE * TILE, w // TILE * TILE
        tiles = ok[:hh, :ww].reshape(hh // TILE, TILE, ww // TILE, TILE).all(axis=(1, 3))
        skippable.append(tiles.mean())
        best = np.maximum(best, slopes[o0:o1].max(0))
    return float(np.mean(skippable)), float(near)


def main():
    materials = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "..", "shared", "testdata", "materials")
    with tempfile.TemporaryDirectory() as tmp:
        for name in sorted(os.listdir(materials)):
            folder = os.path.join(materials, name)
            normals = [f for f in os.listdir(folder) if f.startswith("normal.")] if os.path.isdir(folder) else []
            if not normals:
                continue
            z = heights(os.path.join(folder, normals[0]), os.path.join(tmp, name + ".exr"))
            shares = [one_side(v) for v in (z, z[:, ::-1], z.T, z.T[:, ::-1])]
            skip, near = np.mean([s[0] for s in shares]), np.mean([s[1] for s in shares])
            print(f"{name}: far blocks skippable by whole tiles {skip:.3f}, horizons within the first {NEAR} offsets {near:.3f}")


if __name__ == "__main__":
    main()
