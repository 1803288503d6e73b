"""Bakes the AO of every normal map in a folder on a Dask cluster.

    python dask_folder.py TEXTURES OUT_DIR --pattern '*_normal.png'   # a local cluster
    python dask_folder.py TEXTURES OUT_DIR --scheduler tcp://farm:8786 --method combined

With ``--scheduler``, the same code runs on a real cluster: start ``dask scheduler`` on one
machine and ``dask worker tcp://farm:8786`` on each of the others (each with ``pip install
aomap``), and give paths every worker sees (a shared drive).
"""

from __future__ import annotations

import argparse
import pathlib
import sys
from typing import List, Optional

import aomap
from aomap.distributed import bake_files_on


def main(argv: Optional[List[str]] = None, client=None) -> List[dict]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=pathlib.Path)
    parser.add_argument("out_dir", type=pathlib.Path)
    parser.add_argument("--scheduler", help="address of a running Dask scheduler")
    parser.add_argument("--workers", type=int, default=2, help="local workers (no --scheduler)")
    parser.add_argument("--method", default="differential")
    parser.add_argument("--files-per-task", type=int, default=4)
    parser.add_argument("--pattern", default="*",
                        help="the files to take, e.g. '*_NormalGL.*' (every image by default)")
    args = parser.parse_args(argv)

    from dask.distributed import Client, LocalCluster

    inputs = sorted(p for p in args.folder.glob(args.pattern) if p.suffix.lower() in SUFFIXES)
    own = client is None
    if own:
        if args.scheduler:
            client = Client(args.scheduler)
        else:
            cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1,
                                   host="127.0.0.1", dashboard_address=None)
            client = Client(cluster)
    try:
        reports = bake_files_on(client, inputs, args.out_dir, method=args.method,
                                files_per_task=args.files_per_task)
    finally:
        if own:
            client.close()
    failed = [r for r in reports if not r["ok"]]
    for r in failed:
        print(f"error: {r['error']}", file=sys.stderr)
    print(f"{len(reports) - len(failed)} written, {len(failed)} failed")
    return reports


SUFFIXES = {".png", ".jpg", ".jpeg", ".tga", ".tif", ".tiff", ".exr", ".dds", ".bmp", ".webp"}

if __name__ == "__main__":
    main()
