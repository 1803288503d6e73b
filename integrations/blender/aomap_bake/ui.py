"""The operator "Bake AO from Normal Map" and its panels in the Image Editor and the Shader
Editor (sidebar tab "aomap").

The operator's properties are class annotations that Blender reads as objects, so this module
does not defer annotations (no ``from __future__ import annotations``).
"""

from typing import Any, Optional, Tuple

import aomap
import bpy

from . import baking, properties, schema

CATEGORY = "aomap"
SETTINGS_ATTR = "aomap_bake"


def scene_settings(context: Any) -> Any:
    return getattr(context.scene, SETTINGS_ATTR)


def _active_material(context: Any) -> Any:
    obj = getattr(context, "object", None) or getattr(context, "active_object", None)
    return getattr(obj, "active_material", None) if obj is not None else None


def source_from_context(context: Any) -> Tuple[Any, Any]:
    """The normal map and the material the editor in ``context`` points at.

    Image Editor: the image shown (or, for an AO image this add-on made, its source) and the
    active object's material. Shader Editor: the image of the active Image Texture node when
    that node feeds a Normal Map node, and the material being edited. (None, None) elsewhere.
    """
    space = getattr(context, "space_data", None)
    if space is None:
        return None, None
    if space.type == "IMAGE_EDITOR":
        image = baking.source_of(space.image) if space.image is not None else None
        return image, _active_material(context)
    if space.type == "NODE_EDITOR" and space.tree_type == "ShaderNodeTree":
        tree = space.edit_tree or space.node_tree
        node = tree.nodes.active if tree is not None else None
        if not baking.normal_map_node(node):
            return None, None
        material = space.id if isinstance(space.id, bpy.types.Material) else _active_material(context)
        return node.image, material
    return None, None


class AOMAP_OT_bake_ao(bpy.types.Operator):
    """Bake an ambient-occlusion map from the normal map with aomap"""

    bl_idname = "aomap.bake_ao"
    bl_label = "Bake AO from Normal Map"
    bl_options = {"REGISTER", "UNDO"}

    image: bpy.props.StringProperty(
        name="Image",
        description="Name of the normal map to bake from; empty: the one the editor shows",
        options={"HIDDEN", "SKIP_SAVE"},
    )
    material: bpy.props.StringProperty(
        name="Material",
        description="Name of the material to connect the AO to; empty: the editor's",
        options={"HIDDEN", "SKIP_SAVE"},
    )

    def _targets(self, context: Any) -> Tuple[Any, Any]:
        image, material = source_from_context(context)
        if self.image:
            image = bpy.data.images.get(self.image)
            if image is None:
                raise ValueError(f"no image named {self.image!r}")
        if self.material:
            material = bpy.data.materials.get(self.material)
            if material is None:
                raise ValueError(f"no material named {self.material!r}")
        if image is None:
            raise ValueError(
                "no normal map: open one in the Image Editor, or select an Image Texture "
                "node that feeds a Normal Map node"
            )
        return image, material

    def execute(self, context: Any) -> set:
        group = scene_settings(context)
        try:
            image, material = self._targets(context)
            result = baking.bake_image(
                image,
                properties.make_settings(group),
                save_next_to_source=group.save_next_to_source,
                wiring=group.wiring,
                material=material,
            )
        except (ValueError, OSError, aomap.DecodeError, aomap.InternalError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        for warning in result.warnings:
            self.report({"WARNING"}, warning)
        self.report({"INFO"}, result.summary)
        space = getattr(context, "space_data", None)
        if space is not None and space.type == "IMAGE_EDITOR":
            space.image = result.image
        return {"FINISHED"}


def draw_settings(layout: Any, group: Any) -> None:
    """Draws the settings, the ones the chosen method does not read dimmed, the levels in a
    box of their own, then the add-on's options."""
    specs = properties.specs_by_name()
    method = getattr(group, "method", "")
    col = layout.column(align=False)
    col.use_property_split = True
    col.use_property_decorate = False
    levels_box: Optional[Any] = None
    for name in schema.MAIN_SETTINGS:
        spec = specs[name]
        target = col
        if spec["group"] == "Levels":
            if levels_box is None:
                levels_box = layout.box().column()
                levels_box.use_property_split = True
                levels_box.use_property_decorate = False
                levels_box.label(text=spec["group"])
            target = levels_box
        row = target.row()
        row.active = schema.read_by(spec, method)
        row.prop(group, name)
    col = layout.column()
    col.use_property_split = True
    col.use_property_decorate = False
    for name in properties.OPTION_NAMES:
        col.prop(group, name)


class _BakePanel:
    bl_region_type = "UI"
    bl_category = CATEGORY
    bl_label = "Bake AO"

    def draw(self, context: Any) -> None:
        layout = self.layout
        image, material = source_from_context(context)
        if image is None:
            layout.label(text=self.hint, icon="INFO")
        else:
            layout.label(text=image.name, icon="IMAGE_DATA")
        draw_settings(layout, scene_settings(context))
        if material is not None:
            layout.label(text=f"Material: {material.name}", icon="MATERIAL")
        row = layout.row()
        row.scale_y = 1.4
        row.enabled = image is not None
        row.operator(AOMAP_OT_bake_ao.bl_idname, icon="SHADING_RENDERED")


class AOMAP_PT_image_editor(_BakePanel, bpy.types.Panel):
    """Bake AO from the normal map shown in the Image Editor."""

    bl_idname = "AOMAP_PT_image_editor"
    bl_space_type = "IMAGE_EDITOR"
    hint = "Open a normal map"


class AOMAP_PT_shader_editor(_BakePanel, bpy.types.Panel):
    """Bake AO from the Image Texture node that feeds a Normal Map node."""

    bl_idname = "AOMAP_PT_shader_editor"
    bl_space_type = "NODE_EDITOR"
    hint = "Select the normal map's Image Texture node"

    @classmethod
    def poll(cls, context: Any) -> bool:
        space = context.space_data
        return space is not None and space.tree_type == "ShaderNodeTree"


def node_menu_entry(self: Any, context: Any) -> None:
    """The operator in the Shader Editor's context menu, for a normal map's texture node."""
    image, _ = source_from_context(context)
    if image is not None:
        self.layout.separator()
        self.layout.operator(AOMAP_OT_bake_ao.bl_idname, icon="SHADING_RENDERED")


CLASSES = (AOMAP_OT_bake_ao, AOMAP_PT_image_editor, AOMAP_PT_shader_editor)
