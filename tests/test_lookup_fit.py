"""The offline fit of the lookup mixtures (lookup_mix.fit_row): a planted mixture of candidate
lookups into synthetic "levels" is found again, keys and weights."""

from types import SimpleNamespace

import numpy as np

from addon.core import lookup_mix
from addon.core import probe_reference as pr

PLANTED = ((0.0, 2.0), (0.75, 0.5), (1.25, 1.0))
WEIGHTS = (0.2, 0.5, 0.3)
ROUGH = 0.3


def _levels(lobe):
    """A smooth synthetic level_mix(x, d): radiance of direction d (P, 3) at roughness x (P,),
    distinct per lookup width, so the candidates' columns differ."""

    def level_mix(x, d):
        sharp = 1.0 / (0.05 + np.asarray(x)[:, None])
        lit = np.exp(sharp * (d @ lobe[:, None] - 1.0))
        return np.hstack([lit, 0.5 * lit + 0.1 * d[:, 2:3] + 0.2, lit * lit])

    return level_mix


def _case(lobe):
    normals, _, _, interior = pr.probe_pixels(16)
    _, _, mu = pr.local_frames(normals)
    refl = 2.0 * mu[:, None] * normals - pr.VIEW[None, :]
    e = 0.5 + 0.5 * mu
    level_mix = _levels(lobe / np.linalg.norm(lobe))
    y = sum(
        w
        * e[:, None]
        * level_mix(np.full(mu.shape, s * ROUGH), lookup_mix.lerp_dirs(normals, refl, t))
        for (t, s), w in zip(PLANTED, WEIGHTS, strict=True)
    )[interior].ravel()
    return SimpleNamespace(
        normals=normals,
        refl=refl,
        mu=mu,
        e=e,
        interior=interior,
        y=y,
        scale=lookup_mix.fit_weights(y),
        level_mix=level_mix,
    )


def test_a_planted_mixture_is_found_again():
    """Three synthetic environments made of the same three lookups: the fit's beam search picks
    exactly those keys, with their weights at the nodes the probe covers, and leaves no
    residual. The greedy search (beam 1: the best pair, extended one lookup at a time) misses
    the third lookup here and leaves a residual."""
    cases = [
        _case(np.array(d, float)) for d in ((0.3, -0.8, 0.5), (-0.6, -0.5, 0.2), (0.1, -0.2, 0.9))
    ]
    keys, weights, rss, yy = lookup_mix.fit_row(cases, ROUGH, k=3)
    assert sorted(map(tuple, keys.tolist())) == sorted(PLANTED)
    assert rss < 1e-10 * yy
    order = [PLANTED.index(tuple(k)) for k in keys.tolist()]
    covered = lookup_mix.covered_nodes(cases)
    want = np.broadcast_to(np.array(WEIGHTS)[order], (len(covered), 3))
    # Where pixels pin a node down (hat mass >= 50 pixels: mu 0.5-1) the weights come back to
    # 1e-6. The first covered node (mu 0.375) rests on a hat mass of 9 pixels, where the three
    # lookups differ little: the Gram-matrix solve (normal equations, a 1e-12 ridge and the sum
    # penalty) returns them to 4e-6 on one OpenBLAS build and < 1e-6 on another, at a residual of
    # 5e-16 yy either way, so there the bound is 1e-4 (a wrong weight is off by > 1e-2).
    mass = sum(lookup_mix.hat(c.mu[c.interior], lookup_mix.MU_NODES).sum(0) for c in cases)
    firm = mass >= 50.0
    assert firm.sum() >= 4 and np.all(covered[firm])
    np.testing.assert_allclose(weights[firm], want[firm], atol=1e-6)
    np.testing.assert_allclose(weights[covered], want[covered], atol=1e-4)
    greedy_keys, _, greedy_rss, _ = lookup_mix.fit_row(cases, ROUGH, k=3, beam=1)
    assert sorted(map(tuple, greedy_keys.tolist())) != sorted(PLANTED)
    assert greedy_rss > 1e-6 * yy
