"""Lobe levels (addon/core/env/lobe_levels.py): the environment prefiltered with the exact lobe
per (mu_o, orientation), baked by FFT along rows, read as a node group would."""

import numpy as np
import pytest

from addon.core import ggx, lookup_mix
from addon.core.env import equirect
from addon.core.env import lobe_levels as ll


def _env(seed=0, height=64):
    rng = np.random.default_rng(seed)
    return (rng.random((height, 2 * height, 3)) ** 4 * 5.0).astype(np.float32)


def _frames(height):
    d = equirect.directions(height, 2 * height).reshape(-1, 3)
    east, up = ll.east_up(d)
    return d, east, up


@pytest.mark.parametrize("rough", [0.15, 0.2, 0.5, 1.0])
def test_the_float32_kernel_is_the_float64_brdf_times_the_cosine(rough):
    # f_cos runs in float32 without the cancellation of 1 - (n.h)^2: it matches
    # ggx.brdf_single (float64) to 2e-5 relative, at the peak too (half the directions lie
    # within a few degrees of the mirror direction, where the textbook form loses 1e-3)
    rng = np.random.default_rng(5)
    n = rng.normal(size=(6, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    side = np.cross(n, rng.normal(size=(6, 3)))
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    mu = np.array([1.0, 0.9, 0.6, 0.35, 0.2, 0.15])
    v = mu[:, None] * n + np.sqrt(1 - mu * mu)[:, None] * side
    refl = 2.0 * mu[:, None] * n - v
    far = rng.normal(size=(400, 3))
    near = refl[rng.integers(0, 6, 400)] + 0.05 * rough**2 * rng.normal(size=(400, 3))
    dirs = np.concatenate([far, near])
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    alpha = rough**2
    for fresnel in (None, lookup_mix.grazing_excess):
        got = ll.f_cos(n, v, mu, dirs, alpha, fresnel)
        assert got.dtype == np.float32
        for e in range(6):
            t = ll._tangent(n[e : e + 1], v[e : e + 1], mu[e : e + 1])[0]
            frame = np.stack([t, np.cross(n[e], t), n[e]])
            wo = np.broadcast_to(frame @ v[e], dirs.shape)
            wi = dirs @ frame.T
            want = ggx.brdf_single(wo, wi, alpha, fresnel) * np.maximum(wi[:, 2], 0.0)
            np.testing.assert_allclose(got[e], want, rtol=2e-5, atol=1e-7 * want.max())


@pytest.mark.parametrize("fresnel", [None, lookup_mix.grazing_excess])
def test_row_fft_bake_equals_the_direct_sum_at_every_texel(fresnel):
    env = _env()
    levels = ll.bake(
        env, 0.4, height=8, orients=4, mu=ll.mu_nodes(3), source_height=32, fresnel=fresnel
    )
    d, east, up = _frames(8)
    for k, mu in enumerate(levels.mu):
        for j in range(4):
            psi = 2.0 * np.pi * j / 4
            u = np.cos(psi) * up + np.sin(psi) * east
            want = ll.direct(env, 0.4, d, u, np.full(len(d), mu), 32, fresnel)
            got = levels.values[k, j].reshape(-1, 3)
            np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-6 * want.mean())


def test_near_rows_fft_bake_equals_the_direct_sum_at_every_texel():
    # sums at 16 rows, and at 64 within 0.5 rad of each texel's latitude
    env = _env(6)
    near = (64, 0.5)
    plain, grazing = ll.bake_sets(
        env, 0.3, 8, 4, ll.mu_nodes(3), 16, (None, lookup_mix.grazing_excess), near
    )
    assert plain.near == near
    d, east, up = _frames(8)
    for levels, fresnel in ((plain, None), (grazing, lookup_mix.grazing_excess)):
        for k, mu in enumerate(levels.mu):
            for j in (0, 1, 3):
                psi = 2.0 * np.pi * j / 4
                u = np.cos(psi) * up + np.sin(psi) * east
                want = ll.direct(env, 0.3, d, u, np.full(len(d), mu), 16, fresnel, near)
                got = levels.values[k, j].reshape(-1, 3)
                np.testing.assert_allclose(got, want, rtol=2e-5, atol=1e-6 * want.mean())


def test_a_band_of_nothing_or_everything_is_one_height():
    env = _env(7)
    args = (0.3, 8, 4, ll.mu_nodes(3))
    none = ll.bake(env, *args, source_height=16, near=(32, 0.0)).values
    np.testing.assert_allclose(none, ll.bake(env, *args, source_height=16).values, rtol=1e-6)
    every = ll.bake(env, *args, source_height=16, near=(32, 4.0)).values
    np.testing.assert_allclose(every, ll.bake(env, *args, source_height=32).values, rtol=1e-5)


def test_a_constant_environment_gives_the_constant_everywhere():
    env = np.full((32, 64, 3), 2.5, np.float32)
    levels = ll.bake(env, 0.3, height=8, orients=4, mu=ll.mu_nodes(3), source_height=16)
    np.testing.assert_allclose(levels.values, 2.5, rtol=1e-5)
    rng = np.random.default_rng(1)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    v = rng.normal(size=(50, 3))
    v -= np.minimum(np.sum(v * n, 1), 0.0)[:, None] * 2.0 * n  # v.n >= 0
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(ll.sample(levels, n, v), 2.5, rtol=1e-5)


def test_at_normal_incidence_the_lobe_has_no_orientation():
    levels = ll.bake(_env(2), 0.5, height=8, orients=6, mu=ll.mu_nodes(3), source_height=32)
    assert levels.mu[-1] == pytest.approx(1.0)
    top = levels.values[-1]
    np.testing.assert_allclose(top, np.broadcast_to(top[:1], top.shape), rtol=1e-4)
    # at grazing it has one: the orientations differ
    assert np.abs(levels.values[0, 0] - levels.values[0, 3]).max() > 1e-2 * top.mean()


def test_orientation_recovers_the_angle_in_the_mirror_directions_frame():
    d, east, up = _frames(16)
    keep = np.abs(d[:, 2]) < 0.95
    d, east, up = d[keep], east[keep], up[keep]
    psi = np.linspace(0.1, 6.1, len(d))
    u = np.cos(psi)[:, None] * up + np.sin(psi)[:, None] * east
    mu = 0.4
    n = mu * d + np.sqrt(1 - mu * mu) * u
    got, got_u = ll.orientation(d, n)
    np.testing.assert_allclose(got, psi, atol=1e-9)
    np.testing.assert_allclose(got_u, u, atol=1e-9)


def test_sample_at_a_texel_centre_on_the_nodes_reads_that_texel():
    env = _env(3)
    levels = ll.bake(env, 0.4, height=8, orients=8, mu=ll.mu_nodes(4), source_height=32)
    d, east, up = _frames(8)
    idx = np.array([20, 45, 77, 100])
    k, j = 1, 5
    psi = 2.0 * np.pi * j / 8
    u = np.cos(psi) * up[idx] + np.sin(psi) * east[idx]
    mu = levels.mu[k]
    n = mu * d[idx] + np.sqrt(1 - mu * mu) * u
    v = 2.0 * mu * n - d[idx]
    got = ll.sample(levels, n, v)
    want = levels.values[k, j].reshape(-1, 3)[idx]
    np.testing.assert_allclose(got, want, rtol=1e-6)


def test_sample_between_nodes_converges_to_the_points_own_lobe():
    # a smooth environment: the read's interpolation error (texels, psi, mu_o) against the
    # direct sum at each point's own lobe falls as the levels refine (measured 8.0, 1.5, 0.64%)
    d = equirect.directions(64, 128)
    env = (1.0 + 0.5 * d[..., :1] + 0.3 * d[..., 2:] ** 2 + 0.2 * d[..., 1:2] * d[..., 2:]) * [
        1.0,
        0.8,
        0.6,
    ]
    env = env.astype(np.float32)
    rng = np.random.default_rng(4)
    n = rng.normal(size=(40, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    t = np.cross(n, rng.normal(size=(40, 3)))
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    mu = rng.uniform(0.2, 1.0, 40)
    v = mu[:, None] * n + np.sqrt(1 - mu * mu)[:, None] * t
    refl = 2.0 * mu[:, None] * n - v
    _, u = ll.orientation(refl, n)
    want = ll.direct(env, 0.5, refl, u, mu, 64)
    errors = []
    for height, orients, count in ((8, 4, 3), (16, 8, 6), (32, 16, 8)):
        levels = ll.bake(env, 0.5, height, orients, ll.mu_nodes(count), source_height=64)
        errors.append(np.abs(ll.sample(levels, n, v) / want - 1.0).max())
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 0.008


def test_bad_input_is_refused():
    env = _env()
    with pytest.raises(ValueError, match="mu nodes"):
        ll.mu_nodes(1)
    with pytest.raises(ValueError, match="near height"):
        ll.bake(env, 0.4, height=8, source_height=32, near=(48, 0.3))
    with pytest.raises(ValueError, match="near band"):
        ll.bake(env, 0.4, height=8, source_height=16, near=(32, -1.0))
    with pytest.raises(ValueError, match="source_height"):
        ll.bake(env, 0.4, height=8, source_height=48)
    with pytest.raises(ValueError, match="width"):
        ll.bake(env, 0.4, height=64, source_height=32)
    bad = env.copy()
    bad[3, 4, 1] = np.nan
    with pytest.raises(ValueError, match="finite"):
        ll.bake(bad, 0.4, height=8, source_height=32)
    bad[3, 4, 1] = -1.0
    with pytest.raises(ValueError, match="negative"):
        ll.bake(bad, 0.4, height=8, source_height=32)


#: The small bake the tests of rung 6's rows run (EnvConfig fields).
SMALL_BAKE = dict(
    specular_levels=5,
    specular_heights=(32, 16, 8, 8),
    multiple_height=8,
    diffuse_height=8,
    lights_max=2,
    lobe_orients=4,
    lobe_mu=3,
)


def _sky(height, width):
    """A smooth sky, (height, width, 3) float64 radiance, brighter towards +X and +Z."""
    d = equirect.directions(height, width)
    return (1.0 + 0.5 * d[..., :1] + 0.3 * d[..., 2:]) * np.ones(3)


def test_a_bake_with_lobe_rows_stores_and_loads_them(tmp_path):
    """EnvConfig.lobe_rough bakes rung 6's rows (the lights the schedule keeps at that roughness
    in the levels); EnvBake.write / load keep them exactly; roughness below LOBE_MIN_ROUGH and a
    bake without light extraction are refused."""
    from addon.core.env import bake as env_bake

    env = _sky(64, 128)
    env[20:22, 40:42] = 400.0  # a small bright light
    env = env.astype(np.float32)
    with pytest.raises(ValueError, match="rung 5"):
        env_bake.bake_terms(env, env_bake.EnvConfig(lobe_rough=(0.1,), **SMALL_BAKE))
    with pytest.raises(ValueError, match="light extraction"):
        env_bake.bake_terms(
            env, env_bake.EnvConfig(**dict(SMALL_BAKE, lights_max=0, lobe_rough=(0.5,)))
        )
    cfg = env_bake.EnvConfig(lobe_rough=(0.5,), **SMALL_BAKE)
    baked = env_bake.bake_terms(env, cfg)
    (row,) = baked.lobe
    assert row.rough == 0.5 and row.plain.values.shape == (3, 4, 64, 128, 3)
    assert len(row.gates) == np.count_nonzero(np.any(baked.lights[:, 4:7] > 0, axis=1))
    baked.write(tmp_path)
    again = env_bake.EnvBake.load(tmp_path)
    np.testing.assert_array_equal(again.lobe[0].plain.values, row.plain.values)
    np.testing.assert_array_equal(again.lobe[0].grazing.values, row.grazing.values)
    np.testing.assert_array_equal(again.lobe[0].gates, row.gates)
    assert row.plain.near is None  # rows of 64 sum at 64 (env/bake.lobe_near)


def test_lobe_gates_keep_wide_lights_in_the_levels():
    """lobe_gates: rung 5's schedule (c - m_j + 1 clamped), and with the lights' spreads, gate 0
    for a light at least LOBE_SPREAD_DEG wide."""
    from addon.core.env import bake as env_bake

    level_rough = [0.0, 0.25, 0.5, 0.75, 1.0]
    from_level = [1.0, 2.0, 3.0]
    np.testing.assert_allclose(env_bake.lobe_gates(0.5, level_rough, from_level), [1, 1, 0])
    np.testing.assert_allclose(env_bake.lobe_gates(0.375, level_rough, from_level), [1, 0.5, 0])
    wide = np.radians(env_bake.LOBE_SPREAD_DEG)
    spreads = [1.01 * wide, 0.99 * wide, 3 * wide]
    gates = env_bake.lobe_gates(0.5, level_rough, from_level, spreads)
    np.testing.assert_allclose(gates, [0, 1, 0])


def test_a_wide_light_rung_5_shades_stays_in_rung_6s_levels(monkeypatch):
    """A light about 8 degrees wide (split into sub-lights as wide) that rung 5's schedule takes
    out of the levels at rough 0.5 (from level 2): rung 6's row keeps it in its levels (gates
    0), and the row's levels hold its energy; with the spread rule off they do not."""
    from addon.core import light_shading
    from addon.core.env import bake as env_bake

    env = _sky(64, 128)
    env[20:22, 40:42] = 400.0  # a small bright light: shaded
    env[26:38, 74:94] = 60.0  # a wide one
    env = env.astype(np.float32)
    cfg = env_bake.EnvConfig(lobe_rough=(0.5,), **SMALL_BAKE)
    baked = env_bake.bake_terms(env, cfg)
    arr = light_shading.as_array(baked.lights)[: len(baked.lobe[0].gates)]
    wide = arr[:, 3] >= np.radians(env_bake.LOBE_SPREAD_DEG)
    assert wide.any() and not wide.all()
    rung5 = env_bake.lobe_gates(0.5, baked.specular_rough, arr[:, light_shading.FROM_LEVEL])
    assert np.all(rung5[wide] == 1.0)  # rung 5's schedule shades them at this roughness
    np.testing.assert_array_equal(baked.lobe[0].gates[wide], 0.0)
    np.testing.assert_array_equal(baked.lobe[0].gates[~wide], 1.0)
    monkeypatch.setattr(env_bake, "LOBE_SPREAD_DEG", np.inf)
    without = env_bake.bake_terms(env, cfg).lobe[0]
    np.testing.assert_array_equal(without.gates, 1.0)
    kept = float(np.mean(baked.lobe[0].plain.values[..., 0]))
    assert kept > 1.05 * float(np.mean(without.plain.values[..., 0]))


def test_rows_of_128_sum_near_texels_finer_and_keep_it_through_write_and_load(tmp_path):
    from addon.core.env import bake as env_bake

    assert env_bake.lobe_near(64, 1024) is None
    assert env_bake.lobe_near(128, 128) is None
    assert env_bake.lobe_near(128, 256) == (256, pytest.approx(np.radians(10.0)))
    assert env_bake.lobe_near(128, 1024)[0] == env_bake.LOBE_NEAR_HEIGHT == 512
    env = _sky(256, 512)
    env[80:82, 160:163] = 900.0  # a small bright light
    cfg = env_bake.EnvConfig(
        lobe_rough=(0.2,),
        specular_levels=5,
        specular_heights=(64, 32, 16, 8),
        multiple_height=8,
        diffuse_height=8,
        lights_max=2,
        lobe_orients=2,
        lobe_mu=2,
    )
    baked = env_bake.bake_terms(env.astype(np.float32), cfg)
    (row,) = baked.lobe
    assert row.plain.height == 128 and row.plain.near == (256, pytest.approx(np.radians(10.0)))
    baked.write(tmp_path)
    again = env_bake.EnvBake.load(tmp_path).lobe[0]
    assert again.plain.near == row.plain.near and again.grazing.near == row.grazing.near
    np.testing.assert_array_equal(again.plain.values, row.plain.values)
