"""`python -m addon probe`: argument checking (bpy-free: it happens before bpy is imported)."""

import pytest

from addon.cli import main

HDRI_MISSING = "/nonexistent/forest.exr"


def args(**over):
    base = {
        "--hdri": __file__,  # any existing file passes the existence check
        "--reflectivity": ["0.9", "0.6", "0.3"],
        "--edgetint": ["1", "0.9", "0.6"],
        "--albedo": ["0", "0", "0"],
        "--roughness": "0.3",
        "--size": "16",
        "--engine": "eevee",
        "--out": "/tmp/x.exr",
    }
    base.update(over)
    out = ["probe"]
    for k, v in base.items():
        out += [k] + (v if isinstance(v, list) else [v])
    return out


@pytest.mark.parametrize(
    "over,message",
    [
        ({"--hdri": HDRI_MISSING}, "HDRI not found"),
        ({"--reflectivity": ["1.5", "0", "0"]}, "--reflectivity values must lie in"),
        ({"--edgetint": ["-0.1", "0", "0"]}, "--edgetint values must lie in"),
        ({"--albedo": ["0", "2", "0"]}, "--albedo values must lie in"),
        ({"--roughness": "1.2"}, "--roughness must lie in"),
        ({"--size": "0"}, "--size must be between"),
        ({"--out": "/tmp/x.png"}, "--out must name an .exr"),
        ({"--lookup": "lobe", "--roughness": "0.1"}, "--lookup lobe needs --roughness >= 0.15"),
    ],
)
def test_bad_arguments_give_a_clear_error(over, message, capsys):
    assert main(args(**over)) == 2
    assert message in capsys.readouterr().err


def test_engine_choices(capsys):
    with pytest.raises(SystemExit):
        main(args(**{"--engine": "workbench"}))
    assert "invalid choice" in capsys.readouterr().err


def test_unknown_preset_is_a_clear_error(capsys):
    assert main(args(**{"--preset": "unobtainium"})) == 2
    assert "unknown preset 'unobtainium'" in capsys.readouterr().err


def test_preset_fills_and_flags_override():
    from types import SimpleNamespace

    from addon.cli.probe import DEFAULTS, resolve_material
    from addon.presets import load_presets

    gold = load_presets()["gold"]
    a = SimpleNamespace(preset="gold", reflectivity=None, edgetint=None, albedo=None, roughness=0.7)
    resolve_material(a)
    assert a.reflectivity == gold.reflectivity and a.edgetint == gold.edgetint
    assert a.albedo == gold.albedo and a.roughness == 0.7  # the explicit flag wins
    b = SimpleNamespace(preset=None, reflectivity=None, edgetint=None, albedo=None, roughness=None)
    resolve_material(b)
    assert (b.reflectivity, b.roughness) == (DEFAULTS["reflectivity"], DEFAULTS["roughness"])


def test_lobe_roughness_bound_agrees_with_the_bake():
    from addon.cli import probe
    from addon.core.env import bake

    assert probe.LOBE_MIN_ROUGH == bake.LOBE_MIN_ROUGH
