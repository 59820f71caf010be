"""The split-integral model of the Imageworks material under a baked environment (numpy).

    L = P(R; rough) E_F(mu_o) + (1 - E(mu_o)) F_ms M(n; rough)
        + rho (1 - g) (1 - D0(mu_o)) Q(n; rough, r)                          (THEORY 5.6, 10)
    conventional: rho (1 - D'(mu_o)) Q(n; rough, r)   (Q of the D0 kernel, as the node group)

radiance(...) evaluates it with the core's EXACT directional albedos (addon.core.model, by
quadrature, no tables) and bilinear samples of the baked maps (env.equirect.sample_bilinear),
linear in roughness between levels and in reflectivity between Q slices. It is the reference of
the node group's numpy evaluation (tests/test_node_groups.py): their difference is what the
node group's tables (E, F_avg, D0 interpolation; the rank-4 E_F basis) cost.

Inputs: normals (P, 3) unit, view (P, 3) unit towards the viewer, colours (3,) or (P, 3),
rough scalar or (P,). `bake` follows the environment-bake contract (lists of (H, W, 3) images,
row 0 = top).
"""

from __future__ import annotations

import numpy as np

from . import light_shading, lookup_mix, model
from .env.equirect import sample_bilinear
from .lookup_mix import hat as _hat


def level_mix(images, nodes, x, d):
    """sum_l w_l(x) sample(images[l], d): (P, 3)."""
    w = _hat(x, nodes)
    out = 0.0
    for lev, img in enumerate(images):
        if np.any(w[:, lev] > 0):
            out = out + w[:, lev, None] * sample_bilinear(img, d)[..., :3].astype(np.float64)
    return out


def free_levels(bake):
    """The levels a pixel >= bake.lights_free_rough reads: each level's light-free copy
    (bake.specular_free), else the level itself (env/bake.EnvBake.specular_free)."""
    free = getattr(bake, "specular_free", None) or [None] * len(bake.specular)
    return [s if f is None else f for s, f in zip(bake.specular, free, strict=True)]


def free_rough_of(bake):
    """The roughness from which rung 5's table rows read the bake's light-free levels, or None
    (no copies: env/bake.EnvBake.specular_free)."""
    if getattr(bake, "specular_free", None) is None:
        return None
    return getattr(bake, "lights_free_rough", None)


def env_terms(bake, n, refl_dir, rough, r):
    """(P(R), M(n), Q(n)) per point: (P, 3) each; r (P, 3) picks Q per colour channel."""
    p = level_mix(bake.specular, bake.specular_rough, rough, refl_dir)
    m = level_mix(bake.multiple, bake.multiple_rough, rough, n)
    wr = _hat(rough, bake.diffuse_rough)  # [P, i]
    q = np.zeros_like(p)
    for i, row in enumerate(bake.diffuse):
        if not np.any(wr[:, i] > 0):
            continue
        samples = np.stack([sample_bilinear(img, n)[..., :3] for img in row], 1)  # [P, k, 3]
        wk = np.stack([_hat(r[:, c], bake.diffuse_r) for c in range(3)], -1)  # [P, k, 3]
        q += wr[:, i, None] * np.sum(wk * samples, axis=1)
    return p, m, q


def dominant_direction(n, refl_dir, rough, gate=(0.3, 0.25)):
    """Frostbite's dominant direction normalize(lerp(n, R, lean)), lean = s (sqrt s + alpha),
    s = 1 - alpha, faded in over rough [gate[0], gate[0] + gate[1]] (below it R measured better;
    docs/beyond_split_sum.md): lean' = 1 + w (lean - 1), w = clamp((rough - lo) / span)."""
    rough = np.asarray(rough, np.float64)
    a = (rough**2)[..., None]
    s = 1.0 - a
    w = np.clip((rough - gate[0]) / gate[1], 0.0, 1.0)[..., None]
    lean = 1.0 + w * (s * (np.sqrt(s) + a) - 1.0)
    d = n + (refl_dir - n) * lean
    return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-300)


LOOKUPS = ("dominant", "reflection", "fitted", "lights", "lobe")


def lobe_reads(bake, n, v, rough):
    """Rung 6: (A_1, A_G, gates): the lobe levels' plain and grazing averages (P, 3) and the
    lights' gates (P, L), each the rows' hat blend in roughness (clamped at the end rows) of
    lobe_levels.sample and of the rows' gates (env/bake.LobeRow)."""
    from .env import lobe_levels

    rows = getattr(bake, "lobe", None)
    if not rows:
        raise ValueError("lookup 'lobe' needs a bake with lobe levels (EnvConfig.lobe_rough)")
    w = _hat(rough, [row.rough for row in rows])
    a_1 = np.zeros((len(n), 3))
    a_g = np.zeros((len(n), 3))
    count = 0 if bake.lights is None else np.asarray(bake.lights).shape[0]
    gates = np.zeros((len(n), count))
    for i, row in enumerate(rows):
        if not np.any(w[:, i] > 0):
            continue
        a_1 += w[:, i, None] * lobe_levels.sample(row.plain, n, v)
        a_g += w[:, i, None] * lobe_levels.sample(row.grazing, n, v)
        g = np.ones(count)
        g[: len(row.gates)] = row.gates[:count]
        gates += w[:, i, None] * g[None, :]
    return a_1, a_g, gates


def fitted_mixtures(bake, n, refl_dir, mu, rough, table, free_rough=None):
    """(M_1, M_G), (P, 3) each: `table`'s fitted mixture in the bake's levels with its F = 1
    weights and with its grazing lobe's weights (lookup_mix.predict); rows of roughness >=
    free_rough read the light-free levels (rung 5; None: none)."""

    def levels(x, d):
        return level_mix(bake.specular, bake.specular_rough, x, d)

    def free(x, d):
        return level_mix(free_levels(bake), bake.specular_rough, x, d)

    return tuple(
        lookup_mix.predict(levels, n, refl_dir, mu, rough, table, free, free_rough, grazing)
        for grazing in (False, True)
    )


def fresnel_split(m_1, m_g, r, e, e_f):
    """The fitted rungs' single scatter before the lights, r E M_1 + (E_F - r E) M_G, with r E
    clamped to E_F as the node group does (lookup_mix, the grazing lobe): (P, 3)."""
    r_e = np.minimum(r * e, e_f)
    return m_1 * r_e + m_g * (e_f - r_e)


def radiance(
    bake,
    normals,
    view,
    base,
    refl,
    tint,
    rough,
    variant="improved",
    lookup="dominant",
    mix_tables=None,
):
    """Radiance (P, 3) of the split-integral model with exact directional albedos; lookup is
    one of LOOKUPS, as in the node group: "dominant" / "reflection" read one level pair along
    the dominant direction / R; "fitted" reads the fitted pair of table "full", "lights" the
    pair of table "residual" from the bake's (residual) levels plus the bake's lights shaded
    exactly (light_shading.shade); both fitted rungs split the Fresnel, r E M_1 + (E_F - r E)
    M_G (lookup_mix, the grazing lobe); "lobe" (rung 6) reads the bake's lobe levels (lobe_reads)
    with the same split, plus the lights its rows do not keep, shaded exactly. mix_tables:
    {name: table} (default lookup_mix.load())."""
    if lookup not in LOOKUPS:
        raise ValueError(f"unknown specular lookup {lookup!r}: use one of {LOOKUPS}")
    n = np.asarray(normals, np.float64)
    v = np.asarray(view, np.float64)
    npts = n.shape[0]
    rho = np.clip(np.broadcast_to(np.asarray(base, np.float64), (npts, 3)), 0, 1)
    r = np.clip(np.broadcast_to(np.asarray(refl, np.float64), (npts, 3)), 0, 1)
    g = np.clip(np.broadcast_to(np.asarray(tint, np.float64), (npts, 3)), 0, 1)
    rough = np.clip(np.broadcast_to(np.asarray(rough, np.float64), (npts,)), 0, 1)
    nv = np.sum(n * v, axis=-1)
    mu = np.clip(nv, 0.0, 1.0)
    refl_dir = 2.0 * nv[:, None] * n - v
    if lookup == "dominant":
        refl_dir = dominant_direction(n, refl_dir, rough)
    _, parts = model.total_albedo(mu, rough, r, g, np.zeros_like(r), variant="improved")
    e = parts["E"][:, None]
    p, m, q = env_terms(bake, n, refl_dir, rough, r)
    lobe_gates = None
    if lookup == "lobe":
        a_1, a_g, lobe_gates = lobe_reads(bake, n, v, rough)
        single = fresnel_split(a_1, a_g, r, e, parts["E_F"])
    elif lookup in ("fitted", "lights"):
        tables = mix_tables or lookup_mix.load()
        table = tables["full" if lookup == "fitted" else "residual"]
        free_rough = free_rough_of(bake) if lookup == "lights" else None
        p, p_g = fitted_mixtures(bake, n, refl_dir, mu, rough, table, free_rough)
        single = fresnel_split(p, p_g, r, e, parts["E_F"])
    else:
        single = p * parts["E_F"]
    out = single + (1.0 - e) * parts["F_ms"] * m
    if lookup == "lobe" and lobe_gates.shape[1]:
        out += light_shading.shade(
            light_shading.as_array(bake.lights), n, v, rough, r, g, gates=lobe_gates
        )
    if lookup == "lights":
        if getattr(bake, "lights", None) is None:
            raise ValueError("lookup 'lights' needs a bake with extracted lights")
        arr = light_shading.as_array(bake.lights)
        gates = lookup_mix.light_gates(
            table, mu, rough, bake.specular_rough, arr[:, light_shading.FROM_LEVEL], free_rough
        )
        out += light_shading.shade(arr, n, v, rough, r, g, gates=gates)
    if variant == "improved":
        out += rho * (1.0 - g) * (1.0 - parts["D0"]) * q
    elif variant == "conventional":
        out += rho * (1.0 - parts["Dp"]) * q
    else:
        raise ValueError(f"unknown diffuse variant {variant!r}: use 'improved' or 'conventional'")
    return out
