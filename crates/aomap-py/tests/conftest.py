"""Shared helpers of the Python package's tests: generated normal maps and the `aomap` command.

The maps are made from analytic height fields with analytic derivatives (not the finite
differences aomap's integrator inverts), written as PNG with Pillow, an independent encoder.
"""

import os
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

ROOT = pathlib.Path(__file__).resolve().parents[3]


def aomap_binary() -> str:
    """The `aomap` command the package is compared with: $AOMAP_BIN, else the workspace's
    release build, else its debug build, else the one on PATH."""
    env = os.environ.get("AOMAP_BIN")
    if env:
        return env
    for profile in ("release", "debug"):
        candidate = ROOT / "target" / profile / "aomap"
        if candidate.exists():
            return str(candidate)
    found = shutil.which("aomap")
    if found is None:
        pytest.skip("no aomap binary (set AOMAP_BIN or build crates/aomap-cli)")
    return found


def run_cli(*args, check=True) -> subprocess.CompletedProcess:
    """Runs `aomap ARGS...`, returning the completed process (stdout and stderr as text)."""
    result = subprocess.run(
        [aomap_binary(), *map(str, args)], capture_output=True, text=True, timeout=600
    )
    if check and result.returncode != 0:
        raise AssertionError(f"aomap {' '.join(map(str, args))} failed: {result.stderr}")
    return result


def height_and_gradient(kind: str, size: int):
    """A height field (in texels) and its exact gradient, on a size×size grid of texel centres.

    `waves`: a sum of sines with whole periods over the map (tileable). `bumps`: Gaussian bumps,
    some cut by the borders (not tileable)."""
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) + 0.5
    t = 2 * np.pi / size
    if kind == "waves":
        h = np.zeros_like(x)
        hx = np.zeros_like(x)
        hy = np.zeros_like(x)
        for a, fx, fy, phase in [(6.0, 3, 1, 0.3), (3.0, 1, 5, 1.1), (1.5, 7, 4, 2.0)]:
            arg = t * (fx * x + fy * y) + phase
            h += a * np.sin(arg)
            hx += a * t * fx * np.cos(arg)
            hy += a * t * fy * np.cos(arg)
        return h, hx, hy
    if kind == "bumps":
        rng = np.random.default_rng(7)
        h = np.zeros_like(x)
        hx = np.zeros_like(x)
        hy = np.zeros_like(x)
        for _ in range(9):
            cx, cy = rng.uniform(-0.1, 1.1, 2) * size
            r = rng.uniform(0.06, 0.18) * size
            a = rng.uniform(-1.0, 1.0) * r * 0.8
            g = a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * r * r))
            h += g
            hx += -g * (x - cx) / (r * r)
            hy += -g * (y - cy) / (r * r)
        return h, hx, hy
    raise ValueError(kind)


def normal_map(kind: str = "waves", size: int = 96, dtype=np.uint8) -> np.ndarray:
    """An OpenGL-convention normal map (green = up, rows top-down) of `height_and_gradient`,
    H×W×3, quantised to `dtype` (uint8, uint16) or as float32 colours in [0, 1]."""
    _, hx, hy = height_and_gradient(kind, size)
    # Image rows go down; OpenGL's y goes up, so the normal's y is +dh/drow.
    n = np.stack([-hx, hy, np.ones_like(hx)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    c = n * 0.5 + 0.5
    if dtype == np.uint8:
        return np.clip(np.round(c * 255), 0, 255).astype(np.uint8)
    if dtype == np.uint16:
        return np.clip(np.round(c * 65535), 0, 65535).astype(np.uint16)
    return c.astype(dtype)


def write_png(path, array: np.ndarray) -> pathlib.Path:
    """Writes an 8-bit RGB array as PNG with Pillow."""
    Image.fromarray(array, "RGB").save(path)
    return pathlib.Path(path)


def read_png16(path) -> np.ndarray:
    """A 16-bit grey PNG's values, as uint16 (Pillow)."""
    with Image.open(path) as im:
        return np.asarray(im).astype(np.uint16)


def quantise16(ao: np.ndarray) -> np.ndarray:
    """What a 16-bit output stores for float AO values: round(clamp(v)·65535), ties away from
    zero, the product taken in float32."""
    v = np.clip(ao.astype(np.float32), 0, 1) * np.float32(65535)
    return np.floor(v.astype(np.float64) + 0.5).astype(np.uint16)


@pytest.fixture
def waves_png(tmp_path):
    return write_png(tmp_path / "waves_normal.png", normal_map("waves"))
