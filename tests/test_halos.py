"""Core and halo (addon/core/env/halos.py): a light with a dim halo, shaded as two lights."""

import dataclasses
import math

import numpy as np
import pytest

from addon.core.env import equirect, halos, lights

H, W = 256, 512


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _haloed_softbox(halo=1.5, centre=(0.3, -1.0, 0.4), core_deg=3.0, halo_deg=7.0):
    """Dark studio with one softbox: a uniform disc of radiance 50 inside ``core_deg`` and a
    dim halo of radiance ``halo`` out to ``halo_deg`` (studio.exr's main softbox: 90% of its
    power a uniform 3-degree disc, 10% out to 7 degrees; halos.py)."""
    d = equirect.directions(H, W)
    angle = np.degrees(np.arccos(np.clip(d @ _unit(centre), -1, 1)))
    img = np.where(angle < core_deg, 50.0, np.where(angle < halo_deg, halo, 0.002))
    return img[..., None] * np.array([1.0, 0.9, 0.8])


def _split(ext, rows):
    return halos.split_halos(ext, rows, halos.HALO_KURTOSIS)


OM, D = equirect.solid_angles(H, W), equirect.directions(H, W)


def test_a_uniform_disc_has_kurtosis_four_thirds_and_stays_whole():
    """E|z|^4 / (E|z|^2)^2 = 4/3 for a uniform disc of whitened radius 2 (any uniform ellipse);
    the texel staircase of a 3-degree disc at 256 rows moves it a little."""
    ext = lights.extract_lights(_haloed_softbox(halo=0.002))  # no halo: a uniform disc
    (light,) = ext.lights
    kurt, radius = halos.whitened_profile(light, ext.excess[0], OM, D)
    assert kurt == pytest.approx(4.0 / 3.0, abs=0.03)
    assert radius == pytest.approx(2.0, rel=0.03)  # the whitened disc's own radius
    assert halos.core_and_halo(light, ext.excess[0], OM, D) == [(light, ext.excess[0])]
    assert _split(ext, 8) is ext


def test_an_elongated_uniform_light_stays_whole():
    """Whitening by the light's own axis makes a uniform strip's kurtosis that of a uniform
    ellipse-like shape, below the threshold (a 1 x 8 degree band: measured 1.69)."""
    d = D
    el, az = np.degrees(np.arcsin(d[..., 2])), np.degrees(np.arctan2(d[..., 1], d[..., 0]))
    strip = (np.abs(el - 20) < 0.5) & (np.abs(az) < 4)
    img = 0.002 + 50.0 * strip[..., None] * np.array([1.0, 0.9, 0.8])
    ext = lights.extract_lights(img)
    (light,) = ext.lights
    assert light.aspect < 0.3
    kurt, _ = halos.whitened_profile(light, ext.excess[0], OM, D)
    assert kurt < halos.HALO_KURTOSIS
    assert len(_split(ext, 8).lights) == 1


def test_a_haloed_softbox_is_split_into_a_core_and_a_halo_that_sum_to_it():
    whole = lights.extract_lights(_haloed_softbox())
    (light,) = whole.lights
    kurt, _ = halos.whitened_profile(light, whole.excess[0], OM, D)
    assert kurt > halos.HALO_KURTOSIS
    split = _split(whole, 2)
    core, halo = split.lights
    # The core is the 3-degree disc: its RMS angle is the disc's (radius / sqrt 2), where the
    # whole light's is inflated by the halo (2.58 against 2.12 degrees).
    assert math.degrees(core.spread) == pytest.approx(3.0 / math.sqrt(2.0), rel=0.05)
    assert light.spread > 1.15 * core.spread
    assert halo.spread > light.spread and halo.luminance_power < 0.3 * light.luminance_power
    # A partition of the light: residual unchanged, excesses, powers and texels add up; both
    # are scheduled as the whole light.
    assert split.residual is whole.residual
    np.testing.assert_allclose(sum(split.excess), whole.excess[0], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(core.power + halo.power, light.power, rtol=1e-6)
    assert core.n_texels + halo.n_texels == light.n_texels
    assert core.whole is light and halo.whole is light
    assert core.peak_luminance == pytest.approx(light.peak_luminance, rel=1e-6)
    # No row left: the light stays whole.
    assert _split(whole, 1) is not None and len(_split(whole, 1).lights) == 1


def test_core_and_halo_shade_a_haloed_softbox_that_one_ellipse_cannot():
    """The softbox's exact single scatter (F = 1) on the 24 px probe, its highlight at mu_o 0.5
    (v.h 0.5, where the ellipse stretches across), against the light model of the whole light
    and of its core and halo: relL2 at rough 0.15 / 0.2 18.0 / 6.6% for one ellipse, 0.5 / 1.0%
    for the two (measured); at 0.3 both 0.5-0.6%."""
    from addon.core.light_shading import lights_array
    from tools.light_shapes import model_error

    whole = lights.extract_lights(_haloed_softbox(centre=(-0.87, 0.5, 0.0)))
    split = _split(whole, 2)
    assert len(split.lights) == 2
    for rough, one_above, two_below in ((0.15, 0.15, 0.01), (0.2, 0.05, 0.015), (0.3, 0, 0.01)):
        one = model_error(lights_array(whole.lights, 1), whole.excess[0], 24, rough)
        two = model_error(lights_array(split.lights, 2), whole.excess[0], 24, rough)
        print(f"rough {rough}: one ellipse {100 * one:.1f}%, core and halo {100 * two:.1f}%")
        assert one > one_above and two < two_below


def test_the_bake_splits_halos_by_default_in_the_rows_left():
    from addon.core.env import bake

    with pytest.raises(ValueError, match="halo kurtosis"):
        halos.split_halos(lights.extract_lights(_haloed_softbox()), 8, -1.0)
    cfg = bake.EnvConfig(lights_max=1)
    assert cfg.lights_halo_kurtosis == halos.HALO_KURTOSIS  # on by default
    got = bake.extract_lights(_haloed_softbox(), cfg)
    assert len(got.lights) == 2
    assert {bake.schedule_size(x, cfg) for x in got.lights} == {
        bake.schedule_size(got.lights[0].whole, cfg)
    }
    none_left = dataclasses.replace(cfg, lights_split_slots=0)
    assert len(bake.extract_lights(_haloed_softbox(), none_left).lights) == 1
    off = dataclasses.replace(cfg, lights_halo_kurtosis=0.0)
    assert len(bake.extract_lights(_haloed_softbox(), off).lights) == 1
    assert "lights_halo_kurtosis" not in off.to_json() and "lights_halo_kurtosis" in cfg.to_json()


def test_the_bake_leaves_compact_lights_whole():
    """A compact light (spread at most EnvConfig.lights_max_spread_deg) stays one light
    however heavy its tail: a 1-degree disc with a glow out to 2.5 degrees."""
    from addon.core.env import bake

    sun = _haloed_softbox(halo=1.0, core_deg=1.0, halo_deg=2.5)
    cfg = bake.EnvConfig(lights_max=1)
    ext = lights.extract_lights(sun, max_lights=1)
    (light,) = ext.lights
    assert math.degrees(light.spread) < cfg.lights_max_spread_deg
    assert halos.whitened_profile(light, ext.excess[0], OM, D)[0] > halos.HALO_KURTOSIS
    assert len(halos.split_halos(ext, 2).lights) == 2  # without the bake's min_spread
    assert len(bake.extract_lights(sun, cfg).lights) == 1
    every = dataclasses.replace(cfg, lights_halo_min_deg=0.0)  # studies: compact ones too
    assert len(bake.extract_lights(sun, every).lights) == 2
    assert "lights_halo_min_deg" in every.to_json() and "lights_halo_min_deg" not in cfg.to_json()
