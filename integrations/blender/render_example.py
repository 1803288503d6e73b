"""Renders the picture of docs/blender.md: a lit plane with a normal map, without and with the
AO the add-on bakes multiplied into its base colour, side by side.

    python integrations/blender/render_example.py [--out docs/images/blender_ao.png]
    blender -b -P integrations/blender/render_example.py -- [--out PATH]

Runs headless with Blender as a Python module (``pip install bpy``) or in Blender itself,
with the aomap package importable. The normal map is computed from an analytic height field
(a grid of rounded studs), the add-on is registered from this folder, and Cycles renders on
the CPU, so no GPU is needed.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)

import aomap_bake  # noqa: E402


def studs_normal_map(size: int = 256, cells: int = 4) -> np.ndarray:
    """An RGB8 OpenGL normal map of ``cells``×``cells`` rounded studs with gaps between them.

    Each stud's height is ``a·(1 − (r/R)²)²`` inside radius ``R`` of its cell's centre; the
    normals are its exact derivatives, not finite differences.
    """
    cell = size / cells
    radius, amp = 0.44 * cell, 0.5 * cell
    y, x = np.mgrid[0:size, 0:size].astype(np.float64) + 0.5
    y = size - y  # up the image, as OpenGL normal maps point green
    dx = (x % cell) - cell / 2
    dy = (y % cell) - cell / 2
    q = 1.0 - (dx * dx + dy * dy) / (radius * radius)
    inside = q > 0
    # d/dx of a·q² = a·2q·(−2dx/R²)
    gx = np.where(inside, amp * 2 * q * (-2 * dx / radius**2), 0.0)
    gy = np.where(inside, amp * 2 * q * (-2 * dy / radius**2), 0.0)
    n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return np.round((n + 1) * 127.5).clip(0, 255).astype(np.uint8)


def save_png(path: str, rgb: np.ndarray) -> None:
    """Writes an RGB8 array as a PNG through Blender (rows flipped to Blender's bottom-up)."""
    h, w, _ = rgb.shape
    img = bpy.data.images.new("tmp_png", w, h, alpha=False)
    rgba = np.ones((h, w, 4), np.float32)
    rgba[..., :3] = rgb[::-1] / 255.0
    img.pixels.foreach_set(rgba.reshape(-1))
    img.filepath_raw = path
    img.file_format = "PNG"
    img.save()
    bpy.data.images.remove(img)


def studs_material(name: str, normal_image) -> bpy.types.Material:
    mat = bpy.data.materials.new(name)
    if mat.node_tree is None:
        mat.use_nodes = True
    tree = mat.node_tree
    bsdf = tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (0.55, 0.47, 0.4, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.6
    tex = tree.nodes.new("ShaderNodeTexImage")
    tex.image = normal_image
    tex.location = (-600, -300)
    nmap = tree.nodes.new("ShaderNodeNormalMap")
    nmap.location = (-300, -300)
    tree.links.new(tex.outputs["Color"], nmap.inputs["Color"])
    tree.links.new(nmap.outputs["Normal"], bsdf.inputs["Normal"])
    return mat


def plane(x: float, material) -> bpy.types.Object:
    bpy.ops.mesh.primitive_plane_add(size=0.9, location=(x, 0.04, 0.0))
    obj = bpy.context.active_object
    obj.data.materials.append(material)
    return obj


def label(text: str, x: float) -> None:
    bpy.ops.object.text_add(location=(x, -0.455, 0.01))
    obj = bpy.context.active_object
    obj.data.body = text
    obj.data.align_x = "CENTER"
    obj.data.align_y = "TOP"
    obj.data.size = 0.07
    mat = bpy.data.materials.new(f"label {text}")
    if mat.node_tree is None:
        mat.use_nodes = True
    tree = mat.node_tree
    tree.nodes.remove(tree.nodes["Principled BSDF"])
    emit = tree.nodes.new("ShaderNodeEmission")
    emit.inputs["Color"].default_value = (0.9, 0.9, 0.9, 1.0)
    tree.links.new(emit.outputs[0], tree.nodes["Material Output"].inputs["Surface"])
    obj.data.materials.append(mat)


def build_scene(workdir: str) -> None:
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    normal_path = os.path.join(workdir, "studs_normal.png")
    save_png(normal_path, studs_normal_map())
    normal = bpy.data.images.load(normal_path)
    normal.colorspace_settings.name = "Non-Color"

    plain = studs_material("studs", normal)
    with_ao = studs_material("studs with AO", normal)
    plane(-0.5, plain)
    plane(0.5, with_ao)
    label("normal map", -0.5)
    label("normal map × aomap AO", 0.5)

    settings = scene.aomap_bake
    settings.method = "combined"
    settings.radius = 32.0
    settings.black = 0.5
    settings.wiring = "MULTIPLY"
    result = bpy.ops.aomap.bake_ao(image=normal.name, material=with_ao.name)
    if result != {"FINISHED"}:
        raise SystemExit(f"the bake failed: {result}")

    sun_data = bpy.data.lights.new("sun", "SUN")
    sun_data.energy = 2.5
    sun_data.angle = 0.1
    sun = bpy.data.objects.new("sun", sun_data)
    sun.rotation_euler = (-0.75, 0.0, 0.6)
    scene.collection.objects.link(sun)
    world = bpy.data.worlds.new("sky")
    scene.world = world
    if world.node_tree is None:
        world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.5, 0.55, 0.65, 1.0)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6

    cam_data = bpy.data.cameras.new("camera")
    cam_data.type = "ORTHO"
    cam_data.ortho_scale = 2.4
    cam = bpy.data.objects.new("camera", cam_data)
    cam.location = (0.0, -0.04, 3.0)
    scene.collection.objects.link(cam)
    scene.camera = cam

    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 48
    scene.cycles.use_denoising = True
    scene.render.resolution_x = 640
    scene.render.resolution_y = 320
    scene.render.resolution_percentage = 100
    scene.render.film_transparent = False
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.image_settings.compression = 100


def main(argv) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--out", default=os.path.join(ROOT, "docs", "images", "blender_ao.png"), help="the PNG"
    )
    args = parser.parse_args(argv)
    aomap_bake.register()
    try:
        with tempfile.TemporaryDirectory(prefix="aomap-blender-") as workdir:
            build_scene(workdir)
            os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
            scene = bpy.context.scene
            scene.render.filepath = os.path.abspath(args.out)
            bpy.ops.render.render(write_still=True)
    finally:
        aomap_bake.unregister()
    print(args.out)
    return 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(argv))
