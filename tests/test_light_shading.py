"""Rung 5's lights: extraction spread, the bake with lights, and the exact BRDF of a light
against the project's independent reference (probe_reference.single_scatter)."""

import dataclasses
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
    assert (
        b.lights.shape == (4, light_shading.COLUMNS)
        and b.lights[0, 4:7].max() > 0
        and not b.lights[1:].any()
    )
    np.testing.assert_array_equal(b.specular[0], residual)  # level 0: the residual itself
    full = bake.bake_environment(env, bake.EnvConfig(specular_levels=3, specular_heights=(16, 16)))
    assert full.lights is None
    for a, c in zip(b.multiple, full.multiple, strict=True):
        np.testing.assert_array_equal(a, c)  # M (and Q) always see the whole environment
    with tempfile.TemporaryDirectory() as tmp:
        b.write(tmp)
        back = bake.EnvBake.load(tmp)
    np.testing.assert_allclose(back.lights, b.lights)


def _sun_and_disc_env(h=128, radius_deg=6.0):
    """A dim sky, a one-texel sun and a bright disc (spread = radius / sqrt 2 = 4.2 degrees)."""
    env = _sun_env(h=h, row=30, col=60, value=5000.0) + np.float32(0.5)
    d = equirect.directions(h, 2 * h)
    centre = np.array([-0.4, 0.6, 0.3])
    disc = (d @ (centre / np.linalg.norm(centre))) > np.cos(np.radians(radius_deg))
    return env + np.where(disc[..., None], np.float32(40.0), np.float32(0.0))


SCHEDULED = bake.EnvConfig(
    lights_max=3,
    lights_wide_deg=30.0,
    lights_wide_ratio=2.0,
    specular_levels=5,
    specular_heights=(32, 32, 16, 16),
    specular_tail=0.0,
)


def test_light_from_levels_follow_the_lobe_width():
    """A light leaves the levels whose alpha is at least ratio x its spread: 0.75 for a compact
    light (spread <= 1 degree), 2 for a wider one; a light too wide for every level stays."""
    rough = [0.0, 0.25, 0.5, 0.75, 1.0]  # alpha 0, 0.0625, 0.25, 0.5625, 1
    spreads = np.radians([0.0, 0.5, 1.0, 1.5, 4.0, 20.0, 60.0])
    got = bake.light_from_levels(spreads, rough, SCHEDULED)
    assert got == [0, 1, 1, 1, 2, 4, 5]
    assert SCHEDULED.lights_compact_ratio == 0.75 and SCHEDULED.lights_wide_ratio == 2.0


def test_a_scheduled_light_stays_in_the_levels_below_its_from_level():
    """The bake takes light j out of levels m_j and up only: at every level the level's energy
    plus the power of the lights taken out of it is the whole environment's level energy."""
    env = _sun_and_disc_env()
    b = bake.bake_environment(env, SCHEDULED)
    full = bake.bake_environment(env, dataclasses.replace(SCHEDULED, lights_max=0))
    arr = light_shading.as_array(b.lights)
    m = arr[:, light_shading.FROM_LEVEL]
    assert arr[0, 3] < np.radians(1.0) and m[0] == 0  # the sun: out of every level
    assert arr[1, 3] == pytest.approx(np.radians(6.0 / np.sqrt(2)), rel=0.05) and m[1] == 2
    for lev, (img, ref) in enumerate(zip(b.specular, full.specular, strict=True)):
        om = equirect.solid_angles(*img.shape[:2])[..., None]
        taken = arr[m <= lev, 4:7].sum(0)
        np.testing.assert_allclose(
            (img * om).sum((0, 1)) + taken, (ref * om).sum((0, 1)), rtol=0.01
        )
        h = img.shape[0]
        at_disc = (equirect.directions(h, 2 * h) @ arr[1, :3]).argmax()
        ratio = img.reshape(-1, 3)[at_disc] / ref.reshape(-1, 3)[at_disc]
        assert np.all(ratio > 0.97) if lev < 2 else np.all(ratio < 0.9), (lev, ratio)


def test_rough_rows_get_light_free_copies_of_the_levels_they_read():
    """EnvConfig.lights_free_rough: the levels that the table rows >= it read
    (lookup_mix.free_first_level on) and that keep a light get a copy with every light out, the
    same as a bake that takes every light out of every level; the levels as scheduled are
    unchanged; write/load keep them."""
    from addon.core import lookup_mix

    env = _sun_and_disc_env()
    b = bake.bake_environment(env, SCHEDULED)
    off = bake.bake_environment(env, dataclasses.replace(SCHEDULED, lights_free_rough=None))
    out = dataclasses.replace(SCHEDULED, lights_wide_ratio=0.0, lights_compact_ratio=0.0)
    all_out = bake.bake_environment(env, out)
    m = light_shading.as_array(b.lights)[:, light_shading.FROM_LEVEL]
    first = lookup_mix.free_first_level(
        b.specular_rough, SCHEDULED.lights_free_rough, lookup_mix.load()["residual"]
    )
    want = [i for i in range(first, len(b.specular)) if i < m.max()]
    assert want and b.lights_free_rough == SCHEDULED.lights_free_rough
    assert [i for i, f in enumerate(b.specular_free) if f is not None] == want
    assert off.specular_free is None and off.lights_free_rough is None
    for i in want:
        np.testing.assert_allclose(b.specular_free[i], all_out.specular[i], rtol=1e-5, atol=1e-6)
        assert not np.allclose(b.specular_free[i], b.specular[i], rtol=0.05)  # the disc left
    for img, ref in zip(b.specular, off.specular, strict=True):
        np.testing.assert_array_equal(img, ref)
    with tempfile.TemporaryDirectory() as tmp:
        b.write(tmp)
        back = bake.EnvBake.load(tmp)
    assert back.lights_free_rough == b.lights_free_rough
    for f, g in zip(back.specular_free, b.specular_free, strict=True):
        assert (f is None) == (g is None)
        if f is not None:
            np.testing.assert_allclose(f, g, rtol=1e-3)  # EXR half/float storage


def test_free_rows_never_read_below_the_first_copied_level():
    """Every lookup of the shipped residual table's rows >= free_rough, for every pixel
    roughness that reads them, reads levels >= free_first_level on the default levels (else a
    free row would read a level that still holds a light whose gate it opens)."""
    from addon.core import lookup_mix
    from addon.core.env import prefilter

    table = lookup_mix.load()["residual"]
    free_rough = bake.EnvConfig().lights_free_rough
    levels = list(prefilter.DEFAULT_ROUGH)
    first = lookup_mix.free_first_level(levels, free_rough, table)
    rough = np.linspace(0.0, 1.0, 1001)
    i0, f = lookup_mix.rows_at(table, rough)
    keys, w = np.asarray(table["keys"]), np.asarray(table["weights"])
    row_rough = np.asarray(table["rough"])
    checked = 0
    for dr, share in ((0, 1.0 - f), (1, f)):
        row = i0 + dr
        for k in range(keys.shape[1]):
            read = (w[row, :, k].max(axis=1) > 0) & (share > 0)
            read &= lookup_mix.is_free(row_rough[row], free_rough)
            x = np.clip(keys[row, k, 1] * rough, 0.0, 1.0)[read]
            c = np.interp(x, levels, np.arange(len(levels)))
            assert np.all(np.floor(c + 1e-9) >= first), (k, x.min())
            checked += x.size
    assert checked > 0


def test_light_gates_are_the_lookups_level_shares():
    """light_gates: 1 for a light out of every level, 0 for one in every level, and for the
    plain lookup (the mirror table) the level weight on levels >= m_j."""
    from addon.core import lookup_mix

    mu = np.linspace(0.05, 1.0, 40)
    level_rough = [0.0, 0.25, 0.5, 0.75, 1.0]
    table = lookup_mix.load()["residual"]
    for rough in (0.0, 0.3, 0.62, 1.0):
        g = lookup_mix.light_gates(table, mu, rough, level_rough, [0, 5, 2])
        np.testing.assert_allclose(g[:, 0], 1.0, atol=1e-12)
        np.testing.assert_allclose(g[:, 1], 0.0, atol=1e-12)
        assert np.all((g[:, 2] >= -1e-12) & (g[:, 2] <= 1 + 1e-12))
        plain = lookup_mix.light_gates(lookup_mix.mirror_table(), mu, rough, level_rough, [2])
        want = np.clip(np.interp(rough, level_rough, range(5)) - 1.0, 0.0, 1.0)
        np.testing.assert_allclose(plain[:, 0], want, atol=1e-12)


def test_disc_mean_is_the_average_of_ggx_over_a_disc():
    """The closed form (light_shading's module docstring) against a fine polar quadrature of
    the slope-space GGX over the disc, on both branches (centre outside and inside the disc,
    a lobe much narrower than the disc), and its point limit P22(d) as the disc shrinks."""
    r = (np.arange(400) + 0.5) / 400
    ph = (np.arange(400) + 0.5) / 400 * 2.0 * np.pi
    for d, b, a in [
        (0.0, 1.0, 1.0),
        (1.0, 0.5, 0.3),
        (2.0, 1.0, 0.5),
        (0.3, 1.0, 0.1),
        (0.9, 1.0, 0.02),
    ]:
        rr = np.sqrt(r)[:, None] * b  # equal-area rings
        x, y = d + rr * np.cos(ph), rr * np.sin(ph)
        want = np.mean(1.0 / (np.pi * a * a * np.square(1.0 + (x * x + y * y) / (a * a))))
        got = light_shading.disc_mean(d * d, b * b, a * a)
        assert abs(got / want - 1.0) < 2e-3, (d, b, a, got, want)
    for d, a in [(0.0, 0.1), (0.2, 0.1), (1.0, 0.5)]:
        point = a * a / (np.pi * np.square(a * a + d * d))
        np.testing.assert_allclose(light_shading.disc_mean(d * d, 1e-14, a * a), point, rtol=1e-6)


def _disc_errors(mu_o, rough, span, **kw):
    """(relL2, MRE) of shade against the exact single scatter of a 1-degree uniform disc over
    +-span lobe widths about its highlight (MRE over the pixels the disc lights)."""
    n, v, ref, row = pr.disc_light_case(mu_o, rough, span=span)
    got = light_shading.shade(row, n, v, rough, np.ones(3), np.ones(3), **kw)[:, 0]
    lit = ref > 1e-6 * ref.max()
    rel = np.linalg.norm(got - ref) / np.linalg.norm(ref)
    mre = np.mean(np.abs(got - ref)[lit] / (ref[lit] + 1e-3 * ref.mean()))
    return rel, mre


@pytest.mark.parametrize("mu_o", [0.7, 0.95])
def test_a_disc_light_is_the_lobe_averaged_over_the_disc(mu_o):
    """A lobe about as wide as the light sees its extent. The shipped model averages GGX over
    the light taken as a uniform disc (closed form): at rough 0.1, where the 1-degree disc's
    spread is 1.2 x alpha, its relL2 over the highlight is 2.5% at mu_o 0.7 and 0.2% at 0.95,
    where the widened GGX shipped before errs 12.4% and 9.8% (tools/light_sweep.py
    --disc-only); over +-10 lobe widths (the tail) MRE 0.8% and 0.2% against 5.3% and 5.2%."""
    for rough in (0.1, 0.2):
        disc, widened = (
            _disc_errors(mu_o, rough, 2.5),
            _disc_errors(mu_o, rough, 2.5, model="widened"),
        )
        assert disc[0] < 0.35 * widened[0], (rough, disc, widened)
    assert _disc_errors(mu_o, 0.1, 2.5)[0] < 0.03
    disc, widened = _disc_errors(mu_o, 0.1, 10.0), _disc_errors(mu_o, 0.1, 10.0, model="widened")
    assert disc[1] < 0.2 * widened[1] and disc[1] < 0.01, (disc, widened)


def test_a_disc_light_at_grazing_angles_trades_peak_for_tail():
    """At mu_o 0.35 (v.h 0.35: the light's half vectors fill an ellipse of aspect 2.9, which the
    closed form takes as a circle in a stretched frame) the disc model is not uniformly better:
    over the highlight at rough 0.1 relL2 19.6% against the widened GGX's 24.5%, at rough 0.2
    4.9% against 3.5%; over the tail MRE 5.7% against 8.1% at rough 0.1 and 0.8% against 2.8%
    at rough 0.2. The bounds hold both models to what was measured."""
    for rough, near_max, tail_max in ((0.1, 0.21, 0.065), (0.2, 0.055, 0.01)):
        near, tail = _disc_errors(0.35, rough, 2.5)[0], _disc_errors(0.35, rough, 10.0)[1]
        assert near < near_max and tail < tail_max, (rough, near, tail)
        assert tail < _disc_errors(0.35, rough, 10.0, model="widened")[1]


def test_a_point_light_is_the_same_in_both_models():
    """Spread 0: the disc model's closed form is the point light's GGX, as the widened one is."""
    n, v, _, row = pr.disc_light_case(0.7, 0.3)
    row = row.copy()
    row[0, 3] = 0.0
    disc = light_shading.shade(row, n, v, 0.3, *GOLD)
    widened = light_shading.shade(row, n, v, 0.3, *GOLD, model="widened", tail_reach=None)
    np.testing.assert_allclose(disc, widened, rtol=1e-9)


@pytest.mark.parametrize("mu_o", [0.35, 0.7])
def test_the_widened_model_is_widened_across_the_plane_of_incidence(mu_o):
    """model="widened" (shipped before the disc model; studies). Near the highlight, h moves
    |dl| / 2 in the plane of incidence and |dl| / (2 v.h) across it, so its widening is
    anisotropic: against the exact single scatter of a 1-degree uniform disc at rough 0.2 it
    errs less than the isotropic widening (alpha'^2 = alpha^2 + 0.5 sigma^2), by half or more at
    grazing mu_o 0.35 (measured 3.6% against 8.9% relL2; 1.3% against 1.5% at 0.7), and far
    less than a point light."""
    n, v, ref, row = pr.disc_light_case(mu_o, 0.2)

    def err(**kw):
        got = light_shading.shade(row, n, v, 0.2, np.ones(3), np.ones(3), model="widened", **kw)
        return np.linalg.norm(got[:, 0] - ref) / np.linalg.norm(ref)

    aniso, iso = err(), err(widen=0.5, widen_across=False)
    point = err(widen=0.0, widen_across=False)
    assert aniso < iso and aniso < 0.5 * point
    if mu_o < 0.5:
        assert aniso < 0.5 * iso and aniso < 0.05


@pytest.mark.parametrize("mu_o", [0.35, 0.7])
def test_the_widened_model_keeps_the_lobes_own_tail(mu_o):
    """model="widened": away from a compact light the lobe convolved with it is the lobe
    itself, while the widened GGX's tail is heavier by alpha_x alpha_y / alpha^2. Its cap (the
    unwidened D at the representative point, TAIL_REACH 0.25) restores the tail: over +-10
    lobe widths about a 1-degree disc's highlight at rough 0.1, the MRE falls by three quarters
    or more (measured 135% -> 8.1% at mu_o 0.35, 64% -> 5.3% at 0.7; tools/light_sweep.py
    --tail). Over the highlight itself (+-2.5 widths) the relL2 stays within half a point at
    rough 0.2 and at rough 0.1 and mu_o 0.7."""
    wide = {"model": "widened"}
    (_, capped), (_, widened) = (
        _disc_errors(mu_o, 0.1, 10.0, **wide),
        _disc_errors(mu_o, 0.1, 10.0, tail_reach=None, **wide),
    )
    assert capped < 0.25 * widened
    for rough in (0.2, 0.1) if mu_o > 0.5 else (0.2,):
        (capped, _), (widened, _) = (
            _disc_errors(mu_o, rough, 2.5, **wide),
            _disc_errors(mu_o, rough, 2.5, tail_reach=None, **wide),
        )
        assert abs(capped - widened) < 0.005, (rough, capped, widened)


def test_an_unknown_light_model_is_refused():
    n, v, _, row = pr.disc_light_case(0.7, 0.3)
    with pytest.raises(ValueError, match="model"):
        light_shading.shade(row, n, v, 0.3, *GOLD, model="sphere")


def test_the_shipped_table_was_fitted_with_the_bakes_light_schedule_and_light_model():
    """luts/lookup_mix.json's residual table is fitted to the levels and gates of one light
    schedule (tools/fit_lookup_mix.py records it); a bake with another schedule would read it
    with the wrong lights in its levels. So the recorded schedule is EnvConfig's, with rung 5's
    bake.DEFAULT_LIGHTS lights; and the lights' shading it was fitted with (a lookup column
    carries its share of the lights as shaded) is light_shading's: the disc model and its
    constants."""
    import json
    import os

    from addon.core import lookup_mix
    from addon.core.luts import default_lut_dir

    with open(os.path.join(default_lut_dir(), lookup_mix.FILE)) as f:
        meta = json.load(f)
    assert meta["light_model"] == {
        "model": "disc",
        "disc_radius": light_shading.DISC_RADIUS,
        "aspect_falloff": light_shading.ASPECT_FALLOFF,
    }
    fitted = meta["lights"]
    cfg = bake.EnvConfig()
    assert fitted == {
        "max": bake.DEFAULT_LIGHTS,
        "k": cfg.lights_k,
        "max_spread_deg": cfg.lights_max_spread_deg,
        "wide_deg": cfg.lights_wide_deg,
        "wide_ratio": cfg.lights_wide_ratio,
        "compact_ratio": cfg.lights_compact_ratio,
    }
