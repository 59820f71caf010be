"""The default specular levels: their spacing, their resolution and the sharp levels' tail cut.

Measured with the exact prefiltered radiance (probe_reference.prefiltered_at) at the probe's
reflection directions on city.exr (a bright sun: the hardest bundled case for level blending).
"""

import warnings

import numpy as np
import pytest

from addon.core import probe_reference as pr
from addon.core.env import bake, hdri, kernels, prefilter
from addon.core.env.equirect import sample_bilinear
from tests.test_env_hdri import bundled
from tools.level_tails import texel_errors


def _rel(a, b):
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


@pytest.fixture(scope="module")
def city():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env, _ = hdri.prepare(bundled("city.exr"))
    normals, _, _, _ = pr.probe_pixels(24)
    _, _, mu = pr.local_frames(normals)
    return env, 2.0 * mu[:, None] * normals - pr.VIEW[None]


def _blend_error(env, refl, nodes, x):
    i = int(np.searchsorted(nodes, x)) - 1
    a, b = nodes[i], nodes[i + 1]
    w = (x - a) / (b - a)
    blend = (1 - w) * pr.prefiltered_at(env, refl, a) + w * pr.prefiltered_at(env, refl, b)
    return _rel(blend, pr.prefiltered_at(env, refl, x))


@pytest.mark.slow
@pytest.mark.parametrize("x", [0.05, 0.2])
def test_default_spacing_follows_the_lobe_where_uniform_levels_do_not(city, x):
    """Blending the two nearest levels linearly in rough: the talk's 9 uniform levels miss the
    exact prefiltered radiance by > 20% at these roughnesses (measured 43% / 24%), the default
    levels by < 7%."""
    env, refl = city
    assert _blend_error(env, refl, prefilter.level_roughness(9), x) > 0.20
    assert _blend_error(env, refl, prefilter.DEFAULT_ROUGH, x) < 0.07


def test_tail_cut_keeps_the_stated_weight():
    for rough in (0.05, 0.1, 0.15, 0.3):
        alpha = rough**2
        x_max = kernels.ggx_support(alpha)
        x = np.linspace(0.0, 0.5, 2_000_001, dtype=np.float32)
        w = kernels.ggx(alpha)(x).astype(np.float64)
        assert w[x > x_max].sum() / w.sum() <= kernels.GGX_TAIL * 1.01
        cut = kernels.ggx(alpha, x_max)(x)
        assert np.all(cut[x > x_max] == 0.0) and np.all(cut[x <= x_max] == w[x <= x_max])
    assert kernels.ggx_support(1.0) == 0.5 and kernels.ggx_support(0.5) > 0.45  # wide: ~no cut


@pytest.mark.slow
def test_baked_levels_match_the_exact_prefiltered_radiance(city):
    """Every default level, bilinearly sampled at the probe's R, within 2% of the exact
    prefiltered radiance (level 0, the source itself, is the mirror: not compared)."""
    env, refl = city
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = bake.bake_environment(env)
        exact_tail = bake.bake_environment(
            env, bake.EnvConfig(specular_tail=0.0, specular_keep=(1, 2))
        )
    for lev, rough in enumerate(b.specular_rough[1:], start=1):
        got = sample_bilinear(b.specular[lev], refl)[..., :3]
        assert _rel(got, pr.prefiltered_at(env, refl, rough)) < 0.02, rough
    # the tail cut of the two sharpest levels moves them by < 0.1% (relative L2)
    for i in (0, 1):
        assert _rel(b.specular[1 + i], exact_tail.specular[i]) < 1e-3


@pytest.mark.slow
def test_far_tails_put_back_what_the_sharp_levels_cut():
    """Studio's softboxes are ~1600x its dark room: the 0.1% of the kernel that a sharp level's
    cut leaves out (kernels.GGX_TAIL) is then most of what the room's texels see. Renormalised
    over the core, the cut levels are off by several % per texel on average; with the tail put
    back from the coarse grid (prefilter.FAR_HEIGHT) by < 0.3%, against the uncut kernel."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env, _ = hdri.prepare(bundled("studio.exr"))
    keep = (1, 2, 3, 4)  # rough 0.05, 0.1, 0.15, 0.2: the cut levels that cost most
    exact = bake.bake_terms(env, bake.EnvConfig(specular_tail=0.0, specular_keep=keep))
    far = bake.bake_terms(env, bake.EnvConfig(specular_keep=keep))
    cut = bake.bake_terms(env, bake.EnvConfig(specular_far_height=0, specular_keep=keep))
    for i, rough in enumerate(exact.specular_rough):
        assert texel_errors(cut.specular[i], exact.specular[i])[0] > 0.015, rough
        assert texel_errors(far.specular[i], exact.specular[i])[0] < 0.003, rough


def test_far_tail_is_the_cut_kernels_complement():
    x = np.linspace(0.0, 0.5, 200_001, dtype=np.float32)
    for rough in (0.05, 0.2):
        alpha = rough**2
        x_max = kernels.ggx_support(alpha)
        whole = kernels.ggx(alpha)(x)
        parts = kernels.ggx(alpha, x_max)(x) + kernels.ggx_far(alpha, x_max)(x)
        assert np.array_equal(parts, whole)
        assert np.all(kernels.ggx_far(alpha, x_max)(x)[x <= x_max] == 0.0)


def test_far_height_must_be_a_height_of_the_pyramid():
    img = np.full((64, 128, 3), 0.5, np.float32)
    with pytest.raises(ValueError, match="far_height"):
        bake.bake_terms(img, bake.EnvConfig(specular_far_height=3))
    for height in (0, 16):  # off, and a grid coarser than the default: a constant stays constant
        b = bake.bake_terms(img, bake.EnvConfig(specular_far_height=height))
        assert np.allclose(b.specular[1], 0.5, rtol=1e-5)


def test_the_levels_above_rough_1_fit_the_rough_1_lobe():
    """At rough 1 (alpha = 1, D = 1 / pi) the single-scatter lobe D G2 / (4 mu_o) is zonal about
    n, and wider than the cosine that the rough-1 level's kernel D (n.l)+ is: from 2 mu / (1 + mu)
    at mu_o = 1 to nearly uniform at grazing. Non-negative mixtures of the level kernels about n
    (what lookups along n read) match it within 2.5% (relative L2 over the sphere) with the
    levels above rough 1 (prefilter.DEFAULT_ROUGH), and miss it by more than 12% without them."""
    from addon.core import ggx
    from addon.core.bases.lsq import nnls_gram

    x = np.linspace(0.0, 0.5, 4001)  # x = sin^2(theta / 2): dOmega = 4 pi dx
    t = 1.0 - 2.0 * x

    def unit(k):
        return k / (np.sum(k) * (x[1] - x[0]))  # unit integral over the uniform x grid

    def kernels_up_to(top):
        nodes = [r for r in prefilter.DEFAULT_ROUGH if 0.5 <= r <= top]
        return np.stack([unit(kernels.ggx(r * r)(x).astype(np.float64)) for r in nodes])

    assert max(prefilter.DEFAULT_ROUGH) > 1.0
    for mu_o in (0.3, 0.5, 0.8, 1.0):
        lobe = unit(np.where(t > 0, ggx.smith_g2(mu_o, np.maximum(t, 1e-12), 1.0), 0.0))
        misfit = []
        for top in (1.0, max(prefilter.DEFAULT_ROUGH)):
            b = kernels_up_to(top)
            w = nnls_gram(b @ b.T, b @ lobe)
            misfit.append(np.linalg.norm(w @ b - lobe) / np.linalg.norm(lobe))
        assert misfit[0] > 0.12 and misfit[1] < 0.025, (mu_o, misfit)
