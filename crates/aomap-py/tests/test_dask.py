"""The batch on a Dask cluster (two workers on loopback) writes the command line's bytes."""

import pathlib
import pickle
import sys

import pytest

import aomap
from conftest import normal_map, run_cli, write_png

distributed = pytest.importorskip("dask.distributed")

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def test_settings_pickle_as_their_preset():
    s = aomap.Settings(method="combined", radius=float("inf"), gamma=2.0)
    assert pickle.loads(pickle.dumps(s)) == s


def test_a_folder_on_a_local_cluster_gives_the_command_lines_outputs(tmp_path):
    folder = tmp_path / "textures"
    folder.mkdir()
    for i, kind in enumerate(["waves", "bumps"] * 3):
        write_png(folder / f"tex{i}_normal.png", normal_map(kind, 40 + 8 * i))
    (folder / "broken_normal.png").write_bytes(b"not a png")
    sys.path.insert(0, str(EXAMPLES))
    try:
        import dask_folder
    finally:
        sys.path.remove(str(EXAMPLES))
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None)
    with cluster, distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        reports = dask_folder.main(
            [str(folder), str(tmp_path / "dask"), "--method", "horizon", "--files-per-task",
             "2", "--pattern", "*_normal.png"],
            client=client,
        )
    inputs = sorted(folder.glob("*_normal.png"))
    assert [r["input"] for r in reports] == [str(p) for p in inputs]
    assert [r["ok"] for r in reports] == [p.name != "broken_normal.png" for p in inputs]
    good = [p for p in inputs if p.name != "broken_normal.png"]
    run_cli(*good, "--out-dir", tmp_path / "cli", "--method=horizon")
    for p in good:
        name = p.name.replace("_normal.png", "_ao.png")
        assert (tmp_path / "dask" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
