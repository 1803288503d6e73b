"""Tests of ``integrations/blender/build.py``, the extension packer, and of the committed
manifest. Blender's own manifest validator (shipped in the ``bpy`` package) checks the
manifest and the zip when ``bpy`` is installed."""

from __future__ import annotations

import glob
import importlib.util
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ADDON_DIR

BUILD = ADDON_DIR / "build.py"
MANIFEST = ADDON_DIR / "aomap_bake" / "blender_manifest.toml"

tomllib = pytest.importorskip("tomllib")


def _load_build():
    spec = importlib.util.spec_from_file_location("aomap_blender_build", BUILD)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


build = _load_build()


def _fake_wheel(folder: Path, name: str) -> Path:
    path = folder / name
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("aomap/__init__.py", "")
    return path


def test_committed_manifest():
    data = tomllib.loads(MANIFEST.read_text())
    assert data["schema_version"] == "1.0.0"
    assert data["id"] == "aomap_bake" and data["type"] == "add-on"
    assert data["blender_version_min"] == "4.2.0"
    assert data["license"] == ["SPDX:MIT", "SPDX:Apache-2.0"]
    assert len(data["wheels"]) == 1 and data["wheels"][0].startswith("./wheels/aomap-")


def test_wheel_names_and_platforms():
    info = build.wheel_info(Path("aomap-1.2.3-cp39-abi3-manylinux_2_28_x86_64.whl"))
    assert info == {
        "name": "aomap", "version": "1.2.3", "python": "cp39", "abi": "abi3",
        "platform": "manylinux_2_28_x86_64",
    }
    assert build.blender_platforms("manylinux_2_17_x86_64.manylinux2014_x86_64") == ["linux-x64"]
    assert build.blender_platforms("win_amd64") == ["windows-x64"]
    assert build.blender_platforms("macosx_11_0_arm64") == ["macos-arm64"]
    assert build.blender_platforms("macosx_10_12_universal2") == ["macos-arm64", "macos-x64"]
    assert build.blender_platforms("any") == []
    with pytest.raises(build.BuildError):
        build.blender_platforms("solaris_sparc")
    for bad in ("aomap.zip", "aomap-1.whl", "other-1.0-cp39-abi3-win_amd64.whl"):
        with pytest.raises(build.BuildError):
            build.wheel_info(Path(bad))


def test_manifest_text_rewrites_version_wheels_and_platforms():
    template = MANIFEST.read_text()
    wheels = [
        Path("aomap-2.0.0-cp39-abi3-manylinux_2_28_x86_64.whl"),
        Path("aomap-2.0.0-cp39-abi3-win_amd64.whl"),
    ]
    data = tomllib.loads(build.manifest_text(template, wheels))
    assert data["version"] == "2.0.0"
    assert data["wheels"] == [f"./wheels/{w.name}" for w in wheels]
    assert data["platforms"] == ["linux-x64", "windows-x64"]
    assert data["id"] == "aomap_bake" and data["permissions"]["files"]
    with pytest.raises(build.BuildError, match="different versions"):
        build.manifest_text(template, [wheels[0], Path("aomap-2.0.1-cp39-abi3-win_amd64.whl")])
    with pytest.raises(build.BuildError, match="two wheels serve linux-x64"):
        build.manifest_text(template, [wheels[0], wheels[0]])


def test_build_zip_layout_and_reproducibility(tmp_path):
    committed = MANIFEST.read_bytes()
    wheel = _fake_wheel(tmp_path, "aomap-0.9.1-cp39-abi3-manylinux_2_28_x86_64.whl")
    out = tmp_path / "dist"
    run = [sys.executable, str(BUILD), "--wheel", str(wheel), "--out-dir", str(out)]
    printed = subprocess.run(run, check=True, capture_output=True, text=True).stdout.strip()
    target = out / "aomap_bake-0.9.1.zip"
    assert printed == str(target)
    with zipfile.ZipFile(target) as zf:
        names = zf.namelist()
        manifest = tomllib.loads(zf.read("blender_manifest.toml").decode())
        assert zf.read(f"wheels/{wheel.name}") == wheel.read_bytes()
    assert names == sorted(names)
    assert {"blender_manifest.toml", "__init__.py", "schema.py", "convert.py"} <= set(names)
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]
    assert manifest["wheels"] == [f"./wheels/{wheel.name}"]
    assert manifest["version"] == "0.9.1" and manifest["platforms"] == ["linux-x64"]
    first = target.read_bytes()
    subprocess.run(run, check=True, capture_output=True)
    assert target.read_bytes() == first, "the same inputs give the same zip"
    assert MANIFEST.read_bytes() == committed, "the build leaves the committed manifest alone"


def test_build_reports_bad_inputs(tmp_path):
    res = subprocess.run(
        [sys.executable, str(BUILD), "--wheel", str(tmp_path / "aomap-1.0-cp39-abi3-win_amd64.whl"),
         "--out-dir", str(tmp_path)],
        capture_output=True, text=True,
    )
    assert res.returncode == 1 and "no wheel at" in res.stderr
    res = subprocess.run(
        [sys.executable, str(BUILD), "--maturin", str(tmp_path / "no-maturin"), "--out-dir", str(tmp_path)],
        capture_output=True, text=True,
    )
    assert res.returncode == 1 and "not found" in res.stderr


def blender_validator():
    """Blender's extension command-line tool, from the installed bpy package, or None."""
    spec = importlib.util.find_spec("bpy")
    if spec is None or not spec.submodule_search_locations:
        return None
    for folder in spec.submodule_search_locations:
        found = glob.glob(os.path.join(folder, "*", "scripts", "addons_core", "bl_pkg", "cli", "blender_ext.py"))
        if found:
            return found[0]
    return None


def _validate(path: Path) -> None:
    tool = blender_validator()
    if tool is None:
        pytest.skip("bpy is not installed: Blender's manifest validator is not available")
    res = subprocess.run([sys.executable, tool, "validate", str(path)], capture_output=True, text=True)
    assert res.returncode == 0 and "Success" in res.stdout, res.stdout + res.stderr


def test_blender_validates_the_committed_manifest():
    _validate(MANIFEST.parent)


def test_blender_validates_the_zip(tmp_path):
    wheel = _fake_wheel(tmp_path, "aomap-0.9.1-cp39-abi3-manylinux_2_28_x86_64.whl")
    target = build.build_zip([wheel], tmp_path / "dist")
    _validate(target)
