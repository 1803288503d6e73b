"""Files and batches: what `aomap INPUT -o OUTPUT` does, with the same report and errors."""

import json
import os

import numpy as np
import pytest

import aomap
from conftest import normal_map, read_png16, run_cli, write_png


def without_times(report):
    report = dict(report)
    report.pop("ms")
    return report


def test_bake_file_writes_the_command_lines_bytes_and_report(tmp_path):
    png = write_png(tmp_path / "Rock_NormalGL.png", normal_map("bumps", 64))
    (tmp_path / "cli").mkdir()
    cli = json.loads(run_cli(png, "-o", tmp_path / "cli" / "Rock_ao.tga", "--method=combined",
                             "--wrap=auto", "--json").stdout)
    report = aomap.bake_file(png, tmp_path / "Rock_ao.tga", method="combined", wrap="auto")
    assert (tmp_path / "Rock_ao.tga").read_bytes() == (tmp_path / "cli" / "Rock_ao.tga").read_bytes()
    assert report["ok"] and report["error"] is None and report["method"] == "combined"
    cli["output"] = report["output"]
    assert without_times(report) == without_times(cli)
    assert set(report["ms"]) == {"read", "compute", "write", "stages"}
    stages = report["ms"]["stages"]
    assert {"smooth and integrate", "horizon", "differential", "fuse"} <= set(stages)
    assert sum(stages.values()) <= report["ms"]["compute"] + 1e-6


def test_default_output_names_and_extra_outputs(tmp_path):
    png = write_png(tmp_path / "Wall_nrm.png", normal_map("waves", 48))
    report = aomap.bake_file(png, method="horizon", bits=16, height_out=tmp_path / "h.exr",
                             bent_normals_out=tmp_path / "bent.png")
    assert report["output"] == str(tmp_path / "Wall_ao.png")
    for name in ("Wall_ao.png", "h.exr", "bent.png"):
        assert (tmp_path / name).stat().st_size > 0
    ao = aomap.bake(normal_map("waves", 48), method="horizon")
    from conftest import quantise16
    np.testing.assert_array_equal(read_png16(tmp_path / "Wall_ao.png"), quantise16(ao))
    h = aomap.height_file(png)
    assert h["output"] == str(tmp_path / "Wall_height.png") and h["method"] == "height"


def test_packing_into_a_channel(tmp_path):
    from PIL import Image

    png = write_png(tmp_path / "m_normal.png", normal_map("bumps", 32))
    orm = tmp_path / "orm.png"
    Image.new("RGB", (32, 32), (10, 200, 30)).save(orm)
    report = aomap.bake_file(png, pack_into=orm, pack_channel="r")
    assert report["output"] == str(orm)
    with Image.open(orm) as im:
        packed = np.asarray(im)
    assert (packed[..., 1] == 200).all() and (packed[..., 2] == 30).all()
    assert packed[..., 0].min() < 255


def test_file_errors_are_the_right_exceptions(tmp_path):
    png = write_png(tmp_path / "s_normal.png", normal_map("waves", 16))
    with pytest.raises(FileNotFoundError, match="missing.png: no such file"):
        aomap.bake_file(tmp_path / "missing.png")
    aomap.bake_file(png, tmp_path / "o.png")
    with pytest.raises(FileExistsError, match=r"o.png: output exists \(use overwrite=True"):
        aomap.bake_file(png, tmp_path / "o.png")
    aomap.bake_file(png, tmp_path / "o.png", overwrite=True)
    text = tmp_path / "notes.png"
    text.write_text("not an image")
    with pytest.raises(aomap.DecodeError) as e:
        aomap.bake_file(text, tmp_path / "n.png")
    assert isinstance(e.value, OSError) and "notes.png" in str(e.value)
    truncated = tmp_path / "cut_normal.png"
    truncated.write_bytes(png.read_bytes()[:200])
    with pytest.raises(aomap.DecodeError, match="cut_normal.png"):
        aomap.bake_file(truncated, tmp_path / "c.png")
    with pytest.raises(ValueError, match="jpg"):
        aomap.bake_file(png, tmp_path / "o.jpg")
    with pytest.raises(aomap.DecodeError, match=r"too many pixels.*see the max_pixels setting"):
        aomap.bake_file(png, tmp_path / "p.png", max_pixels=100)
    with pytest.raises(ValueError, match="bent_normals_out needs method horizon"):
        aomap.bake_file(
            png, tmp_path / "q.png", method="differential", bent_normals_out=tmp_path / "b.png"
        )
    with pytest.raises(ValueError, match="would replace an input"):
        aomap.bake_file(png, png)
    with pytest.raises(FileNotFoundError):
        aomap.bake_file(png, tmp_path / "no" / "such" / "dir.png")
    assert not (tmp_path / "n.png").exists() and not (tmp_path / "c.png").exists()


def test_a_batch_goes_on_past_failures_and_resumes(tmp_path):
    inputs = [write_png(tmp_path / f"t{i}_normal.png", normal_map("waves", 24 + 8 * i))
              for i in range(4)]
    broken = tmp_path / "broken_normal.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n broken")
    out = tmp_path / "out"
    reports = aomap.bake_files([*inputs, broken], out, method="horizon", directions=4)
    assert [r["ok"] for r in reports] == [True] * 4 + [False]
    assert "broken_normal.png" in reports[-1]["error"]
    assert sorted(os.listdir(out)) == [f"t{i}_ao.png" for i in range(4)]
    # The same bytes as the command line's batch.
    run_cli(*inputs, "--out-dir", tmp_path / "cli", "--method=horizon", "--directions=4")
    for i in range(4):
        assert (out / f"t{i}_ao.png").read_bytes() == (tmp_path / "cli" / f"t{i}_ao.png").read_bytes()
    again = aomap.bake_files(inputs, out, skip_existing=True)
    assert all(r["ok"] and r["skipped"] == "the output exists (skip_existing=True)" for r in again)
    failed = aomap.bake_files(inputs[:1], out)
    assert not failed[0]["ok"] and "overwrite=True" in failed[0]["error"]
    heights = aomap.bake_files(inputs[:2], out, height=True)
    assert [r["output"] for r in heights] == [str(out / "t0_height.png"), str(out / "t1_height.png")]
    with pytest.raises(TypeError, match="list of paths"):
        aomap.bake_files(str(inputs[0]))


def test_an_array_written_gives_the_command_lines_file(tmp_path):
    normals = normal_map("bumps", 48)
    png = write_png(tmp_path / "b_normal.png", normals)
    for name, flags in [("a.png", {"bits": 16}), ("a.tga", {}), ("a.dds", {}), ("a.exr", {})]:
        ao = aomap.bake(normals, method="horizon", **flags)
        aomap.write_ao(ao, tmp_path / name, **flags)
        cli = tmp_path / f"cli_{name}"
        run_cli(png, "-o", cli, "--method=horizon", *[f"--{k}={v}" for k, v in flags.items()])
        assert (tmp_path / name).read_bytes() == cli.read_bytes(), name
    with pytest.raises(FileExistsError):
        aomap.write_ao(ao, tmp_path / "a.png")
    with pytest.raises(ValueError, match="16"):
        aomap.write_ao(ao, tmp_path / "b.tga", bits=16)
    with pytest.raises(ValueError, match="ao must be an H×W array"):
        aomap.write_ao(np.zeros(4), tmp_path / "c.png")
