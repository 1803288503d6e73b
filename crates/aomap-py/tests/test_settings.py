"""Settings: the schema's names, defaults, checks and sentences; presets shared with the
command line; stubs and docstrings that follow the schema."""

import inspect
import keyword
import pathlib

import numpy as np
import pytest

import aomap
from aomap import _docs
from conftest import normal_map, quantise16, read_png16, run_cli, write_png


def test_defaults_are_the_command_lines():
    printed = run_cli("preset").stdout
    assert aomap.Settings.from_toml(printed) == aomap.Settings()
    assert aomap.Settings().to_toml() in printed


def test_every_setting_is_a_keyword_and_an_attribute():
    s = aomap.Settings()
    names = [spec["name"] for spec in aomap.specs()]
    assert len(names) == len(set(names)), "keywords must be unique"
    for spec in aomap.specs():
        name = spec["name"]
        assert name.isidentifier() and not keyword.iskeyword(name)
        assert getattr(s, name) == spec["default"]
    # No setting shadows an argument of the functions.
    for f in (aomap.bake, aomap.bake_file, aomap.bake_files, aomap.height_file):
        assert not set(inspect.signature(f).parameters) & set(names) - {"keywords"}
    assert s.to_dict() == {spec["name"]: spec["default"] for spec in aomap.specs()}


@pytest.mark.parametrize(
    "flag, keyword_args",
    [
        ("--mix=1.5", {"mix": 1.5}),
        ("--step=0", {"step": 0}),
        ("--directions=-2", {"directions": -2}),
        ("--white=0.2", {"white": 0.2, "black": 0.3}),
        ("--gamma=-1", {"gamma": -1}),
        ("--suffix=a/b", {"suffix": "a/b"}),
    ],
)
def test_bad_settings_get_the_command_lines_sentence(tmp_path, flag, keyword_args):
    png = write_png(tmp_path / "x_normal.png", normal_map("waves", 16))
    args = [png, "-o", tmp_path / "o.png", flag]
    if "white" in keyword_args:
        args.append("--black=0.3")
    cli = run_cli(*args, check=False)
    assert cli.returncode == 2
    sentence = cli.stderr.strip().splitlines()[-1].removeprefix("error: ")
    with pytest.raises(ValueError) as e:
        aomap.Settings(**keyword_args)
    assert str(e.value) in sentence, (str(e.value), sentence)
    with pytest.raises(ValueError):
        aomap.bake(normal_map("waves", 16), **keyword_args)


def test_bad_choices_get_the_presets_sentence(tmp_path):
    preset = tmp_path / "bad.toml"
    preset.write_text('method = "ambient"\n')
    cli = run_cli("preset", "--preset", preset, check=False)
    assert cli.returncode == 2
    with pytest.raises(ValueError) as e:
        aomap.Settings(method="ambient")
    assert str(e.value) == "invalid method: unknown method 'ambient' (expected differential, horizon, raytrace or combined)"
    assert str(e.value).removeprefix("invalid method: ") in cli.stderr


def test_unknown_and_mistyped_settings_are_refused():
    with pytest.raises(ValueError, match="unknown setting 'raduis'"):
        aomap.Settings(raduis=3)
    with pytest.raises(TypeError, match="expected a number"):
        aomap.Settings(radius=[3])
    with pytest.raises(ValueError, match="not a number"):
        aomap.Settings(radius="far")
    s = aomap.Settings()
    with pytest.raises(ValueError, match="invalid mix"):
        s.mix = 2
    assert s.mix == 0.5, "a refused assignment leaves the settings unchanged"
    with pytest.raises(AttributeError):
        s.nothing  # noqa: B018
    s.radius = 48
    assert s.radius == 48.0 and isinstance(s.radius, float)
    s.bits = 16
    assert s.bits == 16
    assert np.float32(0.25) and aomap.Settings(mix=np.float32(0.25)).mix == 0.25


def test_presets_round_trip_between_python_and_the_command_line(tmp_path):
    s = aomap.Settings(method="horizon", radius=20, directions=8, gamma=1.8, invert=True,
                       wrap="clamp", bits=16, suffix="_occ")
    preset = tmp_path / "p.toml"
    s.save(preset)
    with pytest.raises(FileExistsError):
        s.save(preset)
    s.save(preset, overwrite=True)
    assert aomap.Settings.load(preset) == s
    # The command line reads the Python preset and resolves it to the same settings...
    printed = run_cli("preset", "--preset", preset).stdout
    assert aomap.Settings.from_toml(printed) == s
    # ...and bakes the same texels with it.
    normals = normal_map("bumps", 48)
    png = write_png(tmp_path / "b_normal.png", normals)
    out = tmp_path / "cli.png"
    run_cli(png, "-o", out, "--preset", preset)
    np.testing.assert_array_equal(quantise16(aomap.bake(normals, s)), read_png16(out))
    # A preset the command line wrote, read by Python.
    cli_preset = tmp_path / "cli.toml"
    cli_preset.write_text(run_cli("preset", "--method=combined", "--mix=0.25").stdout)
    loaded = aomap.Settings.load(cli_preset)
    assert (loaded.method, loaded.mix) == ("combined", 0.25)
    assert loaded == aomap.Settings(method="combined", mix=0.25)
    with pytest.raises(FileNotFoundError):
        aomap.Settings.load(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("radius = 'far'\n")
    with pytest.raises(ValueError, match="bad.toml"):
        aomap.Settings.load(tmp_path / "bad.toml")


def test_keywords_change_a_settings_object_without_mutating_it():
    s = aomap.Settings(method="horizon")
    t = s.replace(radius=8)
    assert (s.radius, t.radius, t.method) == (32.0, 8.0, "horizon")
    normals = normal_map("waves", 32)
    np.testing.assert_array_equal(
        aomap.bake(normals, s, radius=8), aomap.bake(normals, method="horizon", radius=8)
    )
    with pytest.raises(TypeError, match="aomap.Settings"):
        aomap.bake(normals, {"method": "horizon"})
    assert "radius=8.0" in repr(t) and "method=\"horizon\"" in repr(t)


def test_the_stub_is_generated_from_the_schema():
    stub = pathlib.Path(aomap.__file__).with_name("__init__.pyi")
    assert stub.read_text() == _docs.stub_text(), (
        "__init__.pyi is out of date: run `python -m aomap._stubgen`"
    )
    assert pathlib.Path(aomap.__file__).with_name("py.typed").exists()
    for spec in aomap.specs():
        assert f"    {spec['name']}: " in stub.read_text()


def test_docstrings_list_every_setting_with_its_default():
    for name in _docs.FUNCTIONS:
        doc = getattr(aomap, name).__doc__
        for spec in aomap.specs():
            assert f"\n{spec['name']} : " in doc, (name, spec["name"])
    assert "default 32.0" in aomap.bake.__doc__
    assert aomap.__version__.count(".") == 2
