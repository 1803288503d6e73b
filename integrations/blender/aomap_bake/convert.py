"""Pixel conversions between Blender images and aomap arrays, the 16-bit PNG the add-on saves,
and the texts of its reports.

Blender hands out an image's pixels as one flat float RGBA array whose rows run bottom-up;
aomap takes H×W×C arrays whose rows run top-down, the way image files store them. Flipping
the rows matters beyond the picture's orientation: the green channel of a tangent-space normal
map points up the image, and aomap's convention detection and height integration read it in
file order.

This module does not import ``bpy``, so it is tested without Blender.
"""

from __future__ import annotations

import os
import struct
import tempfile
import zlib
from typing import Any, Dict, Mapping, Optional, Tuple

import numpy as np

# The tEXt keyword and the start of the text that mark a PNG as written by this add-on: such a
# file may be replaced by a later bake; any other file at the output path is left alone.
PNG_MARK_KEYWORD = "Software"
PNG_MARK_TEXT = "aomap_bake"

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def pixels_to_normals(pixels: np.ndarray, width: int, height: int, channels: int) -> np.ndarray:
    """A Blender image's flat pixels (bottom-up rows) as a top-down H×W×C float32 array.

    ``channels`` is the image's channel count (``image.channels``); aomap reads three or four
    (alpha ignored). Raises ``ValueError`` for an empty image, a pixel count that does not
    match the size, or fewer than three channels.
    """
    if width <= 0 or height <= 0:
        raise ValueError(
            f"the image is empty ({width}×{height}): its file may be missing or unreadable"
        )
    if channels < 3:
        raise ValueError(
            f"the image has {channels} channel{'s' if channels != 1 else ''}; "
            "a normal map needs RGB"
        )
    flat = np.asarray(pixels, dtype=np.float32).reshape(-1)
    if flat.size != width * height * channels:
        raise ValueError(
            f"the image holds {flat.size} values, not {width}×{height}×{channels}"
        )
    return np.ascontiguousarray(flat.reshape(height, width, channels)[::-1])


def ao_to_pixels(ao: np.ndarray) -> np.ndarray:
    """An aomap AO array (top-down H×W) as flat grey RGBA pixels for Blender (bottom-up rows,
    alpha 1)."""
    ao = np.asarray(ao, dtype=np.float32)
    if ao.ndim != 2:
        raise ValueError(f"an AO map is H×W, found shape {ao.shape}")
    rgba = np.empty(ao.shape + (4,), dtype=np.float32)
    rgba[..., :3] = ao[::-1, :, None]
    rgba[..., 3] = 1.0
    return rgba.reshape(-1)


def quantize16(ao: np.ndarray) -> np.ndarray:
    """16-bit values of AO texels the way aomap's writers quantise them:
    ``round(clamp(v, 0, 1) · 65535)`` in single precision, halves away from zero, NaN → 0."""
    v = np.nan_to_num(np.asarray(ao, dtype=np.float32), nan=0.0)
    scaled = np.clip(v, np.float32(0), np.float32(1)) * np.float32(65535)
    return np.floor(scaled.astype(np.float64) + 0.5).astype(np.uint16)


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (
        struct.pack(">I", len(data))
        + kind
        + data
        + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    )


def encode_png16(ao: np.ndarray, mark: str = PNG_MARK_TEXT) -> bytes:
    """A 16-bit greyscale PNG of a top-down H×W AO array, with a tEXt chunk
    ``Software: <mark>`` that identifies the add-on's files."""
    values = quantize16(ao)
    if values.ndim != 2 or 0 in values.shape:
        raise ValueError(f"an AO map is a non-empty H×W array, found shape {values.shape}")
    h, w = values.shape
    rows = np.empty((h, 1 + 2 * w), dtype=np.uint8)
    rows[:, 0] = 0  # filter type None
    rows[:, 1:] = values.astype(">u2").view(np.uint8).reshape(h, 2 * w)
    header = struct.pack(">IIBBBBB", w, h, 16, 0, 0, 0, 0)
    text = PNG_MARK_KEYWORD.encode("latin-1") + b"\0" + mark.encode("latin-1", "replace")
    return (
        _PNG_SIGNATURE
        + _chunk(b"IHDR", header)
        + _chunk(b"tEXt", text)
        + _chunk(b"IDAT", zlib.compress(rows.tobytes(), 6))
        + _chunk(b"IEND", b"")
    )


def png_text(path: "os.PathLike[str] | str") -> Dict[str, str]:
    """The tEXt entries of a PNG file before its image data; empty for a file that is not a
    PNG or cannot be read."""
    out: Dict[str, str] = {}
    try:
        with open(path, "rb") as f:
            if f.read(8) != _PNG_SIGNATURE:
                return out
            while True:
                head = f.read(8)
                if len(head) < 8:
                    return out
                length, kind = struct.unpack(">I4s", head)
                if kind in (b"IDAT", b"IEND") or length > 1 << 20:
                    return out
                data = f.read(length)
                f.read(4)
                if kind == b"tEXt" and b"\0" in data:
                    key, _, value = data.partition(b"\0")
                    out[key.decode("latin-1")] = value.decode("latin-1")
    except OSError:
        return out


def written_by_addon(path: "os.PathLike[str] | str") -> bool:
    """Whether the file at ``path`` is a PNG this add-on wrote (its tEXt mark)."""
    return png_text(path).get(PNG_MARK_KEYWORD, "").startswith(PNG_MARK_TEXT)


def save_png16(path: str, ao: np.ndarray, mark: str = PNG_MARK_TEXT) -> str:
    """Writes ``ao`` to ``path`` as a 16-bit PNG, atomically (a temporary file in the same
    folder, then a rename), and returns the path.

    An existing file is replaced only when this add-on wrote it (:func:`written_by_addon`);
    any other raises ``FileExistsError``, so a bake never destroys a file it did not make.
    """
    if os.path.exists(path) and not written_by_addon(path):
        raise FileExistsError(
            f"{path} exists and was not written by the aomap add-on; "
            "move or rename it to save the AO there"
        )
    data = encode_png16(ao, mark)
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".aomap_bake-", suffix=".png.tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return path


def strip_extension(name: str) -> str:
    """A Blender image name without the image-file extension Blender often keeps in it
    (``bricks_normal.png`` → ``bricks_normal``)."""
    stem, ext = os.path.splitext(name)
    if stem and ext.lower() in _IMAGE_EXTENSIONS:
        return stem
    return name


_IMAGE_EXTENSIONS = {
    ".png", ".jpg", ".jpeg", ".tga", ".tif", ".tiff", ".bmp", ".webp", ".exr", ".dds",
    ".hdr", ".psd", ".j2c", ".jp2", ".cin", ".dpx", ".sgi", ".rgb",
}


def ao_image_name(source_name: str, suffix: str = "_ao") -> str:
    """The name of the AO image baked from the image ``source_name``."""
    return strip_extension(source_name) + suffix


def describe_decisions(decisions: Mapping[str, Any], requested: Mapping[str, Any]) -> Optional[str]:
    """The sentence reporting what ``auto`` chose, from ``aomap.decide``'s result; None when
    neither convention nor wrap was automatic."""
    parts = []
    for key in ("convention", "wrap"):
        if requested.get(key) != "auto":
            continue
        chosen = decisions.get(key)
        evidence = decisions.get(f"{key}_evidence") or {}
        note = " (unclear, the fallback)" if evidence.get("fallback") else ""
        parts.append(f"{key} auto → {chosen}{note}")
    return "; ".join(parts) if parts else None


def image_size_text(size: Tuple[int, int]) -> str:
    return f"{size[0]}×{size[1]}"
