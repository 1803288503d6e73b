"""Blender property definitions made from aomap's settings schema (``aomap.specs()``).

The schema lives in the aomap library, declared once per setting: its keyword, kind, default,
choices, help sentence, range and the methods that read it. The add-on's panel shows a chosen
subset of those settings, and every property it draws is derived here from the schema rather
than written out by hand, so a new default, choice or help text reaches Blender without an
edit to the add-on.

This module does not import ``bpy``: it returns plain descriptions (the name of the
``bpy.props`` function and its keyword arguments), which ``properties.py`` turns into
properties, and which tests can check without Blender.
"""

from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass, field
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple

# The settings the panel shows, in the order it shows them. Every other setting keeps the
# schema's default (the command line's default) when the add-on bakes.
MAIN_SETTINGS: List[str] = [
    "method",
    "radius",
    "strength",
    "convention",
    "wrap",
    "black",
    "white",
    "gamma",
]

# Blender stores float properties in single precision and clamps to this.
FLOAT32_MAX = 3.4028234663852886e38

_KIND_TO_PROP = {
    "choice": "EnumProperty",
    "float": "FloatProperty",
    "int": "IntProperty",
    "bool": "BoolProperty",
    "text": "StringProperty",
}

# Blender's IntProperty is a signed 32-bit integer.
_INT32 = (-(2**31), 2**31 - 1)


@dataclass
class PropertyDefinition:
    """One Blender property: ``getattr(bpy.props, function)(**keywords)`` makes it.

    ``attr`` is the attribute name on the property group, the same as the setting's keyword
    (``name`` in the schema) so values pass to ``aomap.Settings`` unchanged, except for
    choices whose keyword takes integers (``bits``), which :func:`settings_keywords` converts
    back.
    """

    attr: str
    function: str
    keywords: Dict[str, Any]
    spec: Dict[str, Any] = field(repr=False)


@dataclass
class Bounds:
    """Hard limits parsed from a schema ``range`` text; None where the text sets none.
    ``infinity``: the text also accepts ``inf`` (``"> 0, or inf"``)."""

    minimum: Optional[float] = None
    maximum: Optional[float] = None
    min_exclusive: bool = False
    max_exclusive: bool = False
    infinity: bool = False


_NUMBER = r"[-+]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?"


def parse_range(text: str) -> Bounds:
    """The limits a ``range`` text of the schema states, as far as they can be read.

    The schema writes ranges for people (``"> 0"``, ``"≥ 1"``, ``"0 to 1"``, ``"(0, 1]"``,
    ``"1 to 4096"``, ``"> 0, or inf"``); this reads those forms and returns no limit for any
    other text, so an unfamiliar range never stops the add-on from loading: aomap still checks
    every value when it bakes and its error sentence becomes the operator's report.
    """
    t = text.strip()
    # "..., or inf": infinity is also accepted; the finite part gives the limits.
    t, inf = re.subn(r",?\s*or\s+inf(inity)?\s*$", "", t)
    t = t.strip()
    bounds = _parse_finite(t)
    bounds.infinity = bool(inf)
    return bounds


def _parse_finite(t: str) -> Bounds:
    if not t:
        return Bounds()
    m = re.fullmatch(rf"(>=|≥|>|<=|≤|<)\s*({_NUMBER})", t)
    if m:
        op, value = m.group(1), float(m.group(2))
        if op in (">", ">=", "≥"):
            return Bounds(minimum=value, min_exclusive=op == ">")
        return Bounds(maximum=value, max_exclusive=op == "<")
    m = re.fullmatch(rf"({_NUMBER})\s*(?:to|–|-|\.\.)\s*({_NUMBER})", t)
    if m:
        return Bounds(minimum=float(m.group(1)), maximum=float(m.group(2)))
    m = re.fullmatch(rf"([\[(])\s*({_NUMBER})\s*,\s*({_NUMBER})\s*([\])])", t)
    if m:
        return Bounds(
            minimum=float(m.group(2)),
            maximum=float(m.group(3)),
            min_exclusive=m.group(1) == "(",
            max_exclusive=m.group(4) == ")",
        )
    return Bounds()


def _float32(x: float) -> float:
    return struct.unpack("<f", struct.pack("<f", x))[0]


def next_float32(x: float, toward: float) -> float:
    """The single-precision float next to ``x`` in the direction of ``toward``.

    An exclusive bound such as ``> 0`` becomes the hard limit just inside it: Blender's limits
    are inclusive and its floats single precision, so a double-precision neighbour would round
    back onto the bound.
    """
    x = _float32(x)
    if x == toward:
        return x
    if x == 0.0:
        tiny = struct.unpack("<f", struct.pack("<I", 1))[0]
        return tiny if toward > 0 else -tiny
    bits = struct.unpack("<I", struct.pack("<f", x))[0]
    bits += 1 if (toward > x) == (x > 0) else -1
    return struct.unpack("<f", struct.pack("<I", bits))[0]


def display_name(keyword: str) -> str:
    """The label of a setting: its keyword in words (``height_scale`` → ``Height Scale``)."""
    return " ".join(part.capitalize() for part in keyword.split("_"))


def description(spec: Mapping[str, Any], all_methods: Optional[Sequence[str]] = None) -> str:
    """The tooltip of a setting: the schema's help sentence, its range and, when some of the
    methods ``all_methods`` do not read it, the ones that do."""
    text = spec["help"].strip()
    if spec.get("range"):
        text = f"{text.rstrip('.')} ({spec['range']})."
    methods = list(spec.get("methods") or [])
    if methods and all_methods and set(methods) != set(all_methods):
        text += " Read by: " + ", ".join(methods) + "."
    return text


def enum_items(spec: Mapping[str, Any]) -> List[Tuple[str, str, str]]:
    """Blender enum items ``(identifier, name, description)`` for a choice setting.

    Identifiers are the choices as the schema spells them (the values presets and the command
    line use), as strings: Blender needs string identifiers, unique within the enum, which
    the schema's choices are. The displayed name is the same word.
    """
    choices = [str(c) for c in spec["choices"]]
    if len(set(choices)) != len(choices):
        raise ValueError(f"setting {spec['name']!r} has duplicate choices: {choices}")
    return [(c, c, f"{display_name(spec['name'])}: {c}") for c in choices]


def property_definition(
    spec: Mapping[str, Any], all_methods: Optional[Sequence[str]] = None
) -> PropertyDefinition:
    """The Blender property for one setting of the schema.

    Raises ``ValueError`` for a setting Blender cannot hold (an unknown kind, a default
    outside what a single-precision float or a 32-bit integer stores).
    """
    spec = dict(spec)
    kind = spec["kind"]
    if kind not in _KIND_TO_PROP:
        raise ValueError(f"setting {spec['name']!r} has kind {kind!r}, which has no Blender property")
    kw: Dict[str, Any] = {
        "name": display_name(spec["name"]),
        "description": description(spec, all_methods),
    }
    default = spec["default"]
    if kind == "choice":
        kw["items"] = enum_items(spec)
        kw["default"] = str(default)
        if kw["default"] not in [i[0] for i in kw["items"]]:
            raise ValueError(f"setting {spec['name']!r}: default {default!r} is not a choice")
    elif kind == "bool":
        kw["default"] = bool(default)
    elif kind == "text":
        kw["default"] = str(default)
    elif kind == "float":
        if not math.isfinite(float(default)) or abs(float(default)) > FLOAT32_MAX:
            raise ValueError(
                f"setting {spec['name']!r}: default {default!r} does not fit a Blender float"
            )
        kw["default"] = float(default)
        bounds = parse_range(spec.get("range", ""))
        if bounds.infinity:
            # Blender clamps inf to its largest float; settings_keywords reads that as inf.
            kw["description"] += " Type inf for no limit."
        if bounds.minimum is not None:
            lo = bounds.minimum
            kw["min"] = next_float32(lo, math.inf) if bounds.min_exclusive else lo
        if bounds.maximum is not None:
            hi = bounds.maximum
            kw["max"] = next_float32(hi, -math.inf) if bounds.max_exclusive else hi
    elif kind == "int":
        if not (_INT32[0] <= int(default) <= _INT32[1]):
            raise ValueError(
                f"setting {spec['name']!r}: default {default!r} does not fit a Blender integer"
            )
        kw["default"] = int(default)
        bounds = parse_range(spec.get("range", ""))
        if bounds.minimum is not None:
            lo = math.floor(bounds.minimum) + 1 if bounds.min_exclusive else math.ceil(bounds.minimum)
            kw["min"] = max(int(lo), _INT32[0])
        if bounds.maximum is not None:
            hi = math.ceil(bounds.maximum) - 1 if bounds.max_exclusive else math.floor(bounds.maximum)
            kw["max"] = min(int(hi), _INT32[1])
    return PropertyDefinition(spec["name"], _KIND_TO_PROP[kind], kw, spec)


def _by_name(specs: Iterable[Mapping[str, Any]]) -> Dict[str, Dict[str, Any]]:
    return {s["name"]: dict(s) for s in specs}


def method_names(specs: Iterable[Mapping[str, Any]]) -> List[str]:
    """The AO methods, from the choices of the ``method`` setting."""
    table = _by_name(specs)
    return [str(c) for c in table["method"]["choices"]] if "method" in table else []


def property_definitions(
    specs: Sequence[Mapping[str, Any]], keys: Sequence[str] = MAIN_SETTINGS
) -> List[PropertyDefinition]:
    """The Blender properties for the settings ``keys``, in that order.

    Raises ``KeyError`` naming a key the schema does not have.
    """
    table = _by_name(specs)
    missing = [k for k in keys if k not in table]
    if missing:
        raise KeyError(f"aomap's settings schema has no setting {', '.join(map(repr, missing))}")
    methods = method_names(specs)
    return [property_definition(table[k], methods) for k in keys]


def settings_keywords(
    values: Mapping[str, Any], specs: Sequence[Mapping[str, Any]]
) -> Dict[str, Any]:
    """The ``aomap.Settings`` keywords for property values keyed by setting name.

    Choices are enum identifiers (strings) in Blender; a choice whose default is an integer
    (``bits``: 8 or 16) is given back to aomap as that integer. A float setting that accepts
    ``inf`` and holds Blender's largest float (where Blender clamps an entered ``inf``) is
    given as ``inf``.
    """
    table = _by_name(specs)
    out: Dict[str, Any] = {}
    for name, value in values.items():
        spec = table[name]
        if spec["kind"] == "choice" and isinstance(spec["default"], int) and not isinstance(
            spec["default"], bool
        ):
            value = int(value)
        elif (
            spec["kind"] == "float"
            and abs(float(value)) >= FLOAT32_MAX
            and parse_range(spec.get("range", "")).infinity
        ):
            # A float property holds at most FLOAT32_MAX, which is where Blender puts "inf".
            value = math.copysign(math.inf, float(value))
        out[name] = value
    return out


def read_by(spec: Mapping[str, Any], method: str) -> bool:
    """Whether the method ``method`` reads the setting (the panel dims the others)."""
    methods = spec.get("methods") or []
    return not methods or method in methods


def markdown_table(specs: Sequence[Mapping[str, Any]], keys: Sequence[str] = MAIN_SETTINGS) -> str:
    """The panel's settings as a Markdown table, for the documentation: label, keyword,
    default, values and the schema's help."""
    table = _by_name(specs)
    methods = method_names(specs)
    rows = [
        "| Setting | Keyword | Default | Values | What it does |",
        "|---|---|---|---|---|",
    ]
    for key in keys:
        spec = table[key]
        if spec["kind"] == "choice":
            values = ", ".join(f"`{c}`" for c in spec["choices"])
        else:
            values = spec.get("range") or spec["kind"]
        text = spec["help"].strip()
        read = spec.get("methods") or []
        if read and set(read) != set(methods):
            text += f" Read by: {', '.join(read)}."
        cells = [display_name(key), f"`{key}`", f"`{spec['default']}`", values, text]
        rows.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(rows) + "\n"
