"""The offline fit of the lookup mixtures (lookup_mix.fit_row, refine_row): a planted mixture of
candidate lookups into synthetic "levels" is found again, keys and weights; a planted mixture
whose keys change with mu_o is found again by the refinement of the keys per mu node."""

from types import SimpleNamespace

import numpy as np
import pytest

from addon.core import lookup_mix
from addon.core import probe_reference as pr

PLANTED = ((0.0, 2.0), (0.75, 0.5), (1.25, 1.0))
WEIGHTS = (0.2, 0.5, 0.3)
ROUGH = 0.3
#: The synthetic environments' bright directions (one case each).
LOBES = ((0.3, -0.8, 0.5), (-0.6, -0.5, 0.2), (0.1, -0.2, 0.9))


def _levels(lobe):
    """A smooth synthetic level_mix(x, d): radiance of direction d (P, 3) at roughness x (P,),
    distinct per lookup width, so the candidates' columns differ."""

    def level_mix(x, d):
        sharp = 1.0 / (0.05 + np.asarray(x)[:, None])
        lit = np.exp(sharp * (d @ lobe[:, None] - 1.0))
        return np.hstack([lit, 0.5 * lit + 0.1 * d[:, 2:3] + 0.2, lit * lit])

    return level_mix


def _case(lobe, planted=None):
    """planted: keys (3, n_mu, 2) per mu node (hat-interpolated), default PLANTED at every node."""
    normals, _, _, interior = pr.probe_pixels(16)
    _, _, mu = pr.local_frames(normals)
    refl = 2.0 * mu[:, None] * normals - pr.VIEW[None, :]
    e = 0.5 + 0.5 * mu
    level_mix = _levels(lobe / np.linalg.norm(lobe))
    if planted is None:
        planted = np.repeat(np.array(PLANTED)[:, None, :], len(lookup_mix.MU_NODES), axis=1)
    hm = lookup_mix.hat(mu, lookup_mix.MU_NODES)
    y = sum(
        w
        * e[:, None]
        * level_mix((hm @ keys[:, 1]) * ROUGH, lookup_mix.lerp_dirs(normals, refl, hm @ keys[:, 0]))
        for keys, w in zip(planted, WEIGHTS, strict=True)
    )[interior].ravel()
    return SimpleNamespace(
        normals=normals,
        refl=refl,
        mu=mu,
        e=e,
        interior=interior,
        y=y,
        weigh_by=y,
        scale=lookup_mix.fit_weights(y),
        level_mix=level_mix,
    )


def test_a_planted_mixture_is_found_again():
    """Three synthetic environments made of the same three lookups: the fit's beam search picks
    exactly those keys, with their weights at the nodes the probe covers, and leaves no
    residual. The greedy search (beam 1: the best pair, extended one lookup at a time) misses
    the third lookup here and leaves a residual."""
    cases = [_case(np.array(d, float)) for d in LOBES]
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


def test_refining_the_keys_per_mu_node_follows_keys_that_change_with_mu():
    """The planted lookups lean further towards R and widen at mu_o >= 0.75 (t + 0.125, s x
    1.15: steps of refine_row's first sweep). From the planted keys held the same at every node
    (what fit_row can pick), whose best weights leave a residual, refine_row lowers the residual
    more than tenfold and moves the keys where the planted ones have moved: at the nodes mu_o
    0.875 and 1, which the probe pins down (hat mass >= 50 pixels) and whose neighbours moved
    too, they come within 0.04 of the planted keys. It is a local search (one coordinate at a
    time): it stops short of the exact keys (measured: residual 3% of the start's with up to 4
    sweeps per step, 9% with one), and from other starting keys it stops in another minimum."""
    n_mu = len(lookup_mix.MU_NODES)
    planted = np.repeat(np.array(PLANTED, float)[:, None, :], n_mu, axis=1)
    high = np.asarray(lookup_mix.MU_NODES) >= 0.75
    planted[1, high, 0] += 0.125
    planted[2, high, 1] *= 1.15
    cases = [_case(np.array(d, float), planted) for d in LOBES]
    start = np.array(PLANTED, float)
    same, _, rss, yy = lookup_mix.refine_row(cases, ROUGH, start, steps=())
    np.testing.assert_array_equal(same, np.repeat(start[:, None], n_mu, axis=1))
    assert rss > 1e-5 * yy  # one key per lookup misses the planted mixture
    refined, weights, rss_refined, _ = lookup_mix.refine_row(cases, ROUGH, start, max_sweeps=4)
    assert refined.shape == (3, n_mu, 2)
    assert rss_refined < 0.1 * rss
    np.testing.assert_allclose(weights.sum(axis=1), 1.0, atol=1e-12)
    mass = sum(lookup_mix.hat(c.mu[c.interior], lookup_mix.MU_NODES).sum(0) for c in cases)
    top = np.asarray(lookup_mix.MU_NODES) >= 0.875
    assert np.all(mass[top] >= 50.0)
    np.testing.assert_allclose(refined[:, top], planted[:, top], atol=0.04)
    # nodes no pixel reaches (mu_o < 0.375 on this probe) copy the nearest covered node
    bare = mass == 0
    assert bare.any()
    first = int(np.argmax(~bare))
    np.testing.assert_array_equal(
        refined[:, bare], np.repeat(refined[:, first : first + 1], bare.sum(), 1)
    )


def test_tables_of_one_key_per_row_read_as_keys_at_every_node():
    """A table written before the keys per mu node ((rows, K, 2) keys) reads as the same key at
    every node; the node image holds each node's (t, s, w) in its own texel."""
    n_mu = len(lookup_mix.MU_NODES)
    rng = np.random.default_rng(4)
    old = rng.uniform(0.0, 2.0, (3, 2, 2))
    keys = lookup_mix.per_node_keys(old)
    assert keys.shape == (3, 2, n_mu, 2)
    np.testing.assert_array_equal(keys, np.repeat(old[:, :, None, :], n_mu, axis=2))
    np.testing.assert_array_equal(lookup_mix.per_node_keys(keys), keys)  # already per node
    keys = keys + rng.uniform(0.0, 0.1, keys.shape)
    w = rng.uniform(0.0, 1.0, (3, n_mu, 2))
    image = lookup_mix.table_image({"keys": keys, "weights": w})
    assert image.shape == (3, 2 * n_mu, 4)
    for k in range(2):
        cols = slice(k * n_mu, (k + 1) * n_mu)
        np.testing.assert_allclose(image[:, cols, 0], keys[:, k, :, 0], rtol=1e-7)
        np.testing.assert_allclose(image[:, cols, 1], keys[:, k, :, 1], rtol=1e-7)
        np.testing.assert_allclose(image[:, cols, 2], w[:, :, k], rtol=1e-7)


def test_a_row_of_the_plain_lookup_alone_is_left_unrefined():
    """is_plain_row: the mirror table's rows (the plain lookup along R with weight 1) are plain;
    a row that puts 1% on another lookup at one node is not (tools/fit_lookup_mix.py refines
    only rows that are not plain: docs/beyond_split_sum.md, the small sun)."""
    table = lookup_mix.mirror_table()
    keys, w = table["keys"][3][:, 0, :], table["weights"][3]
    assert lookup_mix.is_plain_row(keys, w)
    mixed = w.copy()
    mixed[4, 0], mixed[4, 1] = 0.99, 0.01
    keys = keys.copy()
    keys[1] = (0.5, 2.0)
    assert not lookup_mix.is_plain_row(keys, mixed)
    assert lookup_mix.is_plain_row(keys, w)  # no weight on the other lookup


def test_refine_row_leaves_a_row_of_the_plain_lookup_alone():
    """Started from keys whose fitted weights sit on the plain lookup alone (the planted
    environments seen through one plain and two other lookups, plain the best), refine_row
    returns the keys unchanged, where the same cases' other keys do move."""
    cases = [_case(np.array(d, float), _plain_planted()) for d in LOBES]
    start = np.array(((1.0, 1.0), (0.0, 2.0), (0.75, 0.5)))
    keys, w, _, _ = lookup_mix.refine_row(cases, ROUGH, start)
    assert lookup_mix.is_plain_row(start, w)
    np.testing.assert_array_equal(keys, np.repeat(start[:, None], len(lookup_mix.MU_NODES), 1))
    moved, _, _, _ = lookup_mix.refine_row(cases, ROUGH, np.array(PLANTED, float))
    assert not np.array_equal(
        moved, np.repeat(np.array(PLANTED)[:, None], len(lookup_mix.MU_NODES), 1)
    )


def _plain_planted():
    """Three planted lookups that are all the plain one (t = s = 1): the mixture is the plain
    lookup with weight 1."""
    return np.ones((3, len(lookup_mix.MU_NODES), 2))


def test_turned_copies_of_an_hdri_are_one_fit_case():
    """tools/fit_lookup_mix.TurnedScenes: the turns' pixels side by side in one case, each
    pixel sampling its own turn's levels, so the planted mixture is still found and the
    leave-one-HDRI-out score holds every turn of an HDRI out together."""
    from tools.fit_lookup_mix import TurnedScenes

    parts = [_case(np.array(lobe)) for lobe in LOBES[:2]]
    turned = TurnedScenes.__new__(TurnedScenes)
    turned.scenes = [SimpleNamespace(case=lambda which, rough, c=c: c) for c in parts]
    turned.turn0_weight = None
    case = turned.case("residual", ROUGH)
    n = len(parts[0].mu)
    assert len(case.mu) == 2 * n and case.y.size == sum(p.y.size for p in parts)
    x = np.linspace(0.1, 0.5, 2 * n)
    d = np.vstack([parts[0].refl, parts[1].refl])
    got = case.level_mix(x, d)
    np.testing.assert_array_equal(got[:n], parts[0].level_mix(x[:n], d[:n]))
    np.testing.assert_array_equal(got[n:], parts[1].level_mix(x[n:], d[n:]))
    keys, w, rss, yy = lookup_mix.fit_row([case, _case(np.array(LOBES[2]))], ROUGH, 3)
    assert rss / yy < 1e-6
    assert sorted(map(tuple, np.round(keys, 6))) == sorted(PLANTED)


def test_the_unturned_hdri_can_weigh_as_much_as_all_its_turns():
    """--turn0-weight 1: the first turn's squared residual weighs as much as the other turns'
    together (here three copies), the rest of the case unchanged."""
    from tools.fit_lookup_mix import TurnedScenes

    parts = [_case(np.array(LOBES[0])) for _ in range(4)]
    turned = TurnedScenes.__new__(TurnedScenes)
    turned.scenes = [SimpleNamespace(case=lambda which, rough, c=c: c) for c in parts]
    turned.turn0_weight = None
    even = turned.case("residual", ROUGH)
    turned.turn0_weight = 1.0
    weighted = turned.case("residual", ROUGH)
    m = parts[0].y.size
    np.testing.assert_allclose(weighted.scale[m:], even.scale[m:])
    first = np.sum(np.square(weighted.scale[:m] * weighted.y[:m]))
    rest = np.sum(np.square(weighted.scale[m:] * weighted.y[m:]))
    assert first == pytest.approx(rest)
    np.testing.assert_array_equal(weighted.y, even.y)


def test_turned_copies_keep_what_each_case_is_weighted_by():
    """A grazing case is weighted by its target with the lights in (Scene.grazing_case's
    weigh_by), not by its y: the turned copies' weights are those of their weigh_by."""
    from tools.fit_lookup_mix import TurnedScenes

    parts = []
    for lobe in LOBES[:2]:
        c = _case(np.array(lobe))
        c.weigh_by = 3.0 * c.y + 1.0
        parts.append(c)
    turned = TurnedScenes.__new__(TurnedScenes)
    turned.scenes = [SimpleNamespace(case=lambda which, rough, c=c: c) for c in parts]
    turned.turn0_weight = None
    case = turned.case("residual", ROUGH)
    wb = np.concatenate([p.weigh_by for p in parts])
    np.testing.assert_allclose(case.scale, lookup_mix.fit_weights(wb))
    assert not np.allclose(case.scale, lookup_mix.fit_weights(case.y))


def test_the_grazing_lobes_weights_are_fitted_for_the_rows_keys_or_fall_back():
    """lookup_mix.fit_lobe_weights: for a lobe made of the row's own lookups with other weights
    (the planted mixture, the row's "F = 1" weights a single lookup), the fit finds the planted
    weights where pixels pin the nodes down; for a lobe those lookups cannot follow better than
    the fallback (targets equal to the fallback's own prediction, so nothing beats it on held-out
    cases), it keeps the fallback."""
    keys = np.repeat(np.array(PLANTED)[:, None, :], len(lookup_mix.MU_NODES), axis=1)
    cases = [_case(np.array(d, float)) for d in LOBES]
    fallback = np.zeros((len(lookup_mix.MU_NODES), 3))
    fallback[:, 0] = 1.0
    w, fitted, loo, rss_fb, _ = lookup_mix.fit_lobe_weights(cases, ROUGH, keys, fallback)
    assert fitted and loo < 1e-8 * rss_fb
    mass = sum(lookup_mix.hat(c.mu[c.interior], lookup_mix.MU_NODES).sum(0) for c in cases)
    firm = mass >= 50.0
    np.testing.assert_allclose(w[firm], np.broadcast_to(WEIGHTS, (firm.sum(), 3)), atol=1e-6)

    planted_fallback = np.broadcast_to(np.array(WEIGHTS), fallback.shape)
    w, fitted, loo, rss_fb, _ = lookup_mix.fit_lobe_weights(cases, ROUGH, keys, planted_fallback)
    assert not fitted and rss_fb < 1e-10 * sum(
        float((c.y * c.scale) @ (c.y * c.scale)) for c in cases
    )
    np.testing.assert_array_equal(w, planted_fallback)


def test_grazing_weights_ride_in_the_tables_alpha_and_round_trip(tmp_path):
    """The grazing lobe's weights w^G are the alpha of lookup k's texel (t, s, w, w^G); save/load
    keep them (renormalised per mu node like w); a table without them reads w for both lobes."""
    table = lookup_mix.mirror_table(3)
    rng = np.random.default_rng(3)
    w_g = rng.random(table["weights"].shape)
    table["weights_grazing"] = w_g / w_g.sum(-1, keepdims=True)
    img = lookup_mix.table_image(table)
    n_mu = len(lookup_mix.MU_NODES)
    for k in range(3):
        np.testing.assert_allclose(
            img[:, k * n_mu : (k + 1) * n_mu, 3], table["weights_grazing"][:, :, k], rtol=1e-6
        )
        np.testing.assert_array_equal(
            img[:, k * n_mu : (k + 1) * n_mu, 2], table["weights"][..., k]
        )
    path = tmp_path / "mix.json"
    lookup_mix.save({"full": table}, path, {"command": "test"})
    back = lookup_mix.load(path=path)["full"]
    np.testing.assert_allclose(back["weights_grazing"], table["weights_grazing"], atol=1e-6)
    del table["weights_grazing"]
    np.testing.assert_array_equal(lookup_mix.grazing_weights(table), table["weights"])
    assert np.all(lookup_mix.table_image(table)[..., 3] == lookup_mix.table_image(table)[..., 2])


def test_the_grazing_lobe_is_a_dielectrics_fresnel_less_its_reflectivity():
    """phi_G(c) = F(c; GRAZING_R, 0) - GRAZING_R: zero at normal incidence (F(1) = r exactly,
    Gulbrandsen 2014), 1 - r at grazing, non-negative and falling in between."""
    from addon.core.fresnel import fresnel_artistic

    c = np.linspace(0.0, 1.0, 201)
    phi = lookup_mix.grazing_excess(c)
    r = lookup_mix.GRAZING_R
    assert abs(phi[-1]) < 1e-9 and abs(phi[0] - (1.0 - r)) < 1e-6
    assert np.all(phi >= 0.0) and np.all(np.diff(phi) <= 1e-12)
    np.testing.assert_allclose(phi, fresnel_artistic(c, r, 0.0) - r, atol=1e-12)


def test_row_capacity_mu_nodes_are_uniform_in_mu_theta_or_sqrt_mu():
    """tools/row_capacity.py --mu-nodes: "9" is the shipped grid, "theta9" as many nodes uniform
    in theta_o (in mu_o denser towards normal incidence), "sqrt9" uniform in sqrt(mu_o) (denser
    towards grazing), all from mu_o 0 to 1."""
    from tools import row_capacity

    assert row_capacity.mu_nodes("9") == pytest.approx(lookup_mix.MU_NODES)
    theta = np.asarray(row_capacity.mu_nodes("theta9"))
    assert theta[0] == 0.0 and theta[-1] == 1.0 and len(theta) == 9
    assert np.all(np.diff(theta) > 0)
    assert np.allclose(np.diff(np.arccos(theta)), -np.pi / 16)
    assert theta[-2] > lookup_mix.MU_NODES[-2]  # closer to mu_o = 1
    sq = np.asarray(row_capacity.mu_nodes("sqrt9"))
    assert sq[0] == 0.0 and sq[-1] == 1.0 and np.allclose(np.diff(np.sqrt(sq)), 1 / 8)
    assert sq[1] < lookup_mix.MU_NODES[1]  # closer to grazing
