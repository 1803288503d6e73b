"""aomap for Blender: bake ambient-occlusion maps from tangent-space normal maps.

The add-on adds the operator "Bake AO from Normal Map" (``aomap.bake_ao``) to the Image
Editor's and the Shader Editor's sidebar (tab "aomap"). Its settings are the aomap library's
own, made into Blender properties from the library's settings schema when the add-on
registers; the library comes with the extension as a wheel.

Importing the package does not import ``bpy``: its modules ``schema`` and ``convert`` work in
any Python (and are tested so); the Blender modules load when the add-on registers.
"""

from __future__ import annotations

_settings_group = None


def register() -> None:
    """Registers the settings group (built from ``aomap.specs()``), the operator and the
    panels, and gives every scene its settings (``scene.aomap_bake``)."""
    global _settings_group
    import bpy

    from . import properties, ui

    _settings_group = properties.make_settings_group()
    bpy.utils.register_class(_settings_group)
    for cls in ui.CLASSES:
        bpy.utils.register_class(cls)
    setattr(
        bpy.types.Scene,
        ui.SETTINGS_ATTR,
        bpy.props.PointerProperty(type=_settings_group, name="aomap bake settings"),
    )
    bpy.types.NODE_MT_context_menu.append(ui.node_menu_entry)


def unregister() -> None:
    """Removes everything :func:`register` added."""
    global _settings_group
    import bpy

    from . import ui

    bpy.types.NODE_MT_context_menu.remove(ui.node_menu_entry)
    if hasattr(bpy.types.Scene, ui.SETTINGS_ATTR):
        delattr(bpy.types.Scene, ui.SETTINGS_ATTR)
    for cls in reversed(ui.CLASSES):
        bpy.utils.unregister_class(cls)
    if _settings_group is not None:
        bpy.utils.unregister_class(_settings_group)
        _settings_group = None
