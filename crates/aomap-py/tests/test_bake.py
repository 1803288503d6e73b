"""In-memory results against the `aomap` command: the same texels, bit for bit, for every
method; every dtype and memory layout the package accepts."""

import json

import numpy as np
import pytest
from PIL import Image

import aomap
from conftest import normal_map, quantise16, read_png16, run_cli, write_png

METHODS = ["differential", "horizon", "raytrace", "combined"]
# Small enough for raytrace; radius and rays trimmed to keep the suite quick.
FAST = {"radius": 12.0, "rays": 32, "directions": 8}


def cli_ao16(tmp_path, png, *args):
    out = tmp_path / f"cli_{len(list(tmp_path.iterdir()))}.png"
    run_cli(png, "-o", out, "--bits", "16", *args)
    return read_png16(out)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("kind", ["waves", "bumps"])
def test_array_equals_the_command_line_bit_for_bit(tmp_path, method, kind):
    normals = normal_map(kind, 80)
    png = write_png(tmp_path / "map_normal.png", normals)
    flags = [f"--method={method}", "--wrap=auto", "--radius=12", "--rays=32", "--directions=8"]
    expected = cli_ao16(tmp_path, png, *flags)
    # Decoded by Pillow, not by aomap.
    with Image.open(png) as im:
        ao = aomap.bake(im, method=method, wrap="auto", **FAST)
    assert ao.dtype == np.float32 and ao.shape == normals.shape[:2]
    assert ao.flags["C_CONTIGUOUS"] and ao.flags["OWNDATA"] is not None
    np.testing.assert_array_equal(quantise16(ao), expected)


def test_post_processing_and_conventions_match_the_command_line(tmp_path):
    normals = normal_map("bumps", 64)
    png = write_png(tmp_path / "b_nrm.png", normals)
    expected = cli_ao16(
        tmp_path, png, "--method=horizon", "--convention=directx", "--gamma=2.2",
        "--black=0.1", "--invert", "--radius=inf",
    )
    ao = aomap.bake(
        normals, method="horizon", convention="directx", gamma=2.2, black=0.1, invert=True,
        radius=float("inf"),
    )
    np.testing.assert_array_equal(quantise16(ao), expected)
    # "inf" as text, as on the command line and in presets.
    np.testing.assert_array_equal(
        aomap.bake(normals, method="horizon", convention="directx", gamma=2.2, black=0.1,
                   invert=True, radius="inf"),
        ao,
    )


def test_every_dtype_reads_the_same_normals():
    u8 = normal_map("waves", 64, np.uint8)
    reference = aomap.bake(u8, method="horizon", **FAST)
    as_float = u8.astype(np.float32) / 255
    signed = as_float * 2 - 1
    u16 = (u8.astype(np.uint32) * 257).astype(np.uint16)  # the same colours at 16 bits
    # The dtypes decode to normals an ulp apart, which the horizon layout's 16-bit fixed point
    # can round to neighbouring steps: the AO agrees within that step's effect (about 3e-5).
    for array in (as_float, as_float.astype(np.float64), signed, signed.astype(np.float64), u16):
        np.testing.assert_allclose(
            aomap.bake(array, method="horizon", **FAST), reference, atol=5e-5,
            err_msg=str(array.dtype),
        )


def test_every_layout_gives_the_same_bytes():
    base = normal_map("bumps", 64)
    reference = aomap.bake(base, method="combined", **FAST)
    rgba = np.concatenate([base, np.full(base.shape[:2] + (1,), 7, np.uint8)], axis=-1)
    big = np.zeros((128, 128, 3), np.uint8)
    big[::2, ::2] = base
    layouts = {
        "fortran": np.asfortranarray(base),
        "rgba (alpha ignored)": rgba,
        "strided view": big[::2, ::2],
        "negative strides": np.flip(np.flip(base, 0).copy(), 0),
        "channel-last view of a planar array": np.moveaxis(np.ascontiguousarray(np.moveaxis(base, -1, 0)), 0, -1),
        "read-only": np.frombuffer(base.tobytes(), np.uint8).reshape(base.shape),
        "nested list of float colours": (base / 255.0).tolist(),
    }
    for name, array in layouts.items():
        # Float colours decode an ulp away from the bytes (see the dtype test above).
        tolerance = 5e-5 if name.startswith("nested") else 0
        np.testing.assert_allclose(
            aomap.bake(array, method="combined", **FAST), reference, atol=tolerance, rtol=0,
            err_msg=name,
        )


def test_height_matches_aomap_height(tmp_path):
    normals = normal_map("waves", 64)
    png = write_png(tmp_path / "w_normal.png", normals)
    out = tmp_path / "h.png"
    run_cli("height", png, "-o", out)
    h = aomap.height(normals)
    assert h.dtype == np.float32 and h.shape == (64, 64)
    assert abs(float(h.mean())) < 1e-3
    span = h.max() - h.min()
    expected = read_png16(out).astype(np.int64)
    got = quantise16((h - h.min()) / span).astype(np.int64)
    assert np.abs(got - expected).max() <= 1


def test_bent_normals_are_the_files_and_unit_length(tmp_path):
    normals = normal_map("bumps", 48)
    bent = aomap.bent_normals(normals, method="horizon", **FAST)
    assert bent.shape == (48, 48, 3) and bent.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(bent, axis=-1), 1.0, atol=1e-3)
    assert (bent[..., 2] > 0).all()
    png = write_png(tmp_path / "b_normal.png", normals)
    out = tmp_path / "bent.png"
    run_cli(png, "-o", tmp_path / "ao.png", "--method=horizon", "--radius=12",
            "--directions=8", "--bent-normals-out", out)
    with Image.open(out) as im:
        written = np.asarray(im.convert("RGB")).astype(np.float64) / 255 * 2 - 1
    # 8-bit encoding: within half a step (1/255) of the float vectors.
    assert np.abs(written - bent).max() <= 1 / 255 + 1e-6
    with pytest.raises(ValueError, match="bent normals need method horizon or combined"):
        aomap.bent_normals(normals, method="differential")


def test_decisions_report_their_evidence(tmp_path):
    tiling = normal_map("waves", 96)
    d = aomap.decide(tiling, wrap="auto")
    assert d["convention"] == "opengl" and d["wrap"] == "repeat"
    assert d["wrap_evidence"]["horizontal"]["tiles"] is True
    assert d["convention_evidence"]["score"] > 0
    crop = normal_map("bumps", 96)
    assert aomap.decide(crop, wrap="auto")["wrap"] == "clamp"
    fixed = aomap.decide(tiling, wrap="clamp", convention="directx")
    assert fixed == {"convention": "directx", "convention_evidence": None, "wrap": "clamp",
                     "wrap_evidence": None}
    # The same decisions as the command line's JSON report.
    png = write_png(tmp_path / "w_normal.png", tiling)
    report = json.loads(run_cli(png, "-o", tmp_path / "o.png", "--wrap=auto",
                                "--method=horizon", "--json").stdout)
    assert report["decisions"]["wrap"] == d["wrap_evidence"]
    assert report["decisions"]["convention"] == d["convention_evidence"]


def test_a_mask_keeps_the_invalid_region_out(tmp_path):
    normals = normal_map("bumps", 64)
    mask = np.ones((64, 64), np.float32)
    mask[:, 40:] = 0
    ao = aomap.bake(normals, mask=mask, method="horizon", fill=0.25, **FAST)
    assert (ao[:, 40:] == np.float32(0.25)).all()
    as_u8 = aomap.bake(normals, mask=(mask * 255).astype(np.uint8), method="horizon",
                       fill=0.25, **FAST)
    np.testing.assert_array_equal(ao, as_u8)
    Image.fromarray((mask * 255).astype(np.uint8), "L").save(tmp_path / "mask.png")
    png = write_png(tmp_path / "m_normal.png", normals)
    expected = cli_ao16(tmp_path, png, "--method=horizon", "--radius=12", "--directions=8",
                        "--fill=0.25", "--mask", tmp_path / "mask.png")
    np.testing.assert_array_equal(quantise16(ao), expected)
    with pytest.raises(ValueError, match="mask"):
        aomap.bake(normals, mask=np.ones((8, 8)))


def test_a_height_map_array_gives_the_command_lines_ao(tmp_path):
    from conftest import height_and_gradient

    normals = normal_map("waves", 64)
    h, _, _ = height_and_gradient("waves", 64)
    unit = (h - h.min()) / (h.max() - h.min())
    h16 = np.round(unit * 65535).astype(np.uint16)
    Image.fromarray(h16).save(tmp_path / "w_height.png")
    png = write_png(tmp_path / "w_normal.png", normals)
    for method in ("horizon", "combined"):
        expected = cli_ao16(tmp_path, png, f"--method={method}", "--height", tmp_path / "w_height.png")
        from_array = aomap.bake(normals, method=method, height_map=h16)
        from_file = aomap.bake(normals, method=method, height_map=tmp_path / "w_height.png")
        np.testing.assert_array_equal(quantise16(from_array), expected)
        np.testing.assert_array_equal(from_array, from_file)
        assert not np.array_equal(from_array, aomap.bake(normals, method=method))
    report = aomap.bake_file(png, tmp_path / "r.png", method="horizon", height_map="auto")
    fit = report["decisions"]["height_map"]
    assert fit["found"] == "auto" and fit["used"] and fit["r"] > 0.9
    with pytest.raises(ValueError, match="aspect ratios differ"):
        aomap.bake(normals, method="horizon", height_map=h16[:32])
    # An array lies next to no file: auto (the default) integrates the normals.
    np.testing.assert_array_equal(
        aomap.bake(normals, method="horizon", height_map="auto"),
        aomap.bake(normals, method="horizon", height_map="none"),
    )
