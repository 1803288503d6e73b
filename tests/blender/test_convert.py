"""Tests of the add-on's modules that do not need Blender: pixel conversion, the 16-bit PNG,
names and reports (``convert``), and the properties made from the settings schema
(``schema``). They run in any Python with NumPy; the ones that compare with aomap itself need
the ``aomap`` package, and a few read PNGs back with Pillow."""

from __future__ import annotations

import math
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

from aomap_bake import convert, schema
from conftest import ADDON_DIR
from normalmaps import bump_normals, encode_rgb8


# Pixels -------------------------------------------------------------------------------------


def test_pixels_to_normals_flips_rows_to_top_down():
    h, w = 3, 2
    bottom_up = np.arange(h * w * 4, dtype=np.float32).reshape(h, w, 4)
    out = convert.pixels_to_normals(bottom_up.reshape(-1), w, h, 4)
    assert out.shape == (h, w, 4) and out.dtype == np.float32
    assert out.flags.c_contiguous
    np.testing.assert_array_equal(out, bottom_up[::-1])


def test_pixels_round_trip_through_ao_pixels():
    ao = np.random.default_rng(3).random((5, 7)).astype(np.float32)
    flat = convert.ao_to_pixels(ao)
    assert flat.dtype == np.float32 and flat.shape == (5 * 7 * 4,)
    back = convert.pixels_to_normals(flat, 7, 5, 4)
    for c in range(3):
        np.testing.assert_array_equal(back[..., c], ao)
    assert (back[..., 3] == 1).all()


@pytest.mark.parametrize(
    "args, message",
    [
        ((np.zeros(0), 0, 0, 4), "empty"),
        ((np.zeros(8), 2, 2, 2), "2 channels"),
        ((np.zeros(15), 2, 2, 4), "holds 15 values"),
    ],
)
def test_pixels_to_normals_refuses_what_is_not_a_normal_map(args, message):
    with pytest.raises(ValueError, match=message):
        convert.pixels_to_normals(*args)


# 16-bit PNG ---------------------------------------------------------------------------------


def test_quantize16_rounds_like_aomap():
    v = np.array([0, 1, 0.5 / 65535, 1.5 / 65535, -0.2, 1.7, np.nan, 0.25], dtype=np.float32)
    got = convert.quantize16(v)
    scaled = np.clip(np.nan_to_num(v, nan=0), 0, 1).astype(np.float32) * np.float32(65535)
    # Rust's f32::round: halves away from zero.
    expected = [int(math.floor(float(s) + 0.5)) for s in scaled]
    assert got.dtype == np.uint16
    assert got.tolist() == expected
    assert got.tolist()[:2] == [0, 65535] and got[6] == 0


def test_png16_is_a_16_bit_grey_png_with_the_mark():
    pil = pytest.importorskip("PIL.Image")
    ao = np.linspace(0, 1, 6 * 9, dtype=np.float32).reshape(6, 9)
    data = convert.encode_png16(ao, "aomap_bake test")
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
    assert (width, height, depth, colour) == (9, 6, 16, 0)
    import io

    img = pil.open(io.BytesIO(data))
    assert img.size == (9, 6)
    np.testing.assert_array_equal(np.array(img).astype(np.uint16), convert.quantize16(ao))
    assert img.info.get("Software") == "aomap_bake test"


def test_png16_equals_aomap_16_bit_output(tmp_path):
    """The add-on's 16-bit PNG holds the same values as the file ``aomap --bits 16`` writes
    for the same AO."""
    aomap = pytest.importorskip("aomap")
    pil = pytest.importorskip("PIL.Image")
    rgb = encode_rgb8(bump_normals())
    src = tmp_path / "bumps_normal.png"
    pil.fromarray(rgb).save(src)
    report = aomap.bake_file(src, tmp_path / "cli_ao.png", bits=16, method="combined")
    assert report["output"].endswith("cli_ao.png")
    reference = np.array(pil.open(tmp_path / "cli_ao.png")).astype(np.uint16)
    ours = tmp_path / "ours_ao.png"
    convert.save_png16(str(ours), aomap.bake(rgb, method="combined"))
    np.testing.assert_array_equal(np.array(pil.open(ours)).astype(np.uint16), reference)


def test_save_png16_replaces_only_its_own_files(tmp_path):
    target = tmp_path / "a_ao.png"
    ao = np.full((4, 4), 0.25, np.float32)
    convert.save_png16(str(target), ao)
    assert convert.written_by_addon(target)
    first = target.read_bytes()
    convert.save_png16(str(target), ao * 2)  # its own file: replaced
    assert target.read_bytes() != first

    foreign = tmp_path / "b_ao.png"
    foreign.write_bytes(b"not written by the add-on")
    with pytest.raises(FileExistsError, match="not written by the aomap add-on"):
        convert.save_png16(str(foreign), ao)
    assert foreign.read_bytes() == b"not written by the add-on"
    # A PNG from elsewhere (no mark) is protected too.
    other_png = tmp_path / "c_ao.png"
    other_png.write_bytes(convert.encode_png16(ao, mark="another tool"))
    assert not convert.written_by_addon(other_png)
    with pytest.raises(FileExistsError):
        convert.save_png16(str(other_png), ao)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_ao.png", "b_ao.png", "c_ao.png"]


def test_png_text_of_unreadable_files_is_empty(tmp_path):
    assert convert.png_text(tmp_path / "missing.png") == {}
    (tmp_path / "short.png").write_bytes(b"\x89PNG\r\n\x1a\n\0\0")
    assert convert.png_text(tmp_path / "short.png") == {}


# Names and reports --------------------------------------------------------------------------


def test_names():
    assert convert.ao_image_name("bricks_normal.png") == "bricks_normal_ao"
    assert convert.ao_image_name("bricks_normal") == "bricks_normal_ao"
    assert convert.ao_image_name("v1.2") == "v1.2_ao"
    assert convert.ao_image_name("Rock.EXR", "_occ") == "Rock_occ"


def test_describe_decisions():
    decisions = {
        "convention": "directx",
        "convention_evidence": {"fallback": False},
        "wrap": "repeat",
        "wrap_evidence": {"fallback": True},
    }
    both = convert.describe_decisions(decisions, {"convention": "auto", "wrap": "auto"})
    assert both == "convention auto → directx; wrap auto → repeat (unclear, the fallback)"
    assert convert.describe_decisions(decisions, {"convention": "auto", "wrap": "clamp"}) == (
        "convention auto → directx"
    )
    assert convert.describe_decisions({}, {"convention": "opengl", "wrap": "clamp"}) is None


# Schema -------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, bounds",
    [
        ("", schema.Bounds()),
        ("> 0", schema.Bounds(minimum=0.0, min_exclusive=True)),
        ("≥ 0", schema.Bounds(minimum=0.0)),
        (">= 1", schema.Bounds(minimum=1.0)),
        ("< 2.5", schema.Bounds(maximum=2.5, max_exclusive=True)),
        ("> 0, or inf", schema.Bounds(minimum=0.0, min_exclusive=True, infinity=True)),
        ("0 to 1", schema.Bounds(minimum=0.0, maximum=1.0)),
        ("1 to 4096", schema.Bounds(minimum=1.0, maximum=4096.0)),
        ("(0, 1]", schema.Bounds(minimum=0.0, maximum=1.0, min_exclusive=True)),
        ("[-1, 1)", schema.Bounds(minimum=-1.0, maximum=1.0, max_exclusive=True)),
        ("odd numbers only", schema.Bounds()),
    ],
)
def test_parse_range(text, bounds):
    assert schema.parse_range(text) == bounds


def test_next_float32():
    tiny = schema.next_float32(0.0, math.inf)
    assert 0 < tiny < 1e-44
    up = schema.next_float32(1.0, math.inf)
    assert up == 1.0 + 2.0**-23
    assert schema.next_float32(1.0, -math.inf) == 1.0 - 2.0**-24
    assert schema.next_float32(-1.0, math.inf) == -1.0 + 2.0**-24


FAKE_SPECS = [
    {"name": "method", "kind": "choice", "default": "a", "choices": ["a", "b"], "help": "Method.",
     "range": "", "methods": ["a", "b"], "group": "G"},
    {"name": "size", "kind": "float", "default": 2.0, "choices": [], "help": "Size.",
     "range": "> 0", "methods": ["b"], "group": "G"},
    {"name": "count", "kind": "int", "default": 3, "choices": [], "help": "Count.",
     "range": "1 to 9", "methods": ["a", "b"], "group": "G"},
    {"name": "depth", "kind": "choice", "default": 8, "choices": ["8", "16"], "help": "Bits.",
     "range": "", "methods": ["a", "b"], "group": "G"},
    {"name": "flag", "kind": "bool", "default": False, "choices": [], "help": "Flag.",
     "range": "", "methods": [], "group": "G"},
    {"name": "name_suffix", "kind": "text", "default": "_x", "choices": [], "help": "Suffix.",
     "range": "", "methods": [], "group": "G"},
]


def test_property_definitions_from_a_schema():
    keys = ["method", "size", "count", "depth", "flag", "name_suffix"]
    defs = {d.attr: d for d in schema.property_definitions(FAKE_SPECS, keys)}
    assert list(defs) == keys
    m = defs["method"]
    assert m.function == "EnumProperty"
    assert m.keywords["items"] == [("a", "a", "Method: a"), ("b", "b", "Method: b")]
    assert m.keywords["default"] == "a" and m.keywords["name"] == "Method"
    s = defs["size"]
    assert s.function == "FloatProperty" and s.keywords["default"] == 2.0
    assert 0 < s.keywords["min"] < 1e-44 and "max" not in s.keywords
    assert s.keywords["description"] == "Size (> 0). Read by: b."
    c = defs["count"]
    assert (c.function, c.keywords["min"], c.keywords["max"]) == ("IntProperty", 1, 9)
    d = defs["depth"]
    assert d.keywords["default"] == "8" and [i[0] for i in d.keywords["items"]] == ["8", "16"]
    assert defs["flag"].function == "BoolProperty" and defs["flag"].keywords["default"] is False
    assert defs["name_suffix"].function == "StringProperty"
    assert defs["name_suffix"].keywords["name"] == "Name Suffix"
    assert schema.settings_keywords({"depth": "16", "method": "b"}, FAKE_SPECS) == {
        "depth": 16,
        "method": "b",
    }
    assert schema.read_by(FAKE_SPECS[1], "a") is False
    assert schema.read_by(FAKE_SPECS[1], "b") is True
    assert schema.read_by(FAKE_SPECS[4], "a") is True


def test_property_definitions_refuse_what_blender_cannot_hold():
    with pytest.raises(KeyError, match="no setting 'missing'"):
        schema.property_definitions(FAKE_SPECS, ["missing"])
    bad = dict(FAKE_SPECS[1], default=math.inf)
    with pytest.raises(ValueError, match="does not fit a Blender float"):
        schema.property_definition(bad)
    dup = dict(FAKE_SPECS[0], choices=["a", "a"])
    with pytest.raises(ValueError, match="duplicate choices"):
        schema.property_definition(dup)
    with pytest.raises(ValueError, match="no Blender property"):
        schema.property_definition(dict(FAKE_SPECS[0], kind="colour"))


def test_every_setting_of_aomap_becomes_a_property():
    """All of aomap's settings (not only the panel's) convert, so adding one to the panel is
    a matter of listing its key; the panel's are the ones the issue names."""
    aomap = pytest.importorskip("aomap")
    specs = aomap.specs()
    assert schema.MAIN_SETTINGS == [
        "method", "radius", "strength", "convention", "wrap", "black", "white", "gamma",
    ]
    defs = schema.property_definitions(specs, [s["name"] for s in specs])
    by_name = {s["name"]: s for s in specs}
    for d in defs:
        spec = by_name[d.attr]
        kw = d.keywords
        assert kw["description"].startswith(spec["help"].rstrip("."))
        if spec["kind"] == "choice":
            assert [i[0] for i in kw["items"]] == [str(c) for c in spec["choices"]]
            assert kw["default"] == str(spec["default"])
        else:
            assert kw["default"] == spec["default"]
    radius = next(d for d in defs if d.attr == "radius")
    assert radius.keywords["min"] > 0 and "Type inf for no limit." in radius.keywords["description"]
    # Blender clamps an entered inf to its largest float; aomap gets inf back.
    assert schema.settings_keywords({"radius": schema.FLOAT32_MAX}, specs) == {"radius": math.inf}
    assert schema.settings_keywords({"radius": 5.0}, specs) == {"radius": 5.0}
    assert schema.settings_keywords({"strength": schema.FLOAT32_MAX}, specs) == {
        "strength": schema.FLOAT32_MAX
    }
    # The schema's defaults, through the properties, give aomap's default settings.
    values = {d.attr: d.keywords["default"] for d in defs}
    settings = aomap.Settings(**schema.settings_keywords(values, specs))
    assert settings.to_dict() == aomap.Settings().to_dict()


def test_bpy_free_modules_do_not_import_bpy():
    code = (
        "import sys; sys.path.insert(0, %r)\n"
        "import aomap_bake, aomap_bake.schema, aomap_bake.convert\n"
        "assert 'bpy' not in sys.modules, 'bpy was imported'\n"
    ) % str(ADDON_DIR)
    subprocess.run([sys.executable, "-c", code], check=True)


def test_docs_settings_table_is_current():
    """docs/blender.md lists the panel's settings as the schema describes them
    (``python integrations/blender/settings_table.py`` rewrites the table)."""
    pytest.importorskip("aomap")
    res = subprocess.run(
        [sys.executable, str(ADDON_DIR / "settings_table.py"), "--check"],
        capture_output=True, text=True,
    )
    assert res.returncode == 0, res.stderr
