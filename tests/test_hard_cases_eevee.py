"""Issue 6: the hard cases rendered in Eevee: every pixel finite, >= 0 and never brighter than
the brightest texel of the environment (every term is a weighted average of it, times an
albedo <= 1). One probe scene, one shader compile, 16 px renders."""

import os
import tempfile
import warnings

import numpy as np
import pytest

pytestmark = pytest.mark.blender

HARD = {
    "mirror white metal": {"Reflectivity": (1, 1, 1), "Edge Tint": (1, 1, 1), "Roughness": 0.0},
    "mirror r=1 g=0 white albedo": {
        "Base Color": (1, 1, 1),
        "Reflectivity": (1, 1, 1),
        "Edge Tint": (0, 0, 0),
        "Roughness": 0.0,
    },
    "rough 1 white albedo r=1 g=0": {
        "Base Color": (1, 1, 1),
        "Reflectivity": (1, 1, 1),
        "Edge Tint": (0, 0, 0),
        "Roughness": 1.0,
    },
    "r=0 g=0 white albedo": {
        "Base Color": (1, 1, 1),
        "Reflectivity": (0, 0, 0),
        "Edge Tint": (0, 0, 0),
        "Roughness": 0.0,
    },
    "out of range": {
        "Base Color": (2, -1, 3),
        "Reflectivity": (1.5, -0.5, 2),
        "Edge Tint": (-1, 2, 0.5),
        "Roughness": 4.0,
    },
}


def sunny_env(h=32):
    rng = np.random.default_rng(6)
    img = np.exp(rng.normal(0.0, 0.5, (h, 2 * h, 3))).astype(np.float32)
    img[6:8, 20:22] = 2.0e3  # a small intense sun
    return img


@pytest.fixture(scope="module")
def probe_scene():
    from addon.blender import probe
    from addon.core.env import bake as env_bake

    cfg = env_bake.EnvConfig(
        specular_levels=9,
        specular_heights=(16, 16, 8, 8, 8, 8, 8, 8),
        multiple_height=8,
        diffuse_height=8,
    )
    env = sunny_env()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        baked = env_bake.bake_environment(env, cfg)
    return probe.ProbeScene(baked, 16, "eevee"), float(env.max())


@pytest.mark.parametrize("case", sorted(HARD))
def test_hard_case_pixels_are_finite_and_bounded(probe_scene, case):
    scene, top = probe_scene
    params = {"Base Color": (0, 0, 0), **HARD[case]}
    with tempfile.TemporaryDirectory() as tmp:
        pixels = scene.render(params, os.path.join(tmp, "hard.exr"))
    rgb = pixels[..., :3]
    assert np.all(np.isfinite(rgb)), case
    assert rgb.min() >= 0.0, case
    # Eevee's film is half float: allow its rounding (2^-10 relative) on top of the bound.
    assert rgb.max() <= top * (1.0 + 2e-3), (case, rgb.max(), top)
    if case != "out of range":
        # No black fireflies: the environment is positive everywhere and every case reflects or
        # diffuses something in every channel, so every sphere pixel (silhouette included) is lit.
        sphere = pixels[..., 3] > 0.5
        assert np.all(rgb[sphere] > 0.0), (case, int((rgb[sphere] <= 0).sum()))
