"""The bake itself, independent of any editor: a Blender image in, an AO image out, optionally
saved next to the source file and wired into a material.

The operator (:mod:`.ui`) finds the normal map and the material from the editor it runs in
and calls :func:`bake_image`; scripts can call it directly.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any, List, Optional

import aomap
import bpy
import numpy as np

from . import convert

# Custom property on the AO images this add-on makes: the name of the normal map they were
# baked from. An image of the AO's name without it is someone else's and is left alone.
SOURCE_PROP = "aomap_source"

# Names of the nodes the add-on adds to a material, so that a new bake updates them rather
# than adding more.
AO_NODE = "aomap AO"
SEPARATE_NODE = "aomap AO occlusion"
MULTIPLY_NODE = "aomap AO multiply"

# The node group the glTF exporter reads the occlusion texture from, and its older name.
GLTF_GROUP = "glTF Material Output"
GLTF_GROUP_OLD = "glTF Settings"


@dataclass
class BakeResult:
    """What a bake made: the AO image, the automatic decisions, the file written (if any),
    the material changed (if any) and warnings for the user."""

    image: Any
    decisions: Optional[dict]
    saved_path: Optional[str]
    material: Any = None
    warnings: List[str] = field(default_factory=list)
    summary: str = ""


def is_ao_image(image: Any) -> bool:
    """Whether ``image`` is an AO image this add-on made."""
    return image is not None and SOURCE_PROP in image.keys()


def source_of(image: Any) -> Any:
    """The normal map to bake from when ``image`` is shown: ``image`` itself, or for an AO
    image this add-on made, the normal map it was baked from (so baking again updates it)."""
    if is_ao_image(image):
        source = bpy.data.images.get(image[SOURCE_PROP])
        if source is not None:
            return source
    return image


def feeds_normal_map(node: Any, depth: int = 8) -> bool:
    """Whether the node's outputs reach a Normal Map node, directly or through reroutes."""
    if depth <= 0:
        return False
    for output in node.outputs:
        for link in output.links:
            target = link.to_node
            if target.bl_idname == "ShaderNodeNormalMap":
                return True
            if target.bl_idname == "NodeReroute" and feeds_normal_map(target, depth - 1):
                return True
    return False


def normal_map_node(node: Any) -> bool:
    """Whether ``node`` is an Image Texture node with an image that feeds a Normal Map node."""
    return (
        node is not None
        and node.bl_idname == "ShaderNodeTexImage"
        and node.image is not None
        and feeds_normal_map(node)
    )


def read_normals(image: Any) -> np.ndarray:
    """The image's pixels as a top-down H×W×C float32 array for aomap.

    Raises ``ValueError`` for images whose pixels cannot be read as one normal map.
    """
    if image.source not in {"FILE", "GENERATED"}:
        raise ValueError(
            f"{image.name} is a {image.source.lower()} image; only single images can be baked"
        )
    # Reading the size loads the file if needed; a missing or unreadable file gives 0×0.
    width, height = image.size[:]
    pixels = np.empty(width * height * image.channels, dtype=np.float32)
    if pixels.size:
        try:
            image.pixels.foreach_get(pixels)
        except RuntimeError as e:
            raise ValueError(f"cannot read the pixels of {image.name}: {e}") from None
    try:
        return convert.pixels_to_normals(pixels, width, height, image.channels)
    except ValueError as e:
        raise ValueError(f"{image.name}: {e}") from None


def source_file(image: Any) -> Optional[str]:
    """The absolute path of the image's file on disk, or None (generated or packed only)."""
    if image.source != "FILE" or not image.filepath:
        return None
    path = bpy.path.abspath(image.filepath, library=image.library)
    return os.path.normpath(path) if os.path.isfile(path) else None


def _store(source: Any, ao: np.ndarray, name: str, saved_path: Optional[str], warnings: List[str]):
    """Creates the AO image (from the saved file, or packed into the .blend) and puts it in
    place of the previous AO image of that name, which keeps the places that used it."""
    previous = bpy.data.images.get(name)
    if previous is not None and not is_ao_image(previous):
        warnings.append(
            f"an image named {name} that this add-on did not make exists; "
            "the AO got another name"
        )
        previous = None
    height, width = ao.shape
    if saved_path is not None:
        image = bpy.data.images.load(saved_path, check_existing=False)
        image.colorspace_settings.name = "Non-Color"
        if bpy.data.filepath:
            try:
                image.filepath = bpy.path.relpath(saved_path)
            except ValueError:
                pass  # another drive: keep the absolute path
    else:
        image = bpy.data.images.new(
            name, width, height, alpha=False, float_buffer=True, is_data=True
        )
        image.colorspace_settings.name = "Non-Color"
        image.pixels.foreach_set(convert.ao_to_pixels(ao))
        image.update()
        image.pack()
    if previous is not None:
        previous.user_remap(image)
        bpy.data.images.remove(previous)
    image.name = name
    image[SOURCE_PROP] = source.name
    # Without a user the image would be dropped when the .blend is saved.
    image.use_fake_user = True
    return image


def bake_image(
    source: Any,
    settings: "aomap.Settings",
    *,
    save_next_to_source: bool = False,
    wiring: str = "NONE",
    material: Any = None,
) -> BakeResult:
    """Bakes the AO of the normal map ``source`` (a ``bpy.types.Image``) with ``settings``.

    Creates or updates the image ``<name>_ao`` (float, Non-Color, the source's size). With
    ``save_next_to_source`` also writes the AO (16-bit PNG) next to the source's file, named as
    the command line names it (``bricks_normal.png`` → ``bricks_ao.png``),
    and makes the image use it; a file there that this add-on did not write is kept and the
    AO stays packed in the .blend, with a warning. ``wiring`` (NONE, GLTF, MULTIPLY, BOTH)
    connects the AO into ``material``.

    Raises ``ValueError`` (unreadable pixels, settings aomap refuses), ``aomap.DecodeError``
    or ``aomap.InternalError``.
    """
    if is_ao_image(source):
        raise ValueError(
            f"{source.name} is an AO image baked by aomap, not a normal map; "
            f"bake from {source[SOURCE_PROP]} instead"
        )
    normals = read_normals(source)
    warnings: List[str] = []
    if not source.colorspace_settings.is_data and source.is_float:
        warnings.append(
            f"{source.name} is not Non-Color: Blender converts its colours, so its normals "
            "may be bent; set its Color Space to Non-Color"
        )
    ao = aomap.bake(normals, settings)
    requested = settings.to_dict()
    decisions = None
    if "auto" in (requested.get("convention"), requested.get("wrap")):
        decisions = aomap.decide(normals, settings)

    saved_path = None
    if save_next_to_source:
        path = source_file(source)
        if path is None:
            warnings.append(
                f"{source.name} has no file on disk, so the AO was not saved next to it; "
                "it is packed into the .blend"
            )
        else:
            # Named as the command line names it: bricks_normal.png → bricks_ao.png.
            target = os.path.join(
                os.path.dirname(path), aomap.output_name(path, requested.get("suffix", "_ao"))
            )
            mark = f"{convert.PNG_MARK_TEXT} (aomap {aomap.__version__}) from {os.path.basename(path)}"
            try:
                saved_path = convert.save_png16(target, ao, mark)
            except OSError as e:
                warnings.append(f"not saved: {e}; the AO is packed into the .blend")

    name = convert.ao_image_name(source.name, requested.get("suffix", "_ao"))
    image = _store(source, ao, name, saved_path, warnings)

    if wiring != "NONE":
        if material is None:
            warnings.append("no active material, so the AO was not connected to one")
        else:
            warnings.extend(wire(material, image, wiring))

    parts = [f"Baked {image.name} ({convert.image_size_text((ao.shape[1], ao.shape[0]))}, {requested['method']})"]
    text = convert.describe_decisions(decisions or {}, requested)
    if text:
        parts.append(text)
    if saved_path:
        parts.append(f"saved {saved_path}")
    return BakeResult(
        image=image,
        decisions=decisions,
        saved_path=saved_path,
        material=material if wiring != "NONE" else None,
        warnings=warnings,
        summary="; ".join(parts),
    )


# Material wiring ---------------------------------------------------------------------------


def _socket(sockets: Any, name: str, kind: Optional[str] = None) -> Any:
    for s in sockets:
        if s.name == name and (kind is None or s.type == kind) and s.enabled:
            return s
    for s in sockets:
        if s.name == name and (kind is None or s.type == kind):
            return s
    raise KeyError(name)


def _node(nodes: Any, name: str, bl_idname: str) -> Any:
    node = nodes.get(name)
    if node is not None and node.bl_idname != bl_idname:
        nodes.remove(node)
        node = None
    if node is None:
        node = nodes.new(bl_idname)
        node.name = name
    return node


def _has_occlusion_input(group: Any) -> bool:
    return any(
        item.item_type == "SOCKET" and item.in_out == "INPUT" and item.name == "Occlusion"
        for item in group.interface.items_tree
    )


def gltf_group() -> Any:
    """The node group the glTF exporter reads a material's occlusion from.

    An existing "glTF Material Output" (or the older "glTF Settings") group is used as it is,
    given an Occlusion input if it lacks one; otherwise one is made as the glTF importer
    makes it: a shader node group with the float inputs Occlusion and Thickness (0) and no
    effect on shading.
    """
    for name in (GLTF_GROUP, GLTF_GROUP_OLD):
        group = bpy.data.node_groups.get(name)
        if group is not None and group.bl_idname == "ShaderNodeTree":
            if not _has_occlusion_input(group):
                group.interface.new_socket("Occlusion", in_out="INPUT", socket_type="NodeSocketFloat")
            return group
    group = bpy.data.node_groups.new(GLTF_GROUP, "ShaderNodeTree")
    group.interface.new_socket("Occlusion", in_out="INPUT", socket_type="NodeSocketFloat")
    thickness = group.interface.new_socket("Thickness", in_out="INPUT", socket_type="NodeSocketFloat")
    thickness.default_value = 0.0
    group.nodes.new("NodeGroupOutput")
    group_input = group.nodes.new("NodeGroupInput")
    group_input.location = (-200, 0)
    return group


def _principled(tree: Any) -> Any:
    """The Principled BSDF that shades the material: the one the active output's Surface
    reads when there is one, else the first in the tree."""
    outputs = [n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial"]
    outputs.sort(key=lambda n: not n.is_active_output)
    for out in outputs:
        surface = out.inputs.get("Surface")
        if surface is not None and surface.is_linked:
            node = surface.links[0].from_node
            if node.bl_idname == "ShaderNodeBsdfPrincipled":
                return node
    for node in tree.nodes:
        if node.bl_idname == "ShaderNodeBsdfPrincipled":
            return node
    return None


def wire(material: Any, image: Any, mode: str) -> List[str]:
    """Connects the AO image into ``material``: ``GLTF`` to the Occlusion input of a glTF
    Material Output group node (through a Separate Color node's Red, as the glTF importer
    does), ``MULTIPLY`` into the Principled BSDF's Base Color through a Mix node set to
    Multiply, ``BOTH``. Baking again reuses the nodes. Returns warnings."""
    if mode not in {"GLTF", "MULTIPLY", "BOTH"}:
        raise ValueError(f"unknown wiring {mode!r}")
    if material.node_tree is None:
        material.use_nodes = True
    tree = material.node_tree
    nodes, links = tree.nodes, tree.links
    warnings: List[str] = []
    bsdf = _principled(tree)
    anchor = bsdf.location if bsdf is not None else (0.0, 0.0)

    tex = _node(nodes, AO_NODE, "ShaderNodeTexImage")
    tex.image = image
    tex.label = "AO (aomap)"
    if tex.location[:] == (0.0, 0.0):
        tex.location = (anchor[0] - 700, anchor[1] - 350)
    color = tex.outputs["Color"]

    if mode in {"GLTF", "BOTH"}:
        group = gltf_group()
        gnode = next(
            (n for n in nodes if n.bl_idname == "ShaderNodeGroup" and n.node_tree == group),
            None,
        )
        if gnode is None:
            gnode = nodes.new("ShaderNodeGroup")
            gnode.node_tree = group
            gnode.location = (anchor[0] + 300, anchor[1] - 450)
        sep = _node(nodes, SEPARATE_NODE, "ShaderNodeSeparateColor")
        sep.mode = "RGB"
        if sep.location[:] == (0.0, 0.0):
            sep.location = (anchor[0] + 50, anchor[1] - 450)
        links.new(color, sep.inputs[0])
        links.new(_socket(sep.outputs, "Red"), gnode.inputs["Occlusion"])

    if mode in {"MULTIPLY", "BOTH"}:
        if bsdf is None:
            warnings.append(
                f"{material.name} has no Principled BSDF, so the AO was not multiplied in"
            )
        else:
            base = bsdf.inputs["Base Color"]
            mix = nodes.get(MULTIPLY_NODE)
            fresh = mix is None or mix.bl_idname != "ShaderNodeMix"
            mix = _node(nodes, MULTIPLY_NODE, "ShaderNodeMix")
            mix.data_type = "RGBA"
            mix.blend_type = "MULTIPLY"
            mix.label = "AO multiply (aomap)"
            a = _socket(mix.inputs, "A", "RGBA")
            b = _socket(mix.inputs, "B", "RGBA")
            result = _socket(mix.outputs, "Result", "RGBA")
            already = base.is_linked and base.links[0].from_node == mix
            if fresh or not already:
                if base.is_linked:
                    links.new(base.links[0].from_socket, a)
                else:
                    a.default_value = base.default_value[:]
                mix.location = (anchor[0] - 250, anchor[1] + 50)
            _socket(mix.inputs, "Factor", "VALUE").default_value = 1.0
            links.new(color, b)
            links.new(result, base)
    return warnings
