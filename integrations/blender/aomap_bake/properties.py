"""The scene's bake settings: a property group whose aomap settings come from the schema.

:func:`make_settings_group` builds the class when the add-on registers, from
``aomap.specs()`` through :mod:`.schema`; the add-on's own options (saving, material wiring)
are declared here, since they are not aomap settings.
"""

from __future__ import annotations

import functools
from typing import Any, Dict, List

import aomap
import bpy

from . import schema

WIRING_ITEMS = [
    ("NONE", "None", "Only create the AO image"),
    (
        "GLTF",
        "glTF occlusion",
        "Connect the AO to the Occlusion input of a \"glTF Material Output\" group node, "
        "which the glTF exporter writes as the material's occlusion texture",
    ),
    (
        "MULTIPLY",
        "Multiply base color",
        "Multiply the AO into the Principled BSDF's Base Color with a Mix node",
    ),
    ("BOTH", "Both", "glTF occlusion and multiplied into Base Color"),
]

# The add-on's options, drawn below the aomap settings.
OPTION_NAMES = ["save_next_to_source", "wiring"]


@functools.lru_cache(maxsize=1)
def specs_by_name() -> Dict[str, Dict[str, Any]]:
    """``aomap.specs()`` keyed by setting name, read once (the panel draws from it)."""
    return {s["name"]: s for s in aomap.specs()}


def definitions() -> List[schema.PropertyDefinition]:
    """The property definitions of the panel's aomap settings (``schema.MAIN_SETTINGS``)."""
    return schema.property_definitions(aomap.specs(), schema.MAIN_SETTINGS)


def make_settings_group() -> type:
    """A new ``bpy.types.PropertyGroup`` subclass holding the settings of a bake.

    Its annotations are the schema's settings listed in ``schema.MAIN_SETTINGS``, each made by
    the ``bpy.props`` function :mod:`.schema` names, plus the add-on's options.
    """
    annotations: Dict[str, Any] = {}
    for d in definitions():
        annotations[d.attr] = getattr(bpy.props, d.function)(**d.keywords)
    annotations["save_next_to_source"] = bpy.props.BoolProperty(
        name="Save next to source",
        description=(
            "Also write the AO as a 16-bit PNG next to the normal map's file "
            "(<name>_ao.png) and use that file; a file there that this add-on did not "
            "write is never replaced"
        ),
        default=False,
    )
    annotations["wiring"] = bpy.props.EnumProperty(
        name="Material",
        description="How the AO image is connected into the active material",
        items=WIRING_ITEMS,
        default="NONE",
    )
    return type(
        "AOMAP_PG_bake_settings",
        (bpy.types.PropertyGroup,),
        {
            "__annotations__": annotations,
            "__doc__": "Settings of a bake from a normal map to an AO map (aomap)",
        },
    )


def settings_values(group: Any) -> Dict[str, Any]:
    """The aomap keywords for the settings held by ``group`` (an instance of the class
    :func:`make_settings_group` made)."""
    values = {name: getattr(group, name) for name in schema.MAIN_SETTINGS}
    return schema.settings_keywords(values, aomap.specs())


def make_settings(group: Any) -> "aomap.Settings":
    """An ``aomap.Settings`` from the group; raises ``ValueError`` with aomap's sentence for
    values aomap refuses."""
    return aomap.Settings(**settings_values(group))
