"""Test normal maps with known shapes, computed from analytic heights.

The normals come from the exact derivatives of a sum of Gaussian bumps and dents, not from
finite differences of sampled heights (which is what aomap integrates back), so the tests do
not feed aomap a map made by its own arithmetic.
"""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Sequence, Tuple

import numpy as np

# (centre x, centre y, amplitude, sigma), in texels; y up, as in OpenGL normal maps.
DEFAULT_BUMPS: Sequence[Tuple[float, float, float, float]] = (
    (14.0, 16.0, 6.0, 4.0),
    (34.0, 30.0, -5.0, 5.0),
    (44.0, 12.0, 4.0, 3.0),
    (20.0, 38.0, 8.0, 6.0),
)


def bump_normals(
    width: int = 56,
    height: int = 48,
    bumps: Sequence[Tuple[float, float, float, float]] = DEFAULT_BUMPS,
    directx: bool = False,
) -> np.ndarray:
    """Unit normals (H×W×3, float64, rows top-down) of the height field
    ``h = Σ a·exp(−((x−cx)² + (y−cy)²) / (2σ²))``, with ``y`` pointing up the image."""
    x = np.arange(width, dtype=np.float64)[None, :]
    y = (height - 1 - np.arange(height, dtype=np.float64))[:, None]
    dhdx = np.zeros((height, width))
    dhdy = np.zeros((height, width))
    for cx, cy, a, s in bumps:
        g = a * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * s * s))
        dhdx += -g * (x - cx) / (s * s)
        dhdy += -g * (y - cy) / (s * s)
    n = np.stack([-dhdx, -dhdy, np.ones_like(dhdx)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    if directx:
        n[..., 1] = -n[..., 1]
    return n


def encode_rgb8(normals: np.ndarray) -> np.ndarray:
    """Normals as 8-bit colours, ``round((n + 1) / 2 · 255)``."""
    return np.round((normals + 1.0) * 0.5 * 255.0).clip(0, 255).astype(np.uint8)


def encode_rgb16(normals: np.ndarray) -> np.ndarray:
    """Normals as 16-bit colours, ``round((n + 1) / 2 · 65535)``."""
    return np.round((normals + 1.0) * 0.5 * 65535.0).clip(0, 65535).astype(np.uint16)


def write_png_rgb16(path: Path, rgb16: np.ndarray) -> None:
    """Writes an H×W×3 uint16 array as a 16-bit RGB PNG (which Pillow does not write)."""
    h, w, _ = rgb16.shape
    raw = b"".join(b"\0" + rgb16[r].astype(">u2").tobytes() for r in range(h))

    def chunk(kind: bytes, data: bytes) -> bytes:
        crc = struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
        return struct.pack(">I", len(data)) + kind + data + crc

    header = struct.pack(">IIBBBBB", w, h, 16, 2, 0, 0, 0)
    Path(path).write_bytes(
        b"\x89PNG\r\n\x1a\n"
        + chunk(b"IHDR", header)
        + chunk(b"IDAT", zlib.compress(raw))
        + chunk(b"IEND", b"")
    )
