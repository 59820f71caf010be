"""Rung 5's lights: extraction spread, the bake with lights, and the exact BRDF of a light
against the project's independent reference (probe_reference.single_scatter)."""

import tempfile

import numpy as np
import pytest

from addon.core import light_shading
from addon.core import probe_reference as pr
from addon.core.env import bake, equirect, lights

GOLD = ((0.944, 0.776, 0.373), (0.998, 0.981, 0.751))


def _sun_env(h=256, row=80, col=300, value=2000.0):
    env = np.zeros((h, 2 * h, 3), np.float32)
    env[row, col] = (value, 0.8 * value, 0.6 * value)
    return env


@pytest.mark.parametrize("rough", [0.3, 0.7])
def test_a_light_matches_the_exact_single_scatter_of_its_texel(rough):
    """One bright texel: light_shading.shade of the extracted light against the reference's
    quadrature of the same texel (sub-degree texel, so a point light is right: < 1.5%)."""
    env = _sun_env()
    ext = lights.extract_lights(env, k=10.0, max_lights=4)
    assert len(ext.lights) == 1
    arr = light_shading.lights_array(ext.lights, 4)
    normals, _, _, interior = pr.probe_pixels(24)
    view = np.broadcast_to(pr.VIEW, normals.shape)
    got = light_shading.shade(arr, normals, view, rough, *GOLD)
    want = pr.single_scatter(env, normals, rough, *GOLD)
    sel = interior & (want.max(-1) > 1e-3 * want.max())
    rel = np.linalg.norm(got[sel] - want[sel]) / np.linalg.norm(want[sel])
    assert rel < 0.015, rel


def test_spread_is_the_rms_angle_of_the_power():
    h = 512
    d = equirect.directions(h, 2 * h)
    centre = np.array([0.3, -0.5, 0.81])
    centre /= np.linalg.norm(centre)
    radius = np.radians(6.0)
    disc = (d @ centre) > np.cos(radius)
    env = np.repeat(np.where(disc[..., None], 100.0, 0.01), 3, axis=-1).astype(np.float32)
    (light,) = lights.extract_lights(env, k=10.0, max_lights=4).lights
    # a uniform disc of angular radius rho: RMS angle rho / sqrt(2)
    assert light.spread == pytest.approx(radius / np.sqrt(2), rel=0.03)
    assert np.degrees(np.arccos(light.direction @ centre)) < 0.1


def test_bake_with_lights_keeps_the_residual_in_the_levels_and_round_trips():
    env = _sun_env(h=64, row=20, col=40) + np.float32(0.5)
    cfg = bake.EnvConfig(lights_max=4, specular_levels=3, specular_heights=(16, 16))
    b = bake.bake_environment(env, cfg)
    residual = lights.extract_lights(env, 10.0, 4).residual
    assert b.lights.shape == (4, 8) and b.lights[0, 4:7].max() > 0 and not b.lights[1:].any()
    np.testing.assert_array_equal(b.specular[0], residual)  # level 0: the residual itself
    full = bake.bake_environment(env, bake.EnvConfig(specular_levels=3, specular_heights=(16, 16)))
    assert full.lights is None
    for a, c in zip(b.multiple, full.multiple, strict=True):
        np.testing.assert_array_equal(a, c)  # M (and Q) always see the whole environment
    with tempfile.TemporaryDirectory() as tmp:
        b.write(tmp)
        back = bake.EnvBake.load(tmp)
    np.testing.assert_allclose(back.lights, b.lights)
