"""aomap: ambient occlusion maps from tangent-space normal maps.

In memory, a normal map is a NumPy array (or anything ``numpy.asarray`` takes: a Pillow image,
an imageio or OpenImageIO result, Blender's pixels reshaped to H×W×4)::

    import aomap
    ao = aomap.bake(normals, method="combined", radius=48)   # float32 H×W in [0, 1]

On files, :func:`bake_file` does what ``aomap INPUT -o OUTPUT`` does (every format, DDS,
packing into a channel, atomic writes that never replace a file unless ``overwrite=True``) and
returns the command line's JSON report as a dict; :func:`bake_files` runs a batch on the Rust
thread pool.

Every function takes the settings as keyword arguments: the keys of ``aomap preset``'s TOML
(``method``, ``radius``, ``convention``, ``gamma``, ``bits``...), with the command line's
defaults, checks and error sentences; or a :class:`Settings` object (``settings=``), which also
loads and saves presets. :func:`specs` lists them; each function's docstring describes them.

Errors: ``ValueError`` for settings and arrays, ``FileNotFoundError``/``FileExistsError``/
``OSError`` for files, :class:`DecodeError` (an ``OSError``) for files that are not images aomap
can decode, :class:`InternalError` for bugs. The GIL is released while aomap computes.
"""

from __future__ import annotations

import copyreg as _copyreg
import json as _json
import os as _os
from typing import Any, Callable, Dict, List, Optional, Sequence, Union

import numpy as _np

from . import _aomap
from ._aomap import DecodeError, InternalError, Settings, __version__

__all__ = [
    "Settings",
    "DecodeError",
    "InternalError",
    "bake",
    "height",
    "bent_normals",
    "decide",
    "bake_file",
    "height_file",
    "bake_files",
    "specs",
    "output_name",
    "write_ao",
    "__version__",
]

_Path = Union[str, "_os.PathLike[str]"]


def specs() -> List[Dict[str, Any]]:
    """Every setting of the schema, in the order presets list them: its keyword (``name``), TOML
    key (``key``), command-line flag, kind, default, choices, help, range and the methods that
    read it."""
    return _aomap.specs()


def write_ao(
    ao: Any,
    path: _Path,
    *,
    overwrite: bool = False,
    settings: Optional[Settings] = None,
    **keywords: Any,
) -> None:
    """Writes an AO array (H×W: floats in [0, 1], or integers over their full range) to ``path``
    as ``aomap -o PATH`` writes its output: the format from the extension (PNG, TIFF, TGA, EXR,
    DDS), the ``bits``, ``compression`` and ``dds_format`` settings, the same checks, and an
    atomic write that replaces an existing file only with ``overwrite=True``. The bytes equal the
    command line's for the same AO."""
    _aomap.write_ao(_np.asarray(ao), _os.fspath(path), _settings(settings, keywords), overwrite)


def output_name(input: _Path, suffix: str = "_ao", ext: str = "png") -> str:
    """The file name the command line gives the output of ``input``: its stem without the
    normal-map suffix (``_NormalGL``, ``_nrm``...), then ``suffix``, then ``.ext``:
    ``output_name("tex/Rock_NormalGL.jpg") == "Rock_ao.png"``."""
    return _aomap.output_name(_os.fspath(input), suffix, ext)


def _settings(settings: Optional[Settings], keywords: Dict[str, Any]) -> Settings:
    if settings is None:
        return Settings(**keywords)
    if not isinstance(settings, Settings):
        raise TypeError(f"settings must be an aomap.Settings, found {type(settings).__name__}")
    return settings.replace(**keywords) if keywords else settings


def _path(p: Optional[_Path]) -> Optional[str]:
    return None if p is None else _os.fspath(p)


def bake(
    normals: Any,
    settings: Optional[Settings] = None,
    *,
    mask: Any = None,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
    **keywords: Any,
):
    height_map = keywords.get("height_map")
    array = None
    if height_map is not None and not isinstance(height_map, (str, _os.PathLike)):
        array = keywords.pop("height_map")
    elif height_map is not None:
        keywords["height_map"] = _os.fspath(height_map)
    return _aomap.bake(_np.asarray(normals), _settings(settings, keywords), mask, array, progress)


def height(normals: Any, settings: Optional[Settings] = None, **keywords: Any):
    return _aomap.height(_np.asarray(normals), _settings(settings, keywords))


def bent_normals(normals: Any, settings: Optional[Settings] = None, **keywords: Any):
    return _aomap.bent_normals(_np.asarray(normals), _settings(settings, keywords))


def decide(normals: Any, settings: Optional[Settings] = None, **keywords: Any) -> Dict[str, Any]:
    return _json.loads(_aomap.decide(_np.asarray(normals), _settings(settings, keywords)))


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
    **keywords: Any,
) -> Dict[str, Any]:
    report = _aomap.bake_file(
        _os.fspath(input),
        _path(output),
        _settings(settings, keywords),
        overwrite,
        _path(height_out),
        _path(bent_normals_out),
        _path(pack_into),
        _path(mask),
        progress,
    )
    return _json.loads(report)


def height_file(
    input: _Path,
    output: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    progress: Optional[Callable[[str, Optional[float]], Any]] = None,
    settings: Optional[Settings] = None,
    **keywords: Any,
) -> Dict[str, Any]:
    report = _aomap.height_file(
        _os.fspath(input), _path(output), _settings(settings, keywords), overwrite, progress
    )
    return _json.loads(report)


def bake_files(
    inputs: Sequence[_Path],
    out_dir: Optional[_Path] = None,
    *,
    overwrite: bool = False,
    skip_existing: bool = False,
    height: bool = False,
    settings: Optional[Settings] = None,
    **keywords: Any,
) -> List[Dict[str, Any]]:
    if isinstance(inputs, (str, bytes, _os.PathLike)):
        raise TypeError("inputs must be a list of paths (for one file, use bake_file)")
    reports = _aomap.bake_files(
        [_os.fspath(p) for p in inputs],
        _path(out_dir),
        _settings(settings, keywords),
        overwrite,
        skip_existing,
        height,
    )
    return [_json.loads(r) for r in reports]


from ._docs import document as _document  # noqa: E402

_document(globals())


def _reduce_settings(settings: Settings):
    return (Settings.from_toml, (settings.to_toml(),))


# Settings travel to other processes (multiprocessing, Dask workers) as their TOML preset.
_copyreg.pickle(Settings, _reduce_settings)
