#!/usr/bin/env python3
"""Packs the aomap Blender extension: ``dist/aomap_bake-<version>.zip``.

    python integrations/blender/build.py --wheel target/wheels/aomap-0.1.0-cp39-abi3-manylinux_2_28_x86_64.whl
    python integrations/blender/build.py              # builds the wheel with maturin first

The zip is what Blender's *Install from Disk* takes: ``blender_manifest.toml`` at its root,
the add-on's Python files beside it and the aomap wheel in ``wheels/``, which Blender installs
into the extension's own environment. The manifest in the zip is the committed
``aomap_bake/blender_manifest.toml`` with three fields rewritten for the wheels bundled:
``version`` (the wheels' aomap version, so the extension and the library it carries are
numbered alike), ``wheels`` (their paths) and ``platforms`` (the Blender platforms they
serve). The committed file is never modified.

``--wheel`` may be given once per platform (Linux, Windows, macOS wheels of one version): the
extension then lists them all and Blender picks the one for its platform. The zip's entries
are sorted and dated 1980-01-01, so the same inputs give the same bytes.

Standard library only.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path
from typing import Dict, List, Sequence

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
PACKAGE = HERE / "aomap_bake"
MANIFEST = "blender_manifest.toml"
EXTENSION_ID = "aomap_bake"

# Wheel platform tags (the part after the last "-") to Blender's platform names.
_PLATFORMS = [
    (re.compile(r"^(many|musl)?linux.*_x86_64$"), "linux-x64"),
    (re.compile(r"^(many|musl)?linux.*_aarch64$"), "linux-arm64"),
    (re.compile(r"^win_amd64$"), "windows-x64"),
    (re.compile(r"^win_arm64$"), "windows-arm64"),
    (re.compile(r"^macosx_.*_arm64$"), "macos-arm64"),
    (re.compile(r"^macosx_.*_x86_64$"), "macos-x64"),
    (re.compile(r"^macosx_.*_universal2$"), "macos-arm64 macos-x64"),
]


class BuildError(Exception):
    """A problem with the inputs, reported as one sentence."""


def wheel_info(path: Path) -> Dict[str, str]:
    """The parts of a wheel file name (``name-version[-build]-python-abi-platform.whl``)."""
    name = path.name
    if not name.endswith(".whl"):
        raise BuildError(f"{name} is not a wheel (.whl)")
    parts = name[: -len(".whl")].split("-")
    if len(parts) not in (5, 6):
        raise BuildError(f"{name} is not a wheel file name (name-version-python-abi-platform.whl)")
    info = {
        "name": parts[0],
        "version": parts[1],
        "python": parts[-3],
        "abi": parts[-2],
        "platform": parts[-1],
    }
    if info["name"].lower() != "aomap":
        raise BuildError(f"{name} is not an aomap wheel")
    return info


def blender_platforms(platform_tag: str) -> List[str]:
    """The Blender platforms a wheel's platform tag (possibly several, joined by ".") serves;
    empty for a pure-Python ``any`` wheel."""
    out: List[str] = []
    for tag in platform_tag.split("."):
        if tag == "any":
            continue
        for pattern, names in _PLATFORMS:
            if pattern.match(tag):
                out.extend(n for n in names.split() if n not in out)
                break
        else:
            raise BuildError(f"wheel platform {tag!r} has no Blender platform")
    return out


def _toml_list(values: Sequence[str]) -> str:
    return "[" + ", ".join('"' + v.replace("\\", "/").replace('"', "") + '"' for v in values) + "]"


def _set_field(text: str, key: str, value: str) -> str:
    """Replaces the top-level ``key = ...`` (a string or a possibly multi-line list) by
    ``key = value``, or appends it when missing."""
    pattern = re.compile(rf"^{key}[ \t]*=[ \t]*(\[[^\]]*\]|\"[^\"\n]*\")[ \t]*$", re.M)
    line = f"{key} = {value}"
    if pattern.search(text):
        return pattern.sub(lambda _: line, text, count=1)
    return text.rstrip("\n") + "\n" + line + "\n"


def manifest_text(template: str, wheels: Sequence[Path]) -> str:
    """The manifest for the zip: ``template`` with version, wheels and platforms set for
    ``wheels``. Raises BuildError when the wheels differ in version or share a platform."""
    infos = [wheel_info(w) for w in wheels]
    versions = sorted({i["version"] for i in infos})
    if len(versions) != 1:
        raise BuildError(f"the wheels have different versions: {', '.join(versions)}")
    platforms: List[str] = []
    for w, info in zip(wheels, infos):
        for p in blender_platforms(info["platform"]):
            if p in platforms:
                raise BuildError(f"two wheels serve {p}; give one wheel per platform ({w.name})")
            platforms.append(p)
    text = _set_field(template, "version", f'"{versions[0]}"')
    text = _set_field(text, "wheels", _toml_list([f"./wheels/{w.name}" for w in wheels]))
    if platforms:
        text = _set_field(text, "platforms", _toml_list(platforms))
    _check_manifest(text, wheels)
    return text


def _check_manifest(text: str, wheels: Sequence[Path]) -> None:
    try:
        import tomllib  # Python 3.11+
    except ImportError:
        return
    data = tomllib.loads(text)
    expected = [f"./wheels/{w.name}" for w in wheels]
    if data.get("id") != EXTENSION_ID or data.get("wheels") != expected:
        raise BuildError("the rewritten manifest does not read back as written")


def package_files() -> List[Path]:
    """The add-on's files to pack: everything in ``aomap_bake/`` except caches, compiled
    files and the manifest (which the zip gets rewritten)."""
    out = []
    for path in sorted(PACKAGE.rglob("*")):
        rel = path.relative_to(PACKAGE)
        if path.is_dir() or "__pycache__" in rel.parts or path.suffix in {".pyc", ".pyo"}:
            continue
        if rel.parts[0] in {"wheels"} or rel.name == MANIFEST or rel.name.startswith("."):
            continue
        out.append(path)
    return out


def _add(zf: zipfile.ZipFile, name: str, data: bytes) -> None:
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)


def build_zip(wheels: Sequence[Path], out_dir: Path) -> Path:
    """Writes ``out_dir/aomap_bake-<version>.zip`` and returns its path."""
    wheels = [Path(w).resolve() for w in wheels]
    for w in wheels:
        if not w.is_file():
            raise BuildError(f"no wheel at {w}")
    template = (PACKAGE / MANIFEST).read_text(encoding="utf-8")
    manifest = manifest_text(template, wheels)
    version = wheel_info(wheels[0])["version"]
    out_dir.mkdir(parents=True, exist_ok=True)
    target = out_dir / f"{EXTENSION_ID}-{version}.zip"
    entries = {MANIFEST: manifest.encode("utf-8")}
    for path in package_files():
        entries[path.relative_to(PACKAGE).as_posix()] = path.read_bytes()
    for w in wheels:
        entries[f"wheels/{w.name}"] = w.read_bytes()
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}-", dir=out_dir)
    os.close(fd)
    try:
        with zipfile.ZipFile(tmp, "w") as zf:
            for name in sorted(entries):
                _add(zf, name, entries[name])
        os.replace(tmp, target)
    except BaseException:
        os.unlink(tmp)
        raise
    return target


def build_wheel(out_dir: Path, maturin: str) -> Path:
    """Builds the aomap wheel with maturin into ``out_dir`` and returns its path."""
    cmd = [maturin, "build", "--release", "-m", str(ROOT / "crates/aomap-py/Cargo.toml"), "-o", str(out_dir)]
    print("build.py: " + " ".join(cmd), file=sys.stderr)
    try:
        subprocess.run(cmd, cwd=ROOT, check=True)
    except FileNotFoundError:
        raise BuildError(f"{maturin} not found: install maturin (pip install maturin) or pass --wheel")
    except subprocess.CalledProcessError as e:
        raise BuildError(f"maturin failed with exit status {e.returncode}")
    wheels = sorted(out_dir.glob("aomap-*.whl"), key=lambda p: p.stat().st_mtime)
    if not wheels:
        raise BuildError(f"maturin wrote no aomap wheel into {out_dir}")
    return wheels[-1]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Pack the aomap Blender extension zip.")
    parser.add_argument(
        "--wheel",
        action="append",
        type=Path,
        metavar="PATH",
        help="an aomap wheel to bundle (repeat for one wheel per platform); "
        "default: build one with maturin",
    )
    parser.add_argument(
        "--out-dir",
        type=Path,
        default=ROOT / "dist",
        metavar="DIR",
        help="where the zip goes (default: dist/ at the repository root)",
    )
    parser.add_argument(
        "--maturin", default="maturin", help="the maturin command used without --wheel"
    )
    args = parser.parse_args(argv)
    try:
        if args.wheel:
            wheels = args.wheel
            target = build_zip(wheels, args.out_dir)
        else:
            with tempfile.TemporaryDirectory(prefix="aomap-wheel-") as tmp:
                target = build_zip([build_wheel(Path(tmp), args.maturin)], args.out_dir)
    except (BuildError, OSError) as e:
        print(f"build.py: error: {e}", file=sys.stderr)
        return 1
    print(target)
    return 0


if __name__ == "__main__":
    sys.exit(main())
