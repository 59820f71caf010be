"""The probe ground truth (addon/core/probe_reference.py): geometry, furnace, decomposition."""

import numpy as np
import pytest

from addon.core import ggx, model
from addon.core import probe_reference as pr
from addon.core.env import equirect
from addon.core.fresnel import fresnel_artistic


def test_probe_geometry():
    normals, rows, cols, interior = pr.probe_pixels(16)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=-1), 1.0, atol=1e-12)
    assert np.all(normals[:, 1] <= 0)  # the hemisphere facing the camera at -Y
    # Row 0 is the top (+Z), column 0 the left (-X).
    top = normals[rows == rows.min()]
    assert np.all(top[:, 2] > 0.8)
    assert normals[cols == cols.min(), 0].max() < -0.8
    assert 0 < interior.sum() < interior.size


@pytest.mark.parametrize("rough", [0.1, 0.6])
def test_constant_environment_gives_the_total_albedo(rough):
    """Under L = const the probe shows const x the directional albedo of the whole model."""
    env = np.full((64, 128, 3), 2.5, np.float32)
    r, g, rho = np.array([0.9, 0.5, 0.1]), np.array([0.8, 0.3, 0.0]), np.array([0.2, 0.5, 0.8])
    img, _ = pr.render_exact(env, 8, rough, r, g, rho, k=32)
    normals, rows, cols, _ = pr.probe_pixels(8)
    mu = np.clip(-normals[:, 1], 0, 1)
    total, _ = model.total_albedo(
        mu, rough, np.broadcast_to(r, (mu.size, 3)), np.broadcast_to(g, (mu.size, 3)), rho
    )
    np.testing.assert_allclose(img[rows, cols], 2.5 * total, rtol=5e-3)


def dense_single_scatter(env, normals, rough, r, g, height=256):
    """The single scatter under the bilinear environment by brute force: the BRDF x cosine x
    L summed over a direction grid `height` rows high (texel centres, exact solid angles)."""
    d = equirect.directions(height, 2 * height).reshape(-1, 3)
    omega = equirect.solid_angles(height, 2 * height).reshape(-1)
    radiance = equirect.sample_bilinear(env, d).astype(np.float64)
    t, b, _ = pr.local_frames(normals)
    out = np.zeros((len(normals), 3))
    for p in range(len(normals)):
        frame = np.stack([t[p], b[p], normals[p]])
        wi, wo = d @ frame.T, frame @ pr.VIEW
        f = ggx.brdf_single(
            wo[None], wi, rough * rough, fresnel=lambda c: fresnel_artistic(c[..., None], r, g)
        )
        out[p] = np.sum(f * (np.clip(wi[:, 2], 0.0, None) * omega)[:, None] * radiance, 0)
    return out


def without_hot_texels(fn, *args):
    """fn(*args) with no hot texel (HOT_FACTOR = inf): the plain sampling or downsampling."""
    old = pr.HOT_FACTOR
    try:
        pr.HOT_FACTOR = np.inf
        return fn(*args)
    finally:
        pr.HOT_FACTOR = old


def rel_l2(a, b):
    return np.linalg.norm(a - b) / np.linalg.norm(b)


def test_hot_texel_quadrature_is_an_exact_decomposition():
    """A bright blob: the single scatter with the hot-texel split matches a dense quadrature of
    the same bilinear environment to 0.1% (measured 0.10%), where sampling the blob with the
    rest is 7.5% off (so the split is what the figure measures). Until this test compared with
    a dense quadrature it compared the split with itself: hot_texels bound HOT_FACTOR at import,
    so setting it to inf changed nothing."""
    rng = np.random.default_rng(0)
    env = (0.5 + rng.random((32, 64, 3))).astype(np.float32)
    env[10:12, 20:23] = 400.0
    normals, *_ = pr.probe_pixels(8)
    r, g = np.full(3, 0.9), np.full(3, 0.9)
    want = dense_single_scatter(env, normals, 0.35, r, g)
    assert rel_l2(pr.single_scatter(env, normals, 0.35, r, g), want) < 2e-3
    plain = without_hot_texels(pr.single_scatter, env, normals, 0.35, r, g)
    assert rel_l2(plain, want) > 3e-2


def sun_on_the_horizon():
    """64 x 128 sky with a gradient and a one-texel sun of 2e4 just above the horizon."""
    env = np.ones((64, 128, 3))
    env[:, :, 1] += 0.3 * np.linspace(0.0, 1.0, 128)[None]
    env[31, 40] = 2e4
    return env


def test_zonal_sources_split_is_exact():
    """The zonal sums' texels carry the environment's energy exactly (clamp + excess), the
    excess is non-negative and only hot texels have one."""
    env = sun_on_the_horizon()
    full = np.sum(env * equirect.solid_angles(64, 128)[..., None], axis=(0, 1))
    for height in (8, 64):
        dirs, omega, radiance = pr.zonal_sources(env, height)
        # float rounding of area_downsample: 1.5e-9 relative (measured)
        np.testing.assert_allclose(np.sum(omega[:, None] * radiance, 0), full, rtol=1e-8)
        np.testing.assert_allclose(np.linalg.norm(dirs, axis=-1), 1.0, atol=1e-12)
        assert len(omega) == (height * 2 * height) + 1  # the sun's excess
        assert np.all(radiance >= 0.0)
    assert len(without_hot_texels(pr.zonal_sources, env, 8)[1]) == 8 * 16


def test_zonal_terms_resolve_a_sun_on_the_horizon():
    """Multiple scattering and diffuse summed at height 16 against the full-resolution sums:
    with the sun's excess at full resolution 0.2% / 0.4% (measured), with the sun
    downsampled with the sky 21% / 41% (it moves by half a coarse texel, which near a normal's
    horizon is a first-order change; sunrise.exr: 1.1% of the probe's diffuse at height 64)."""
    env = sun_on_the_horizon()
    normals, *_ = pr.probe_pixels(12)
    lobes = model.Lobes(0.5, np.full(3, 0.04), np.zeros(3), np.array([0.8, 0.3, 0.2]))
    ms_full, diffuse_full = pr.zonal_terms(env, normals, lobes, 64)
    ms, diffuse = pr.zonal_terms(env, normals, lobes, 16)
    assert rel_l2(diffuse, diffuse_full) < 5e-3 and rel_l2(ms, ms_full) < 1e-2
    ms, diffuse = without_hot_texels(pr.zonal_terms, env, normals, lobes, 16)
    assert rel_l2(diffuse, diffuse_full) > 0.1 and rel_l2(ms, ms_full) > 0.1


def test_metrics():
    b = np.random.default_rng(1).random((16, 16, 3)) + 0.1
    assert pr.metrics(b, b) == (0.0, 0.0)
    rel, mre = pr.metrics(1.1 * b, b)
    assert rel == pytest.approx(0.1) and mre == pytest.approx(0.1, rel=2e-2)
