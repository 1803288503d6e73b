"""The package's docstrings and type stubs, made from the settings schema (``aomap.specs()``).

The schema lives in Rust, declared once per setting; the docstrings are composed from it when
the package is imported, and ``__init__.pyi`` is generated from it: ``python -m aomap._stubgen``
rewrites the stub, and the test suite fails when the committed stub differs from what the
schema gives.
"""

from __future__ import annotations

import math
from typing import Any, Dict, List

from . import _aomap

# Parameter descriptions several functions share.
_SETTINGS = """settings : Settings, optional
    A settings object; the keywords below change it.
"""
_PROGRESS = """progress : callable, optional
    Called as ``progress(stage, done)`` while the computation runs (from aomap's threads, with
    the GIL): ``stage`` names what runs (``"read"``, ``"integrate"``, ``"horizon"``,
    ``"raytrace"``, …, ``"write"``) and ``done`` is the fraction of it done, or None where the
    stage reports none. An exception it raises stops the computation and is raised by the call;
    so does Ctrl-C (``KeyboardInterrupt``), with or without a callback.
"""
_NORMALS_AS = """normals : array_like
    The normal map, as for :func:`bake`.
""" + _SETTINGS

# What each function does and the arguments it has besides the settings, in numpydoc style.
_FUNCTIONS: Dict[str, str] = {
    "bake": """The ambient occlusion of a normal map, in memory.

Parameters
----------
normals : array_like
    The normal map, H×W×3 (RGB) or H×W×4 (RGBA, alpha ignored): uint8 (``n = 2v/255 − 1``),
    uint16 (``n = 2v/65535 − 1``), or float32/float64, read as signed vectors in [−1, 1] when
    any value is below 0 and as colours in [0, 1] (``n = 2v − 1``) otherwise. Any memory
    layout; copied once into aomap's compact buffer (float64 narrowed to float32).
{settings}mask : array_like, optional
    H×W validity mask, white (1.0, or the dtype's maximum) = valid: other texels neither occlude
    nor are occluded and get ``fill``.
height_map : array_like or str, optional
    A height (displacement) map of the same surface for horizon, raytrace and combined: an H×W
    array (integers over their full range, floats as they are; any size of the same aspect
    ratio) or a file name. Its depth is fitted to the normals unless ``height_depth`` is given.
{progress}
Returns
-------
numpy.ndarray
    float32 H×W in [0, 1], 1 = unoccluded: the texels ``aomap INPUT`` writes, before
    quantisation.
""",
    "height": """The height field integrated from a normal map, as ``aomap height`` computes it.

Parameters
----------
{normals_as}
Returns
-------
numpy.ndarray
    float32 H×W, in texels (the unit of the map's width), mean zero.
""",
    "bent_normals": """The bent normals of a normal map: per texel, the mean unoccluded direction.

Needs ``method="horizon"`` or ``"combined"``.

Parameters
----------
{normals_as}
Returns
-------
numpy.ndarray
    float32 H×W×3, signed unit vectors in the map's convention (as ``--bent-normals-out``
    writes them, before encoding).
""",
    "decide": """The automatic decisions for a normal map, with their evidence.

Parameters
----------
{normals_as}
Returns
-------
dict
    ``convention`` and ``wrap``: what a bake with these settings uses; ``convention_evidence``
    and ``wrap_evidence``: the detectors' scores when the setting is ``auto`` (else None),
    the same fields as the JSON report's ``decisions``.
""",
    "bake_file": """``aomap INPUT [-o OUTPUT]``: a normal-map file in, its AO file out.

Parameters
----------
input : str or os.PathLike
    The normal map: PNG, JPEG, TGA, TIFF, BMP, WebP, EXR or DDS.
output : str or os.PathLike, optional
    The AO file; its extension picks the format. Default: next to the input, named like the
    command line names it (``Bricks_NormalGL.jpg`` → ``Bricks_ao.png``).
overwrite : bool
    Replace existing outputs (never otherwise).
height_out, bent_normals_out : str or os.PathLike, optional
    Also write the integrated height field / the bent normals (horizon and combined).
pack_into : str or os.PathLike, optional
    Write the AO into channel ``pack_channel`` of this image (created when missing) instead.
mask : str or os.PathLike, optional
    A validity mask image, white = valid.
{progress}{settings}
Returns
-------
dict
    The JSON report ``aomap --json`` prints: input, output, settings, decisions, size, times.
    Outputs are written all or none, atomically; a failure raises.
""",
    "height_file": """``aomap height INPUT [-o OUTPUT]``: the height field of a normal-map file.

Parameters
----------
input : str or os.PathLike
    The normal map.
output : str or os.PathLike, optional
    The height file. Default: next to the input, ``<name>_height.png``.
overwrite : bool
    Replace an existing output.
{progress}{settings}
Returns
-------
dict
    The JSON report, as for :func:`bake_file`.
""",
    "bake_files": """A batch: many normal-map files, in parallel on aomap's thread pool.

Parameters
----------
inputs : sequence of str or os.PathLike
    The files, each processed (named files are never skipped for their names).
out_dir : str or os.PathLike, optional
    Where the outputs go (created when missing); default next to each input.
overwrite : bool
    Replace existing outputs.
skip_existing : bool
    Skip, not fail, a file whose output exists: the way to resume a batch.
height : bool
    Write height fields (``aomap height``) instead of AO maps.
{settings}
Returns
-------
list of dict
    One JSON report per input, in order. A failure is a report (``ok`` False, ``error`` the
    sentence), and the batch goes on; Ctrl-C stops it before the next file.
""",
}
FUNCTIONS: Dict[str, str] = {
    name: text.replace("{normals_as}", _NORMALS_AS).replace("{settings}", _SETTINGS)
    .replace("{progress}", _PROGRESS)
    for name, text in _FUNCTIONS.items()
}


def _default(spec: Dict[str, Any]) -> str:
    d = spec["default"]
    if isinstance(d, float) and math.isinf(d):
        return "inf"
    return repr(d)


def settings_section() -> str:
    """The settings as a numpydoc parameter list."""
    lines = ["Settings (keywords)", "-------------------"]
    for s in _aomap.specs():
        kind = {"choice": " | ".join(repr(_choice(s, c)) for c in s["choices"])}.get(
            s["kind"], s["kind"]
        )
        lines.append(f"{s['name']} : {kind}, default {_default(s)}")
        help_text = s["help"].rstrip(".")
        if s["range"]:
            help_text += f" ({s['range']})"
        lines.append(f"    {help_text}. {s['details']}".rstrip())
        if len(s["methods"]) < 4:
            lines.append(f"    Read by: {', '.join(s['methods'])}.")
    return "\n".join(lines) + "\n"


def document(namespace: Dict[str, Any]) -> None:
    """Gives each function of the package its docstring: what it does, then the settings."""
    section = settings_section()
    for name, text in FUNCTIONS.items():
        namespace[name].__doc__ = text + "\n" + section


def _choice(spec: Dict[str, Any], name: str) -> Any:
    """A choice as the keyword takes it: ``bits`` takes 8 and 16, the others names."""
    return int(name) if isinstance(spec["default"], int) and name.isdigit() else name


def _annotation(spec: Dict[str, Any]) -> str:
    if spec["name"] == "height_map":
        # A file name, auto or none; bake also takes an array.
        return "Union[str, os.PathLike[str], npt.ArrayLike]"
    if spec["kind"] == "choice":
        return "Literal[" + ", ".join(repr(_choice(spec, c)) for c in spec["choices"]) + "]"
    return {"float": "float", "int": "int", "bool": "bool", "text": "str"}[spec["kind"]]


def _stub_default(spec: Dict[str, Any]) -> str:
    d = spec["default"]
    if isinstance(d, float) and math.isinf(d):
        return "..."
    return repr(d)


def _keywords(indent: str) -> List[str]:
    return [
        f"{indent}{s['name']}: {_annotation(s)} = {_stub_default(s)},"
        for s in _aomap.specs()
    ]


def stub_text() -> str:
    """The type stub of the package, ``__init__.pyi``."""
    kw = "\n".join(_keywords("    "))
    attrs = "\n".join(f"    {s['name']}: {_annotation(s)}" for s in _aomap.specs())
    init_kw = "\n".join(_keywords("        "))
    return f'''# Generated from the settings schema by `python -m aomap._stubgen`; do not edit.
import os
from typing import Any, Callable, Dict, List, Literal, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str

_Path = Union[str, os.PathLike[str]]

class DecodeError(OSError): ...
class InternalError(RuntimeError): ...

class Settings:
{attrs}
    def __init__(
        self,
        *,
{init_kw}
    ) -> None: ...
    @staticmethod
    def from_toml(text: str) -> Settings: ...
    @staticmethod
    def load(path: _Path) -> Settings: ...
    def to_toml(self) -> str: ...
    def save(self, path: _Path, overwrite: bool = False) -> None: ...
    def replace(self, **keywords: Any) -> Settings: ...
    def to_dict(self) -> Dict[str, Any]: ...

def specs() -> List[Dict[str, Any]]: ...
def output_name(input: _Path, suffix: str = "_ao", ext: str = "png") -> str: ...
def write_ao(
    ao: npt.ArrayLike,
    path: _Path,
    *,
    overwrite: bool = False,
    settings: Optional[Settings] = None,
{kw}
) -> None: ...
def bake(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
    mask: Optional[npt.ArrayLike] = None,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
{kw}
) -> npt.NDArray[np.float32]: ...
def height(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
{kw}
) -> npt.NDArray[np.float32]: ...
def bent_normals(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
{kw}
) -> npt.NDArray[np.float32]: ...
def decide(
    normals: npt.ArrayLike,
    settings: Optional[Settings] = None,
    *,
{kw}
) -> Dict[str, Any]: ...
def bake_file(
    input: _Path,
    output: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    height_out: Optional[_Path] = None,
    bent_normals_out: Optional[_Path] = None,
    pack_into: Optional[_Path] = None,
    mask: Optional[_Path] = None,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
    settings: Optional[Settings] = None,
{kw}
) -> Dict[str, Any]: ...
def height_file(
    input: _Path,
    output: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
    settings: Optional[Settings] = None,
{kw}
) -> Dict[str, Any]: ...
def bake_files(
    inputs: Sequence[_Path],
    out_dir: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    skip_existing: bool = False,
    height: bool = False,
    settings: Optional[Settings] = None,
{kw}
) -> List[Dict[str, Any]]: ...
'''

