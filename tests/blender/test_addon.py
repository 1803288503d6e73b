"""Tests of the add-on inside Blender, headless, with Blender as a Python module (``bpy``).

The operator runs through ``bpy.ops`` in an Image Editor or a Shader Editor (a context
override on the default screen's largest area), on normal maps computed from analytic bumps,
and its AO must equal ``aomap.bake`` on the same pixels with the same settings.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

bpy = pytest.importorskip("bpy")
aomap = pytest.importorskip("aomap")
pil = pytest.importorskip("PIL.Image")

import aomap_bake  # noqa: E402
from aomap_bake import baking, convert, schema  # noqa: E402
from conftest import ADDON_DIR  # noqa: E402
from normalmaps import bump_normals, encode_rgb8, encode_rgb16, write_png_rgb16  # noqa: E402


@pytest.fixture(scope="module", autouse=True)
def addon():
    aomap_bake.register()
    yield
    aomap_bake.unregister()


@pytest.fixture(autouse=True)
def empty_file():
    """Each test starts from an empty file: no images, objects or materials."""
    bpy.ops.wm.read_homefile(use_empty=True)
    yield


def load_normal_map(folder: Path, name: str = "bumps_normal", directx: bool = False):
    path = folder / f"{name}.png"
    pil.fromarray(encode_rgb8(bump_normals(directx=directx))).save(path)
    image = bpy.data.images.load(str(path))
    image.colorspace_settings.name = "Non-Color"
    return image


def top_down(image) -> np.ndarray:
    """The image's pixels, H×W×4 top-down."""
    flat = np.empty(len(image.pixels), dtype=np.float32)
    image.pixels.foreach_get(flat)
    return convert.pixels_to_normals(flat, image.size[0], image.size[1], image.channels)


def settings_of(scene) -> "aomap.Settings":
    group = scene.aomap_bake
    values = {k: getattr(group, k) for k in schema.MAIN_SETTINGS}
    return aomap.Settings(**schema.settings_keywords(values, aomap.specs()))


@contextlib.contextmanager
def editor(kind: str, ui_type: str = ""):
    """A context with the screen's largest area turned into the editor ``kind``."""
    window = bpy.context.window
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    area.type = kind
    if ui_type:
        area.ui_type = ui_type
    region = next(r for r in area.regions if r.type == "WINDOW")
    with bpy.context.temp_override(window=window, area=area, region=region):
        yield area.spaces.active


def plane_with_material(name: str = "Bricks"):
    bpy.ops.mesh.primitive_plane_add()
    obj = bpy.context.active_object
    material = bpy.data.materials.new(name)
    if material.node_tree is None:
        material.use_nodes = True
    obj.data.materials.append(material)
    return obj, material


# Settings -----------------------------------------------------------------------------------


def test_panel_properties_match_the_schema():
    rna = bpy.types.Scene.bl_rna.properties["aomap_bake"].fixed_type.properties
    specs = {s["name"]: s for s in aomap.specs()}
    for key in schema.MAIN_SETTINGS:
        spec, prop = specs[key], rna[key]
        assert prop.name == schema.display_name(key)
        assert prop.description.startswith(spec["help"].rstrip("."))
        if spec["kind"] == "choice":
            assert prop.type == "ENUM"
            assert [i.identifier for i in prop.enum_items] == [str(c) for c in spec["choices"]]
            assert prop.default == str(spec["default"])
        else:
            assert prop.type == "FLOAT"
            assert prop.default == pytest.approx(spec["default"], rel=1e-7)
    assert 0 < rna["radius"].hard_min < 1e-30
    assert 0 < rna["gamma"].hard_min < 1e-30
    assert rna["strength"].hard_min == 0
    assert "Read by: horizon, raytrace, combined." in rna["radius"].description
    # A new scene's settings are aomap's defaults.
    assert settings_of(bpy.context.scene).to_dict() == aomap.Settings().to_dict()
    # "inf" typed into the radius field (Blender clamps it) reaches aomap as inf.
    group = bpy.context.scene.aomap_bake
    group.radius = float("inf")
    from aomap_bake import properties

    assert properties.make_settings(group).radius == float("inf")


def test_panel_draws_every_setting():
    """The panel's draw code, with a recording layout: every main setting and option is
    drawn, those the method does not read dimmed."""

    class Recorder:
        def __init__(self, log):
            self.log, self.active, self.enabled = log, True, True

        def _child(self, *args, **kwargs):
            child = Recorder(self.log)
            child.active = self.active
            return child

        column = row = box = _child

        def prop(self, data, name, **kwargs):
            self.log.append((name, self.active))

        def label(self, **kwargs):
            pass

        def operator(self, idname, **kwargs):
            self.log.append((idname, self.enabled))

        def separator(self, **kwargs):
            pass

    from aomap_bake import properties, ui

    log = []
    group = bpy.context.scene.aomap_bake
    group.method = "differential"
    ui.draw_settings(Recorder(log), group)
    drawn = dict(log)
    assert list(drawn) == schema.MAIN_SETTINGS + properties.OPTION_NAMES
    assert drawn["radius"] is False and drawn["strength"] is True
    group.method = "horizon"
    log.clear()
    ui.draw_settings(Recorder(log), group)
    assert dict(log)["radius"] is True and dict(log)["strength"] is False


# The operator -------------------------------------------------------------------------------


def test_bake_in_the_image_editor(tmp_path, capfd):
    source = load_normal_map(tmp_path)
    scene = bpy.context.scene
    s = scene.aomap_bake
    s.method, s.radius, s.strength = "combined", 12.0, 2.5
    s.convention, s.wrap = "auto", "auto"
    s.black, s.white, s.gamma = 0.05, 0.95, 1.3
    with editor("IMAGE_EDITOR") as space:
        space.image = source
        assert bpy.ops.aomap.bake_ao() == {"FINISHED"}
        shown = space.image
    ao_image = bpy.data.images["bumps_normal_ao"]
    assert shown == ao_image, "the editor shows the AO after the bake"
    assert tuple(ao_image.size) == tuple(source.size)
    assert ao_image.is_float and ao_image.colorspace_settings.name == "Non-Color"
    assert ao_image.packed_file is not None and ao_image.use_fake_user
    assert ao_image[baking.SOURCE_PROP] == source.name

    expected = aomap.bake(top_down(source), settings_of(scene))
    got = top_down(ao_image)
    np.testing.assert_array_equal(got[..., 0], expected)
    np.testing.assert_array_equal(got[..., 1], expected)
    assert (got[..., 3] == 1).all()
    assert expected.min() < 0.9, "the bumps occlude"
    out = capfd.readouterr().out
    assert "Baked bumps_normal_ao (56×48, combined)" in out
    assert "convention auto → opengl" in out and "wrap auto → " in out


def test_baking_again_updates_the_same_image(tmp_path):
    source = load_normal_map(tmp_path)
    _, material = plane_with_material()
    scene = bpy.context.scene
    scene.aomap_bake.wiring = "MULTIPLY"
    bpy.ops.aomap.bake_ao(image=source.name, material=material.name)
    first = bpy.data.images["bumps_normal_ao"]
    tex = material.node_tree.nodes[baking.AO_NODE]
    assert tex.image == first
    scene.aomap_bake.strength = 4.0
    with editor("IMAGE_EDITOR") as space:
        space.image = first  # the AO is shown: baking again re-bakes its source
        bpy.ops.aomap.bake_ao(material=material.name)
    ao_images = [i for i in bpy.data.images if i.name.startswith("bumps_normal_ao")]
    assert [i.name for i in ao_images] == ["bumps_normal_ao"]
    second = ao_images[0]
    assert tex.image == second, "the material's node now shows the new AO"
    np.testing.assert_array_equal(
        top_down(second)[..., 0], aomap.bake(top_down(source), settings_of(scene))
    )
    nodes = [n.name for n in material.node_tree.nodes]
    assert nodes.count(baking.AO_NODE) == 1 and nodes.count(baking.MULTIPLY_NODE) == 1


def test_auto_convention_sees_rows_top_down(tmp_path):
    """The detected convention shows that the rows reach aomap top-down: flipped rows would
    swap OpenGL and DirectX."""
    gl = load_normal_map(tmp_path, "gl_normal")
    dx = load_normal_map(tmp_path, "dx_normal", directx=True)
    settings = aomap.Settings(convention="auto", method="horizon")
    r_gl = baking.bake_image(gl, settings)
    r_dx = baking.bake_image(dx, settings)
    assert r_gl.decisions["convention"] == "opengl"
    assert r_dx.decisions["convention"] == "directx"
    assert "convention auto → directx" in r_dx.summary
    # With the right convention each, the two maps have the same AO.
    np.testing.assert_allclose(top_down(r_gl.image)[..., 0], top_down(r_dx.image)[..., 0], atol=2e-3)


def test_save_next_to_source(tmp_path):
    source = load_normal_map(tmp_path)
    s = bpy.context.scene.aomap_bake
    s.save_next_to_source, s.method = True, "horizon"
    bpy.ops.aomap.bake_ao(image=source.name)
    target = tmp_path / "bumps_ao.png"
    assert convert.written_by_addon(target)
    expected = aomap.bake(top_down(source), settings_of(bpy.context.scene))
    on_disk = np.array(pil.open(target)).astype(np.uint16)
    np.testing.assert_array_equal(on_disk, convert.quantize16(expected))
    image = bpy.data.images["bumps_normal_ao"]
    assert Path(bpy.path.abspath(image.filepath)) == target and image.packed_file is None
    assert image.colorspace_settings.name == "Non-Color"
    assert np.abs(top_down(image)[..., 0] - expected).max() <= 1 / 65535

    # Its own file is replaced by a new bake.
    s.gamma = 2.0
    bpy.ops.aomap.bake_ao(image=source.name)
    again = np.array(pil.open(target)).astype(np.uint16)
    assert not np.array_equal(again, on_disk)
    expected = aomap.bake(top_down(source), settings_of(bpy.context.scene))
    np.testing.assert_array_equal(again, convert.quantize16(expected))
    image = bpy.data.images["bumps_normal_ao"]
    assert np.abs(top_down(image)[..., 0] - expected).max() <= 1 / 65535
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bumps_ao.png", "bumps_normal.png"]


def test_save_never_replaces_a_file_it_did_not_write(tmp_path, capfd):
    source = load_normal_map(tmp_path)
    foreign = tmp_path / "bumps_ao.png"
    pil.fromarray(np.full((4, 4), 7, np.uint8)).save(foreign)
    before = foreign.read_bytes()
    bpy.context.scene.aomap_bake.save_next_to_source = True
    assert bpy.ops.aomap.bake_ao(image=source.name) == {"FINISHED"}
    assert foreign.read_bytes() == before
    image = bpy.data.images["bumps_normal_ao"]
    assert image.packed_file is not None, "the AO is kept in the .blend instead"
    assert "was not written by the aomap add-on" in capfd.readouterr().out


def test_a_float_normal_map_that_is_not_non_color_gets_a_warning(tmp_path):
    path = tmp_path / "deep_normal.png"
    rgb16 = encode_rgb16(bump_normals())
    write_png_rgb16(path, rgb16)
    image = bpy.data.images.load(str(path))
    assert image.is_float and not image.colorspace_settings.is_data
    result = baking.bake_image(image, aomap.Settings())
    assert any("is not Non-Color" in w for w in result.warnings)
    image.colorspace_settings.name = "Non-Color"
    result = baking.bake_image(image, aomap.Settings())
    assert not result.warnings
    # Read as data, the 16-bit normals are the analytic ones to 16-bit precision.
    assert np.abs(top_down(image)[..., :3] - rgb16 / 65535.0).max() < 1e-4


def test_an_unrelated_image_of_the_name_is_kept(tmp_path):
    source = load_normal_map(tmp_path)
    mine = bpy.data.images.new("bumps_normal_ao", 4, 4)
    result = baking.bake_image(source, aomap.Settings())
    assert result.image != mine and result.image.name.startswith("bumps_normal_ao.")
    assert tuple(mine.size) == (4, 4)
    assert any("did not make" in w for w in result.warnings)


def test_shader_editor_wires_gltf_occlusion_and_multiply(tmp_path):
    source = load_normal_map(tmp_path)
    obj, material = plane_with_material()
    tree = material.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image = source
    normal_map = tree.nodes.new("ShaderNodeNormalMap")
    tree.links.new(tex.outputs["Color"], normal_map.inputs["Color"])
    tree.links.new(normal_map.outputs["Normal"], bsdf.inputs["Normal"])
    albedo = tree.nodes.new("ShaderNodeRGB")
    tree.links.new(albedo.outputs[0], bsdf.inputs["Base Color"])
    tree.nodes.active = tex
    bpy.context.scene.aomap_bake.wiring = "BOTH"

    with editor("NODE_EDITOR", "ShaderNodeTree") as space:
        assert space.node_tree == tree
        assert bpy.ops.aomap.bake_ao() == {"FINISHED"}
        assert bpy.ops.aomap.bake_ao() == {"FINISHED"}  # twice: the nodes are reused
    ao_image = bpy.data.images["bumps_normal_ao"]
    ao_node = tree.nodes[baking.AO_NODE]
    assert ao_node.image == ao_image

    group_nodes = [n for n in tree.nodes if n.bl_idname == "ShaderNodeGroup"]
    assert len(group_nodes) == 1
    group = group_nodes[0].node_tree
    assert group.name == "glTF Material Output" and group.bl_idname == "ShaderNodeTree"
    occlusion = group_nodes[0].inputs["Occlusion"]
    assert occlusion.is_linked
    sep = occlusion.links[0].from_node
    assert sep.bl_idname == "ShaderNodeSeparateColor" and occlusion.links[0].from_socket.name == "Red"
    assert sep.inputs[0].links[0].from_node == ao_node

    base = bsdf.inputs["Base Color"]
    mix = base.links[0].from_node
    assert mix.name == baking.MULTIPLY_NODE and mix.bl_idname == "ShaderNodeMix"
    assert mix.data_type == "RGBA" and mix.blend_type == "MULTIPLY"
    a = next(s for s in mix.inputs if s.name == "A" and s.type == "RGBA")
    b = next(s for s in mix.inputs if s.name == "B" and s.type == "RGBA")
    assert a.links[0].from_node == albedo, "the previous base colour goes through the mix"
    assert b.links[0].from_node == ao_node
    names = [n.name for n in tree.nodes]
    for name in (baking.AO_NODE, baking.SEPARATE_NODE, baking.MULTIPLY_NODE):
        assert names.count(name) == 1

    # The glTF exporter writes the AO as the material's occlusion texture.
    gltf = tmp_path / "scene.gltf"
    bpy.ops.export_scene.gltf(filepath=str(gltf), export_format="GLTF_SEPARATE")
    data = json.loads(gltf.read_text())
    mat = next(m for m in data["materials"] if m["name"] == material.name)
    texture = data["textures"][mat["occlusionTexture"]["index"]]
    assert data["images"][texture["source"]]["name"] == "bumps_normal_ao"


def test_multiply_keeps_an_unlinked_base_color(tmp_path):
    source = load_normal_map(tmp_path)
    _, material = plane_with_material()
    bsdf = material.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.2, 0.4, 0.6, 1.0)
    baking.bake_image(source, aomap.Settings(), wiring="MULTIPLY", material=material)
    mix = bsdf.inputs["Base Color"].links[0].from_node
    a = next(s for s in mix.inputs if s.name == "A" and s.type == "RGBA")
    assert not a.is_linked
    assert tuple(a.default_value) == pytest.approx((0.2, 0.4, 0.6, 1.0))
    assert not any(n.bl_idname == "ShaderNodeGroup" for n in material.node_tree.nodes)


def test_existing_gltf_group_is_reused(tmp_path):
    source = load_normal_map(tmp_path)
    _, material = plane_with_material()
    existing = bpy.data.node_groups.new("glTF Material Output", "ShaderNodeTree")
    existing.interface.new_socket("Thickness", in_out="INPUT", socket_type="NodeSocketFloat")
    baking.bake_image(source, aomap.Settings(), wiring="GLTF", material=material)
    assert [g.name for g in bpy.data.node_groups] == ["glTF Material Output"]
    names = [i.name for i in existing.interface.items_tree if i.in_out == "INPUT"]
    assert names == ["Thickness", "Occlusion"]


def test_errors_are_reports_not_tracebacks(tmp_path):
    # bpy.ops turns an operator's ERROR report into a RuntimeError carrying its text; in the
    # interface it is a message in the status bar.
    with pytest.raises(RuntimeError, match="no image named 'missing'"):
        bpy.ops.aomap.bake_ao(image="missing")
    with pytest.raises(RuntimeError, match="no normal map: open one in the Image Editor"):
        bpy.ops.aomap.bake_ao()
    source = load_normal_map(tmp_path)
    s = bpy.context.scene.aomap_bake
    s.black, s.white = 0.8, 0.5
    with pytest.raises(RuntimeError, match="invalid white point = 0.5"):
        bpy.ops.aomap.bake_ao(image=source.name)
    s.black, s.white = 0.0, 1.0
    broken = tmp_path / "broken_normal.png"
    broken.write_bytes(b"not a png")
    image = bpy.data.images.load(str(broken))
    with pytest.raises(RuntimeError, match="broken_normal.png: the image is empty"):
        bpy.ops.aomap.bake_ao(image=image.name)
    assert "broken_normal_ao" not in bpy.data.images


def test_an_ao_image_is_not_baked_again_and_wiring_needs_a_material(tmp_path):
    source = load_normal_map(tmp_path)
    result = baking.bake_image(source, aomap.Settings(), wiring="GLTF", material=None)
    assert any("no active material" in w for w in result.warnings)
    with pytest.raises(ValueError, match="is an AO image baked by aomap"):
        baking.bake_image(result.image, aomap.Settings())
    # In an editor showing the AO, the operator bakes its source instead.
    bpy.data.images.remove(source)
    with editor("IMAGE_EDITOR") as space:
        space.image = result.image
        with pytest.raises(RuntimeError, match="is an AO image baked by aomap"):
            bpy.ops.aomap.bake_ao()


def test_register_unregister_leaves_nothing_behind():
    from aomap_bake import ui

    aomap_bake.unregister()
    try:
        assert not hasattr(bpy.types.Scene, "aomap_bake")
        for name in ("AOMAP_OT_bake_ao", "AOMAP_PT_image_editor", "AOMAP_PT_shader_editor",
                     "AOMAP_PG_bake_settings"):
            assert not hasattr(bpy.types, name), name
        assert "bake_ao" not in dir(bpy.ops.aomap)
        draw_funcs = getattr(bpy.types.NODE_MT_context_menu.draw, "_draw_funcs", [])
        assert ui.node_menu_entry not in draw_funcs
    finally:
        aomap_bake.register()
    assert hasattr(bpy.context.scene, "aomap_bake")


# The packed extension -----------------------------------------------------------------------


@pytest.mark.skipif(not os.environ.get("AOMAP_WHEEL"), reason="AOMAP_WHEEL is not set")
def test_extension_zip_installs_and_bakes(tmp_path):
    """The zip build.py makes installs with Blender's own extension installer (which
    unpacks the bundled wheel), enables, and bakes."""
    wheel = Path(os.environ["AOMAP_WHEEL"]).resolve()
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, str(ADDON_DIR / "build.py"), "--wheel", str(wheel), "--out-dir", str(dist)],
        check=True,
    )
    zip_path = next(dist.glob("aomap_bake-*.zip"))
    png = tmp_path / "bumps_normal.png"
    pil.fromarray(encode_rgb8(bump_normals())).save(png)
    script = textwrap.dedent(
        f"""
        import json, sys, bpy
        r = bpy.ops.extensions.package_install_files(
            filepath={str(zip_path)!r}, repo="user_default", enable_on_install=True)
        image = bpy.data.images.load({str(png)!r})
        image.colorspace_settings.name = "Non-Color"
        bpy.ops.aomap.bake_ao(image=image.name)
        print("RESULT " + json.dumps({{
            "install": sorted(r),
            "addons": [a.module for a in bpy.context.preferences.addons],
            "ao": "bumps_normal_ao" in bpy.data.images,
        }}))
        """
    )
    res_dir = tmp_path / "resources"
    env = dict(os.environ, BLENDER_USER_RESOURCES=str(res_dir))
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, cwd=tmp_path, capture_output=True, text=True
    )
    line = next((l for l in out.stdout.splitlines() if l.startswith("RESULT ")), None)
    assert line is not None, out.stdout + out.stderr
    result = json.loads(line[len("RESULT "):])
    assert result["install"] == ["FINISHED"]
    assert "bl_ext.user_default.aomap_bake" in result["addons"]
    assert result["ao"]
    site = list(res_dir.glob("extensions/.local/lib/python*/site-packages/aomap/_aomap*"))
    assert site, "Blender installed the bundled wheel"
