"""The gallery command (issue 5, "Headless"): contact sheet layout, PNG writer, one small render.

bpy-free: the PNG writer is read back by matplotlib (an independent decoder), the sheet layout
and sRGB encoding are checked against their definitions, bad arguments give clear errors.
Blender tier: 2 presets x 2 roughness at 16 px through the command line entry point; the gold
tile is yellower than the silver one; a grid tile matches the single-sphere probe render.
"""

import glob
import os
from types import SimpleNamespace

import numpy as np
import pytest

from addon.cli import gallery

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def forest():
    pattern = os.path.join(
        ROOT, ".venv", "lib", "python3*", "site-packages", "bpy", "*", "datafiles", "studiolights"
    )
    found = glob.glob(os.path.join(pattern, "world", "forest.exr"))
    if not found:
        pytest.skip("Blender's bundled forest.exr is not installed")
    return found[0]


def test_png_round_trip(tmp_path):
    mpl_image = pytest.importorskip("matplotlib.image")
    rng = np.random.default_rng(3)
    img = rng.integers(0, 256, size=(7, 11, 3), dtype=np.uint8)
    path = str(tmp_path / "x.png")
    gallery.write_png(path, img)
    back = mpl_image.imread(path)
    assert back.shape == (7, 11, 3)
    np.testing.assert_array_equal(np.round(back * 255).astype(np.uint8), img)


def test_png_rejects_bad_shape(tmp_path):
    with pytest.raises(ValueError, match="H, W, 3"):
        gallery.write_png(str(tmp_path / "x.png"), np.zeros((4, 4), np.uint8))


def test_contact_sheet_layout():
    s, gap, bg = 3, 2, 0.25
    tiles = np.zeros((2, 3, s, s, 4), np.float32)
    for r in range(2):
        for c in range(3):
            tiles[r, c, ..., :3] = 10 * r + c
            tiles[r, c, ..., 3] = 1.0
    tiles[1, 2, 0, 0] = (0.0, 0.0, 0.0, 0.0)  # transparent pixel -> background
    sheet = gallery.contact_sheet(tiles, gap, bg)
    assert sheet.shape == (2 * s + 3 * gap, 3 * s + 4 * gap, 3)
    for r in range(2):
        for c in range(3):
            y, x = gap + r * (s + gap), gap + c * (s + gap)
            block = sheet[y : y + s, x : x + s, 0]
            if (r, c) == (1, 2):
                assert block[0, 0] == bg
                block = block.ravel()[1:]
            assert np.all(block == 10 * r + c)
    assert np.all(sheet[:gap] == bg) and np.all(sheet[:, :gap] == bg)
    assert np.all(sheet[gap + s : 2 * gap + s] == bg)


def test_contact_sheet_rejects_bad_tiles():
    with pytest.raises(ValueError, match="rows, cols"):
        gallery.contact_sheet(np.zeros((2, 2, 3, 4, 4)), 1)


def test_srgb_encoding():
    x = np.array([0.0, 0.0031308, 0.18, 0.5, 1.0, 4.0, np.nan, np.inf])
    got = gallery.to_srgb8(x)
    want = [0, 10, 118, 188, 255, 255, 0, 0]  # IEC 61966-2-1 values rounded to 8 bits
    np.testing.assert_array_equal(got, want)
    assert gallery.to_srgb8(np.array([0.25]), exposure=1.0)[0] == gallery.to_srgb8([0.5])[0]


def test_roughness_steps():
    assert gallery.roughness_steps(6) == [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
    assert gallery.roughness_steps(1) == [0.5]


def _args(**kw):
    base = dict(
        hdri=__file__, out="x.png", size=16, roughness_steps=2, presets="", exposure=0.0, samples=1
    )
    base.update(kw)
    return SimpleNamespace(**base)


@pytest.mark.parametrize(
    "kw, match",
    [
        (dict(hdri="/nonexistent.exr"), "not found"),
        (dict(out="x.exr"), r"\.png"),
        (dict(size=2), "--size"),
        (dict(roughness_steps=0), "--roughness-steps"),
        (dict(samples=0), "--samples"),
        (dict(exposure=float("nan")), "--exposure"),
        (dict(presets="gold,unobtainium"), "unobtainium"),
    ],
)
def test_bad_arguments(kw, match):
    presets = {"gold": object(), "silver": object()}
    with pytest.raises((ValueError, FileNotFoundError), match=match):
        gallery.validate(_args(**kw), presets)


def test_preset_selection_keeps_order():
    presets = {"gold": 1, "silver": 2, "copper": 3}
    assert gallery.validate(_args(presets="copper, gold"), presets) == [("copper", 3), ("gold", 1)]
    assert [n for n, _ in gallery.validate(_args(), presets)] == ["gold", "silver", "copper"]


@pytest.mark.blender
def test_gallery_render(tmp_path):
    mpl_image = pytest.importorskip("matplotlib.image")
    from addon.cli import main

    hdri = forest()
    out = str(tmp_path / "sheet.png")
    size = 16
    rc = main(
        [
            "gallery",
            "--hdri",
            hdri,
            "--out",
            out,
            "--size",
            str(size),
            "--roughness-steps",
            "2",
            "--presets",
            "gold,silver",
        ]
    )
    assert rc == 0
    sheet = mpl_image.imread(out)
    gap = gallery.gap_for(size)
    assert sheet.shape == (2 * size + 3 * gap, 2 * size + 3 * gap, 3)
    assert np.all(np.isfinite(sheet))
    assert os.path.isfile(str(tmp_path / "sheet.txt"))

    # sphere pixels of the rough-1 tiles (column 1): gold row 0, silver row 1
    c = -1.0 + (np.arange(size) + 0.5) * 2.0 / size
    inside = (c[None, :] ** 2 + c[:, None] ** 2) < 0.8

    def tile(r, col):
        y, x = gap + r * (size + gap), gap + col * (size + gap)
        return sheet[y : y + size, x : x + size][inside]

    for col in (0, 1):
        gold, silver = tile(0, col).mean(0), tile(1, col).mean(0)
        # yellowness: blue relative to red + green (sRGB-encoded means)
        assert gold[2] / (gold[0] + gold[1]) < 0.8 * silver[2] / (silver[0] + silver[1])
        assert gold.min() > 0.05 and silver.min() > 0.05  # lit, not black


@pytest.mark.blender
def test_grid_tile_matches_probe(tmp_path):
    """A tile of the one-frame grid is the probe render of the same material (pixel-aligned)."""
    from addon.blender import probe as bl_probe
    from addon.blender import scene as bl_scene
    from addon.presets import load_presets

    hdri = forest()
    size = 16
    p = load_presets()["copper"]
    params = {
        "Base Color": p.albedo,
        "Reflectivity": p.reflectivity,
        "Edge Tint": p.edgetint,
        "Roughness": 0.5,
    }
    # Rung 2: the layout of the grid is what is tested, and rung 2's group builds and compiles
    # in a fraction of the default rung's time (CI).
    bake = bl_probe.bake_from_hdri(hdri, lights=False)
    single = bl_probe.ProbeScene(bake, size, "eevee", hdri=hdri, lookup="dominant").render(
        params, str(tmp_path / "one.exr")
    )
    bl_scene.reset()
    mats = gallery.group_materials(bake, [[dict(params, Roughness=0.2), params]], lookup="dominant")
    sc = gallery.grid_scene(mats, size, "eevee", 1, hdri)
    tiles = gallery.render_grid(sc, str(tmp_path / "grid.exr"), size, 1, 2)
    a, b = tiles[0, 1], single
    np.testing.assert_array_equal(a[..., 3] > 0.5, b[..., 3] > 0.5)  # same silhouette pixels
    on = b[..., 3] > 0.5
    # The grid draws the probe's own 512 x 256 sphere, shifted by whole pixels, so a tile is the
    # probe's image to Eevee's half-float film (2e-3, as tests/test_world_pruned_group.py); with
    # the 128 x 64 sphere it drew before, interpolated normals differed by up to ~3e-4 rad and
    # this needed 2% per pixel. Silhouette pixels are partly covered: the inner disc only.
    inner = on & (np.hypot(*np.meshgrid(np.arange(size) - 7.5, np.arange(size) - 7.5)) < 6)
    rel = np.abs(a[inner, :3] - b[inner, :3]) / np.maximum(b[inner, :3], 1e-3)
    assert rel.max() < 2e-3, rel.max()
