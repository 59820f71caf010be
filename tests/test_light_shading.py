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
    lights_split_deg=0.0,  # whole lights: sub-lights are scheduled as these (test_lights.py)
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
    keys, w = lookup_mix.per_node_keys(table["keys"]), np.asarray(table["weights"])
    row_rough = np.asarray(table["rough"])
    checked = 0
    for mu in np.linspace(0.0, 1.0, 33):  # the keys (t, s) interpolate between mu nodes
        hm = lookup_mix.hat(np.full(rough.shape, mu), lookup_mix.MU_NODES)
        for dr, share in ((0, 1.0 - f), (1, f)):
            row = i0 + dr
            for k in range(keys.shape[1]):
                read = (np.einsum("pm,pm->p", hm, w[row, :, k]) > 0) & (share > 0)
                read &= lookup_mix.is_free(row_rough[row], free_rough)
                s = np.einsum("pm,pm->p", hm, keys[row, k, :, 1])
                x = np.clip(s * rough, 0.0, 1.0)[read]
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


@pytest.mark.parametrize("mu_o", [0.25, 0.35, 0.7])
def test_the_lights_only_approximation_is_the_mean_of_ggx_over_the_light(mu_o):
    """shade() keeps G2, F and 1 / (4 n.v) at the light's centre and models only D: with D the
    mean of GGX over the disc's own half vectors (sampled on the reference's 48 x 48 polar grid,
    so that only what shade() keeps at the centre differs) instead, a
    1-degree disc reads within 0.1% relL2 of its exact single scatter even at grazing mu_o, so
    a light model's error is its mean of GGX over the light (the disc model's circle erred 29.7%
    at mu_o 0.25, rough 0.1)."""
    from addon.core import ggx

    for rough in (0.05, 0.1, 0.2):
        n, v, ref, row = pr.disc_light_case(mu_o, rough)
        l0, rho, alpha = row[0, :3], np.radians(1.0), rough * rough
        t = np.cross(l0, [0.0, 0.0, 1.0])
        t /= np.linalg.norm(t)
        u = np.cross(l0, t)
        r = (np.sqrt((np.arange(48) + 0.5) / 48) * rho)[None, :]
        ph = ((np.arange(48) + 0.5) / 48 * 2.0 * np.pi)[:, None]
        ring = np.cos(ph)[..., None] * t + np.sin(ph)[..., None] * u
        dirs = (np.cos(r)[..., None] * l0 + np.sin(r)[..., None] * ring).reshape(-1, 3)
        h = v[:1] + dirs
        h /= np.linalg.norm(h, axis=1, keepdims=True)
        mean_d = ggx.ndf(n @ h.T, alpha).mean(1)
        nv, nl = np.maximum(n @ v[0], ggx.MU_MIN), n @ l0
        g2 = ggx.smith_g2(nv, np.maximum(nl, ggx.MU_MIN), alpha)
        got = np.where(nl > 0, mean_d * g2 / (4.0 * nv), 0.0) * row[0, 4]
        assert np.linalg.norm(got - ref) / np.linalg.norm(ref) < 1e-3, (rough, mu_o)


def test_the_chord_integral_is_the_integral_along_the_chord():
    """light_shading.chord_integral against a fine midpoint rule of dt / (A + t^2)^2, with the
    lobe inside the chord (h^2 > A + x^2: the atan2 branch past pi / 2), beside it, far out in
    the tail (x = 50 sqrt A, where the antiderivative's difference would cancel) and for a
    vanishing chord (its limit 2 h / (A + x^2)^2)."""
    for x, h, big_a in [
        (0.0, 1.0, 0.01),
        (0.3, 1.0, 0.01),
        (2.0, 0.5, 0.04),
        (5.0, 0.01, 0.01),
        (0.05, 0.2, 1e-4),
        (1.0, 1e-3, 0.25),
    ]:
        t = np.linspace(x - h, x + h, 400001)
        f = 1.0 / np.square(big_a + t * t)
        want = np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t))
        got = light_shading.chord_integral(np.float64(x), np.float64(h), np.float64(big_a))
        assert abs(got / want - 1.0) < 1e-6, (x, h, big_a, got, want)
    tiny = light_shading.chord_integral(np.float64(0.4), np.float64(1e-9), np.float64(0.09))
    np.testing.assert_allclose(tiny, 2e-9 / 0.25**2, rtol=1e-6)


def _ellipse_reference(mx, my, bx, by, a, k=200000):
    """The isotropic slope-space GGX measure of the ellipse: each chord in closed form (tested
    above), a midpoint rule of k chords in y (no lobe is narrower than 10 of them here)."""
    u = -1.0 + (np.arange(k) + 0.5) * 2.0 / k
    y = my + by * u
    half = bx * np.sqrt(1.0 - u * u)
    chords = light_shading.chord_integral(np.float64(mx), half, a * a + y * y)
    return np.sum(chords) * (2.0 * by / k) * a * a / np.pi


def test_the_ellipse_sum_is_the_ggx_measure_of_an_ellipse():
    """light_shading.ellipse_sum (4 Gauss-Legendre nodes in s, y = alpha tan s) against a fine
    rule in y: within 2% for ellipses of aspect 1-4.5 about, beside and far from the lobe, a
    lobe 20 times narrower than the ellipse included; more nodes converge to it."""
    for mx, my, bx, by, a in [
        (0.0, 0.0, 0.01, 0.03, 0.01),
        (0.01, 0.02, 0.009, 0.025, 0.01),
        (0.0, 0.0, 0.1, 0.45, 0.005),
        (0.05, 0.0, 0.01, 0.01, 0.02),
        (0.3, 0.2, 0.01, 0.04, 0.04),
        (0.02, 0.05, 0.01, 0.02, 0.0025),
    ]:
        want = _ellipse_reference(mx, my, bx, by, a)
        args = tuple(np.float64(q) for q in (mx, my, bx, by, a))
        got = light_shading.ellipse_sum(*args)
        assert abs(got / want - 1.0) < 0.02, (mx, my, bx, by, a, got, want)
        fine = light_shading.ellipse_sum(*args, nodes=24)
        assert abs(fine / want - 1.0) < 2e-3, (mx, my, bx, by, a, fine, want)


def test_the_ellipse_quadrature_keeps_float32_precision():
    """The node group computes in float32. Its quadratures' ratio, ellipse over disc, stays
    within 0.5% of float64 over slopes m_x, m_y in 0..10, alpha 1e-3..1, b_x 1e-6..0.1 (a point
    light to 11 degrees) and v.h 0.22..1 (measured 0.24%, where the disc's edge crosses a lobe
    100 times narrower than the light). Two forms failed it: nodes at absolute s, whose float32
    rounding put a point-like light's nodes off its chords (79% at m_y 4.6, alpha 1), and the
    chord as the antiderivative's difference, whose two terms cancel far from the lobe
    (x >> sqrt A: 1170% at m_x 10, alpha 1e-3)."""
    grid = np.meshgrid(
        np.r_[0.0, np.logspace(-3, 1, 13)],
        np.r_[0.0, np.logspace(-3, 1, 13)],
        [1e-3, 0.01, 0.1, 1.0],
        [1e-6, 1e-3, 1e-2, 0.1],
        [0.2236, 0.5, 1.0],
        indexing="ij",
    )
    mx, my, a, bx, vh = (q.ravel() for q in grid)

    def ratio(t):
        args = [t(q) for q in (mx, my, bx, bx / vh, a)]
        on_ellipse = light_shading.ellipse_sum(*args)
        on_disc = light_shading.ellipse_sum(args[0], args[1], args[2], args[2], args[4])
        return on_ellipse * t(vh) / on_disc

    with np.errstate(all="ignore"):
        r32, r64 = ratio(np.float32).astype(np.float64), ratio(np.float64)
    assert np.all(np.isfinite(r32))
    assert np.max(np.abs(r32 / r64 - 1.0)) < 5e-3


def test_the_ellipse_model_is_the_closed_form_on_a_round_disc_and_for_a_point():
    """At v.h = 1 the half vectors' ellipse is the disc, and the ellipse model's quadratures'
    ratio is 1: it is the closed form disc_mean (the disc model there); spread 0 is the point
    light's GGX in all three models."""
    n, v, _, row = pr.disc_light_case(0.7, 0.1)
    d = row[0, :3]
    nh = np.full(len(n), 0.999)
    for vh in (1.0,):
        vhv = np.full(len(n), vh)
        e = light_shading.ellipse_ndf(n, v, d, nh, vhv, 0.01, row[0, 3])
        nh2, hx2, hy2 = light_shading._slopes(n, v, d, nh)
        bx2 = np.square(0.5 * light_shading.DISC_RADIUS * row[0, 3])
        want = light_shading.disc_mean((hx2 + hy2) / nh2, bx2, 1e-4) / np.square(nh2)
        np.testing.assert_allclose(e, want, rtol=1e-9)
    point = row.copy()
    point[0, 3] = 0.0
    ellipse = light_shading.shade(point, n, v, 0.3, *GOLD)
    disc = light_shading.shade(point, n, v, 0.3, *GOLD, model="disc")
    widened = light_shading.shade(point, n, v, 0.3, *GOLD, model="widened", tail_reach=None)
    np.testing.assert_allclose(ellipse, disc, rtol=1e-6)
    np.testing.assert_allclose(disc, widened, rtol=1e-9)


@pytest.mark.parametrize("mu_o", [0.25, 0.35, 0.5, 0.7, 0.95])
def test_a_disc_light_is_the_lobe_averaged_over_its_half_vectors_ellipse(mu_o):
    """The shipped model averages GGX over the ellipse of the light's half vectors (aspect
    1 / v.h: 4 at mu_o 0.25). Against the exact single scatter of a 1-degree uniform disc
    (tools/light_sweep.py --disc-only), relL2 over the highlight at rough 0.1: 0.8 / 0.6 / 0.4 /
    0.2 / 0.1% at mu_o 0.25 / 0.35 / 0.5 / 0.7 / 0.95, where the disc model, which takes the
    ellipse as a circle, errs 29.7 / 19.6 / 8.8 / 2.5 / 0.2% and the widened GGX shipped before
    it more; over +-10 lobe widths (the tail) MRE 1.7 / 1.0 / 0.5 / 0.2 / 0.03% against 12.8 /
    5.7 / 1.9 / 0.9 / 0.2%. At rough 0.05 (alpha 1 / 7 of the disc) 2.8% at mu_o 0.25."""
    for rough in (0.05, 0.1, 0.2):
        ellipse = _disc_errors(mu_o, rough, 2.5)[0], _disc_errors(mu_o, rough, 10.0)[1]
        disc = (
            _disc_errors(mu_o, rough, 2.5, model="disc")[0],
            _disc_errors(mu_o, rough, 10.0, model="disc")[1],
        )
        assert ellipse[0] < 0.03 and ellipse[1] < 0.065, (rough, ellipse)
        if disc[0] > 0.01:  # where the disc model is not already within 1%
            assert ellipse[0] < 0.4 * disc[0] and ellipse[1] < 0.6 * disc[1], (rough, ellipse, disc)
    widened = _disc_errors(mu_o, 0.1, 2.5, model="widened")[0]
    assert _disc_errors(mu_o, 0.1, 2.5)[0] < min(0.01, 0.35 * widened)


@pytest.mark.parametrize("mu_o", [0.35, 0.7])
def test_the_widened_model_is_widened_across_the_plane_of_incidence(mu_o):
    """model="widened" (shipped before the disc and ellipse models; studies). Near the
    highlight, h moves |dl| / 2 in the plane of incidence and |dl| / (2 v.h) across it, so its
    widening is anisotropic: against the exact single scatter of a 1-degree uniform disc at
    rough 0.2 it errs less than the isotropic widening (alpha'^2 = alpha^2 + 0.5 sigma^2), by
    half or more at grazing mu_o 0.35 (measured 3.6% against 8.9% relL2; 1.3% against 1.5% at
    0.7), and far less than a point light."""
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
    carries its share of the lights as shaded) is light_shading's: the ellipse model and its
    constants."""
    import json
    import os

    from addon.core import lookup_mix
    from addon.core.luts import default_lut_dir

    with open(os.path.join(default_lut_dir(), lookup_mix.FILE)) as f:
        meta = json.load(f)
    assert meta["light_model"] == light_shading.shipped_model()
    assert light_shading.shipped_model()["model"] == "ellipse"
    fitted = dict(meta["lights"])
    cfg = bake.EnvConfig()
    # Core and halo (env/halos.py) are part of the lights the table was fitted with.
    assert fitted.pop("halo_kurtosis") == cfg.lights_halo_kurtosis
    assert fitted.pop("halo_min_deg") == cfg.lights_halo_min_deg
    assert fitted == {
        "max": bake.DEFAULT_LIGHTS,
        "k": cfg.lights_k,
        "max_spread_deg": cfg.lights_max_spread_deg,
        "wide_deg": cfg.lights_wide_deg,
        "wide_ratio": cfg.lights_wide_ratio,
        "compact_ratio": cfg.lights_compact_ratio,
        "split_deg": cfg.lights_split_deg,
        "split_slots": cfg.lights_split_slots,
        "free_rough": cfg.lights_free_rough,
        "schedule_size": bake.SCHEDULE_SIZE,
    }


@pytest.mark.parametrize("angle_deg", [0.0, 45.0, 90.0])
@pytest.mark.parametrize("mu_o", [0.25, 0.5, 0.95])
def test_an_elongated_light_is_the_lobe_averaged_over_its_ellipse(mu_o, angle_deg):
    """A strip of 4 x 0.6 degrees (studio.exr's light 3 reads 3.98 x 0.41 degrees RMS) at any
    angle to the plane of incidence: with its axis and aspect the ellipse model is within 4.5%
    relL2 of the exact single scatter at rough 0.2 and 0.3 (0.1-4.0%), where the round light of
    the same spread errs 2.6-51% (light_shading.light_ellipse; `tools/light_shapes.py --strip`
    prints every figure; docs/beyond_split_sum.md "Elongated lights")."""
    from tools.light_shapes import strip_errors

    for rough in (0.2, 0.3):
        shaped, round_ = strip_errors(mu_o, rough, angle_deg)
        assert shaped < 0.045 and shaped < 0.25 * round_, (rough, shaped, round_)


def test_a_round_light_is_the_same_whatever_its_axis():
    n, v, _, row = pr.disc_light_case(0.4, 0.2, rho_deg=3.0)
    base = light_shading.shade(row, n, v, 0.2, *GOLD)
    rng = np.random.default_rng(3)
    for _ in range(3):
        turned = row.copy()
        axis = np.cross(row[0, :3], rng.normal(size=3))
        turned[0, light_shading.AXIS : light_shading.AXIS + 3] = axis / np.linalg.norm(axis)
        np.testing.assert_allclose(light_shading.shade(turned, n, v, 0.2, *GOLD), base, rtol=1e-9)
    no_axis = row.copy()  # no axis (zeros): round whatever the aspect
    no_axis[0, light_shading.ASPECT] = 0.2
    no_axis[0, light_shading.AXIS : light_shading.AXIS + 3] = 0.0
    np.testing.assert_allclose(light_shading.shade(no_axis, n, v, 0.2, *GOLD), base, rtol=1e-9)
    old = row[:, : light_shading.FROM_LEVEL + 1]  # a 9-column array: before the lights' shape
    assert light_shading.as_array(old)[0, light_shading.ASPECT] == 1.0
    np.testing.assert_allclose(light_shading.shade(old, n, v, 0.2, *GOLD), base, rtol=1e-9)


def test_extraction_reads_the_axis_and_aspect_of_an_elongated_region():
    """A uniform ellipse of 9 x 3 degrees on the sphere: the light's aspect is 1/3 and its axis
    the ellipse's major axis (lights.light_shape)."""
    h = 512
    d = equirect.directions(h, 2 * h)
    centre = np.array([0.3, -0.5, 0.81])
    centre /= np.linalg.norm(centre)
    major = np.cross(centre, [0.2, 0.9, 0.1])
    major /= np.linalg.norm(major)
    minor = np.cross(centre, major)
    a, b = np.radians(9.0), np.radians(3.0)
    inside = (d @ centre > 0) & (np.square(d @ major / a) + np.square(d @ minor / b) <= 1.0)
    env = np.repeat(np.where(inside[..., None], 100.0, 0.01), 3, axis=-1).astype(np.float32)
    (light,) = lights.extract_lights(env, k=10.0, max_lights=4).lights
    assert light.aspect == pytest.approx(1.0 / 3.0, rel=0.03)
    assert abs(light.axis @ major) > 0.999 and abs(light.axis @ light.direction) < 1e-9
    row = light_shading.lights_array([light], 1)[0]
    assert row[light_shading.ASPECT] == light.aspect
    np.testing.assert_array_equal(row[light_shading.AXIS : light_shading.AXIS + 3], light.axis)
    # its area spread is the spread of the disc of its area, sqrt(a b / 2), not its RMS angle
    assert light.area_spread == pytest.approx(np.sqrt(a * b / 2.0), rel=0.03)
    assert light.spread == pytest.approx(np.hypot(a, b) / 2.0, rel=0.03)


def test_an_elongated_light_is_scheduled_by_its_area():
    """The bake's schedule compares the lobe with a wider light's area spread (schedule_size):
    a strip of 4 x 0.4 degrees RMS leaves the shipped levels where the round light of its area
    (1.79 degrees) does, from rough 0.15, not from 0.2 as the round light of its 4.02-degree
    spread; a round light's area spread is its spread. A compact light (spread at most 1 degree)
    keeps its spread: a 0.3 x 0.03 degree line is scheduled as the round light of 0.3 degree."""
    cfg = bake.EnvConfig(lights_max=bake.DEFAULT_LIGHTS)
    rough = [0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5]
    along, across = np.radians(4.0), np.radians(0.4)
    strip = lights.Light(
        direction=np.array([0.0, 0.0, 1.0]),
        solid_angle=1e-3,
        power=np.ones(3),
        n_texels=100,
        peak_luminance=1.0,
        spread=float(np.hypot(along, across)),
        axis=np.array([1.0, 0.0, 0.0]),
        aspect=0.1,
    )
    disc = dataclasses.replace(strip, spread=float(np.sqrt(2.0 * along * across)), aspect=1.0)
    line = dataclasses.replace(strip, spread=float(np.radians(0.3)), aspect=0.1)
    dot = dataclasses.replace(line, aspect=1.0)
    assert strip.area_spread == pytest.approx(disc.spread, rel=1e-12)
    assert disc.area_spread == disc.spread
    assert bake.schedule_size(strip, cfg) == strip.area_spread
    assert bake.schedule_size(line, cfg) == line.spread > line.area_spread

    def first(*ls):
        spreads = [li.spread for li in ls]
        sizes = [bake.schedule_size(li, cfg) for li in ls]
        return bake.light_from_levels(spreads, rough, cfg, sizes=sizes)

    assert first(strip, disc) == [3, 3]
    assert bake.light_from_levels([strip.spread], rough, cfg) == [4]
    assert first(line) == first(dot) == [2]
