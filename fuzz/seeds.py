#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets: a few small files of each format.

Run from anywhere: `python3 fuzz/seeds.py` (needs Pillow). It fills `fuzz/corpus/<target>/`
with files named `seed-*`, leaving whatever the fuzzer has added; `decode` gets every format's
seeds, `settings` two presets and a JSON object, `pipeline` none (it starts empty). Pillow writes PNG, JPEG, BMP,
WebP, TGA and the integer TIFFs; float TIFF, OpenEXR and DDS, which Pillow does not write (or
not as normal maps), are written here byte by byte.
"""

import io
import json
import math
import struct
from pathlib import Path

from PIL import Image

CORPUS = Path(__file__).resolve().parent / "corpus"


def normal(x, y):
    """A bumpy unit normal, components in [-1, 1]."""
    nx = math.sin(x * 0.9) * 0.5
    ny = math.cos(y * 0.7) * 0.4
    return nx, ny, math.sqrt(max(0.0, 1.0 - nx * nx - ny * ny))


def rgb8(w, h):
    img = Image.new("RGB", (w, h))
    img.putdata(
        [tuple(round((c + 1) * 127.5) for c in normal(x, y)) for y in range(h) for x in range(w)]
    )
    return img


def saved(img, fmt, **kw):
    out = io.BytesIO()
    img.save(out, fmt, **kw)
    return out.getvalue()


def tiff_float(w, h, channels, e="<"):
    """An uncompressed TIFF of 32-bit float samples, one strip; `e` is the byte order."""
    data = b"".join(
        struct.pack(e + "f", c)
        for y in range(h)
        for x in range(w)
        for c in normal(x, y)[:channels]
    )
    entries = []  # (tag, type, count, value-or-offset bytes)
    extra = b""
    base = 8 + 2 + 12 * 10 + 4  # header, IFD entry count, 10 entries, next-IFD offset
    data_at = base + 2 * channels * 2

    def shorts(values):
        nonlocal extra
        if len(values) <= 2:
            return struct.pack(e + "2H", *(list(values) + [0] * (2 - len(values))))
        at = base + len(extra)
        extra += struct.pack(f"{e}{len(values)}H", *values)
        return struct.pack(e + "I", at)

    entries.append((256, 3, 1, struct.pack(e + "HH", w, 0)))
    entries.append((257, 3, 1, struct.pack(e + "HH", h, 0)))
    entries.append((258, 3, channels, shorts([32] * channels)))
    entries.append((259, 3, 1, struct.pack(e + "HH", 1, 0)))
    entries.append((262, 3, 1, struct.pack(e + "HH", 2 if channels == 3 else 1, 0)))
    entries.append((273, 4, 1, struct.pack(e + "I", data_at)))
    entries.append((277, 3, 1, struct.pack(e + "HH", channels, 0)))
    entries.append((278, 3, 1, struct.pack(e + "HH", h, 0)))
    entries.append((279, 4, 1, struct.pack(e + "I", len(data))))
    entries.append((339, 3, channels, shorts([3] * channels)))
    extra = extra.ljust(data_at - base, b"\0")
    ifd = struct.pack(e + "H", len(entries))
    for tag, typ, count, value in entries:
        ifd += struct.pack(e + "HHI", tag, typ, count) + value
    ifd += struct.pack(e + "I", 0)
    return (b"II*\0" if e == "<" else b"MM\0*") + struct.pack(e + "I", 8) + ifd + extra + data


def exr(w, h, channels, pixel_type):
    """An uncompressed scanline OpenEXR file; pixel_type 1 = half, 2 = float."""

    def attr(name, typ, value):
        return name.encode() + b"\0" + typ.encode() + b"\0" + struct.pack("<i", len(value)) + value

    names = sorted(channels)
    chlist = b"".join(n.encode() + b"\0" + struct.pack("<i4xii", pixel_type, 1, 1) for n in names)
    header = (
        attr("channels", "chlist", chlist + b"\0")
        + attr("compression", "compression", b"\0")
        + attr("dataWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
        + attr("displayWindow", "box2i", struct.pack("<4i", 0, 0, w - 1, h - 1))
        + attr("lineOrder", "lineOrder", b"\0")
        + attr("pixelAspectRatio", "float", struct.pack("<f", 1.0))
        + attr("screenWindowCenter", "v2f", struct.pack("<2f", 0.0, 0.0))
        + attr("screenWindowWidth", "float", struct.pack("<f", 1.0))
        + b"\0"
    )
    code = "<e" if pixel_type == 1 else "<f"
    rows = []
    for y in range(h):
        line = b""
        for name in names:
            k = "RGBY".index(name) % 3
            line += b"".join(struct.pack(code, normal(x, y)[k] * 0.5 + 0.5) for x in range(w))
        rows.append(struct.pack("<ii", y, len(line)) + line)
    start = 8 + len(header) + 8 * h
    offsets, at = b"", start
    for row in rows:
        offsets += struct.pack("<Q", at)
        at += len(row)
    return b"v/1\x01" + struct.pack("<I", 2) + header + offsets + b"".join(rows)


def dds(w, h, fourcc=None, dxgi=None, masks=None, bits=32, data=b""):
    head = bytearray(128)
    head[:4] = b"DDS "
    struct.pack_into("<5I", head, 4, 124, 0x1007, h, w, 0)
    struct.pack_into("<I", head, 76, 32)
    if masks is not None:
        flags = 0x40 | (0x1 if masks[3] else 0)
        struct.pack_into("<III4I", head, 80, flags, 0, bits, *masks)
    else:
        struct.pack_into("<I", head, 80, 0x4)
        head[84:88] = b"DX10" if dxgi is not None else fourcc
    struct.pack_into("<I", head, 108, 0x1000)
    ext = struct.pack("<5I", dxgi, 3, 0, 1, 0) if dxgi is not None else b""
    return bytes(head) + ext + data


def dds_seeds():
    w = h = 8
    blocks = (w // 4) * (h // 4)
    bc1 = bytes.fromhex("f8ffe0071b1b1b1b") * blocks
    bc3 = (bytes.fromhex("ff00492492492492") + bytes.fromhex("f8ffe0071b1b1b1b")) * blocks
    bc5 = bytes.fromhex("c040492492492492") * 2 * blocks
    bc7 = bytes.fromhex("40c0ff3f0000fcff0300000000000000") * blocks
    bgra = b"".join(
        bytes([round((c + 1) * 127.5) for c in reversed(normal(x, y))]) + b"\xff"
        for y in range(h)
        for x in range(w)
    )
    return {
        "bc1": dds(w, h, fourcc=b"DXT1", data=bc1),
        "bc3": dds(w, h, fourcc=b"DXT5", data=bc3),
        "bc5": dds(w, h, fourcc=b"ATI2", data=bc5),
        "bc7": dds(w, h, dxgi=98, data=bc7),
        "bgra8": dds(w, h, masks=(0xFF0000, 0xFF00, 0xFF, 0xFF000000), data=bgra),
        # The target's own short form: format 12 (BC7), 8 x 8, then the blocks.
        "short-bc7": bytes([12, 7, 7, 0]) + bc7,
        "short-bc1": bytes([0, 7, 7, 0]) + bc1,
    }


def multipart(name, payload, field="file"):
    boundary = b"aomapfuzz"
    return (
        b"--" + boundary + b"\r\n"
        + b'Content-Disposition: form-data; name="' + field.encode() + b'"; filename="'
        + name.encode() + b'"\r\nContent-Type: application/octet-stream\r\n\r\n'
        + payload + b"\r\n--" + boundary + b"--\r\n"
    )


def main():
    n = rgb8(8, 8)
    grey = Image.new("L", (8, 8))
    grey.putdata([(x * 31 + y * 17) % 256 for y in range(8) for x in range(8)])
    grey16 = grey.convert("I;16")
    rgba = n.convert("RGBA")
    la = Image.merge("LA", (n.getchannel(0), n.getchannel(1)))
    palette = n.convert("P", palette=Image.Palette.ADAPTIVE, colors=16)
    float_grey = grey.convert("F")
    seeds = {
        "png": {
            "rgb8": saved(n, "PNG"),
            "rgba8": saved(rgba, "PNG"),
            "la8": saved(la, "PNG"),
            "grey16": saved(grey16, "PNG"),
            "palette": saved(palette, "PNG"),
            "optimized": saved(rgb8(13, 5), "PNG", optimize=True),
        },
        "jpeg": {
            "baseline": saved(n, "JPEG", quality=90),
            "progressive": saved(n, "JPEG", quality=75, progressive=True),
            "grey": saved(grey, "JPEG"),
            "subsampled": saved(rgb8(17, 9), "JPEG", subsampling=2),
        },
        "tga": {
            "rgb": saved(n, "TGA"),
            "rle": saved(rgba, "TGA", compression="tga_rle"),
            "grey": saved(grey, "TGA"),
            "palette": saved(palette, "TGA"),
        },
        "tiff": {
            "rgb8": saved(n, "TIFF"),
            "rgb8-lzw": saved(n, "TIFF", compression="tiff_lzw"),
            "rgb8-deflate": saved(n, "TIFF", compression="tiff_adobe_deflate"),
            "grey16": saved(grey16, "TIFF"),
            "float-grey": saved(float_grey, "TIFF"),
            "float-rgb": tiff_float(8, 8, 3),
            "float-rg": tiff_float(4, 4, 2),
            "float-rgb-be": tiff_float(4, 4, 3, ">"),
        },
        "bmp": {
            "rgb": saved(n, "BMP"),
            "palette": saved(palette, "BMP"),
            "grey": saved(grey, "BMP"),
            "rgba": saved(rgba, "BMP"),
        },
        "webp": {
            "lossy": saved(n, "WEBP", quality=80),
            "lossless": saved(n, "WEBP", lossless=True),
            "alpha": saved(rgba, "WEBP", quality=50),
        },
        "exr": {
            "rgb-half": exr(8, 8, "RGB", 1),
            "rgb-float": exr(4, 4, "RGB", 2),
            "rg-half": exr(4, 4, "RG", 1),
            "y-float": exr(4, 4, "Y", 2),
        },
        "dds": dds_seeds(),
    }
    # `decode` sniffs the format itself: every format's seeds (the DDS short forms excepted).
    seeds["decode"] = {
        f"{fmt}-{name}": data
        for fmt, files in seeds.items()
        for name, data in files.items()
        if not name.startswith("short-")
    }
    seeds["settings"] = {
        "preset": b'method = "horizon"\nradius = 24.0\ndirections = 12\n\n'
        b"[post]\ngamma = 1.5\ninvert = false\n\n[output]\nbits = 16\n",
        "preset-combined": b'method = "combined"\nmix = 0.25\nwrap = "clamp"\n',
        "json": json.dumps(
            {"method": "raytrace", "rays": 64, "post": {"black": 0.1}, "output": {"bits": 8}}
        ).encode(),
    }
    png = seeds["png"]["rgb8"]
    seeds["server"] = {
        "upload-raw": b"\x00" + png,
        "upload-multipart": b"\x01" + multipart("n.png", png),
        "ao-proxy": b"\x02" + json.dumps({"method": "horizon", "strength": 2}).encode(),
        "ao-full": b"\x03" + json.dumps({"method": "raytrace", "rays": 8}).encode(),
        "download-exr": bytes([4 + 9]) + json.dumps({"output": {"bits": 16}}).encode(),
        "export": b"\x05" + json.dumps({"method": "combined", "mix": 0.5}).encode(),
        "import": b"\x06" + b'method = "differential"\nstrength = 1.5\n',
        "height": b"\x07" + saved(grey, "PNG"),
        "mask": b"\x08" + saved(grey.resize((16, 16)), "PNG"),
    }
    for target, files in seeds.items():
        folder = CORPUS / target
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in files.items():
            (folder / f"seed-{name}").write_bytes(data)
        print(f"{target}: {len(files)} seeds")


if __name__ == "__main__":
    main()
