"""Batches spread over a Dask cluster.

aomap is a pure function of each file (the same input and settings give the same bytes), so a
library of maps scales out by handing groups of files to workers: each group is one
:func:`aomap.bake_files` call, which itself uses every core of its worker. Nothing is shared
between workers but the file system the paths point into (a network share, or a local disk for
a `LocalCluster`).

Needs the optional dependency ``dask[distributed]`` (``pip install aomap[dask]``).
"""

from __future__ import annotations

import os
from typing import Any, Dict, List, Optional, Sequence

from . import Settings, _settings, bake_files


def _group(inputs: List[str], size: int) -> List[List[str]]:
    return [inputs[i : i + size] for i in range(0, len(inputs), size)]


def _bake_group(paths: List[str], out_dir: Optional[str], preset: str, options: Dict[str, Any]):
    # Runs on a worker: the settings travel as their TOML preset.
    return bake_files(paths, out_dir, settings=Settings.from_toml(preset), **options)


def bake_files_on(
    client: Any,
    inputs: Sequence["os.PathLike[str] | str"],
    out_dir: "Optional[os.PathLike[str] | str]" = None,
    *,
    files_per_task: int = 4,
    overwrite: bool = False,
    skip_existing: bool = False,
    height: bool = False,
    settings: Optional[Settings] = None,
    **keywords: Any,
) -> List[Dict[str, Any]]:
    """:func:`aomap.bake_files` on the workers of the Dask ``client``.

    The inputs are cut into groups of ``files_per_task`` files, one task each; the reports come
    back in the order of ``inputs``, as from :func:`aomap.bake_files` (a failed file is a
    report with ``ok`` False; the other files go on). Paths must mean the same files on every
    worker.
    """
    if files_per_task < 1:
        raise ValueError(f"invalid files_per_task = {files_per_task}: must be at least 1")
    preset = _settings(settings, keywords).to_toml()
    paths = [os.fspath(p) for p in inputs]
    out = None if out_dir is None else os.fspath(out_dir)
    if out is not None:
        os.makedirs(out, exist_ok=True)
    options = {"overwrite": overwrite, "skip_existing": skip_existing, "height": height}
    groups = _group(paths, files_per_task)
    futures = client.map(
        _bake_group, groups, out_dir=out, preset=preset, options=options, pure=False
    )
    reports: List[Dict[str, Any]] = []
    for group_reports in client.gather(futures):
        reports.extend(group_reports)
    return reports
