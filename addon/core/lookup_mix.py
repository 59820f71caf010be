"""Fitted mixtures of prefiltered lookups (issue 4, rungs 4 and 5): the table and its model.

The split sum reads one prefiltered level along R. The exact single-scatter lobe leans towards
the normal and stretches at grazing angles; a mixture of K = 6 lookups on the n..R arc follows
it far better (../shared/docs/BEYOND_SPLIT_SUM.md: a broad lookup near n plus a narrow one near
R; a third to a sixth lookup, chosen as below, each measured less error again on held-out
HDRIs: docs/beyond_split_sum.md "How each step got there"):

    L_ss ~= E_F(mu_o) sum_k w_k P(d_k; s_k rough),  d_k = normalize(lerp(n, R, t_k)),
    with (t_k, s_k, w_k) functions of (mu_o, rough)

with P the baked levels (linear in roughness between levels, as the node group reads them),
read at clamp(s_k rough, 0, WIDTH_MAX): the bake's levels above rough 1 (alpha > 1, wider than
the cosine lobe of the rough-1 level; env/prefilter.DEFAULT_ROUGH) are what a rough lobe, zonal
about n and wider than a cosine, is fitted with.
Per roughness row rough_i (ROUGH_NODES) the K lookups (t_k, s_k) are chosen from CANDIDATES by
leave-one-HDRI-out cross-validation (fit_row), then each lookup's (t_k, s_k) is refined at every
mu node (refine_row: the lobe leans and stretches as mu_o falls, which one key per row cannot
follow); keys and weights are piecewise linear in mu_o (hat functions on MU_NODES), the weights
non-negative and summing to 1 at every mu node (so a constant environment gives exactly E_F: the
white furnace holds), fitted by least squares against the exact model
(probe_reference.single_scatter with F = 1, so the table is Fresnel-neutral: E_F carries the
material) on the probe under a set of training HDRIs, every pixel weighted so that both the
relative L2 and the per-pixel relative error count (fit_weights; tools/fit_lookup_mix.py).
Between rows the two rows' whole mixtures are blended linearly in rough (2 K lookups); between
mu nodes the weights interpolate linearly: what the node group reads (one bilinear tap gives t,
s and w at the pixel's mu_o), mirrored by predict().

Fresnel (the grazing lobe). A dielectric's Fresnel rises towards grazing half vectors, so its
lobe D G F leans away from the lobe D G the weights above were fitted for: E_F times the F = 1
mixture left 15% relL2 on a plastic's single scatter at rough 0.5 under forest (scratch
measurement, docs/beyond_split_sum.md "The grazing lobe"). Split F(c) = r + (F(c) - r) with
r = F(1) the reflectivity (Gulbrandsen 2014: F(1) = r exactly); the second part's shape is
close to one fixed function, the grazing excess phi_G(c) = F(c; GRAZING_R, 0) - GRAZING_R of a
dielectric, so

    L_ss ~= r E(mu_o) M_1 + (E_F(mu_o) - r E(mu_o)) M_G,

M_1 the mixture above and M_G the same lookups (same directions and widths: no extra texture
taps) with their own weights w^G_k(mu_o), fitted for the lobe D G phi_G (fit_lobe_weights;
tools/fit_lookup_mix.fit_grazing). Both
sets of weights sum to 1 at every mu node, so a constant environment still gives exactly E_F.
A metal (E_F ~ r E) reads M_1 as before.

Two tables ship (luts/lookup_mix.json): "full" fitted on the whole environment (rung 4) and
"residual" fitted on the levels of a bake with lights (rung 5): there each lookup's column
carries the lights its levels leave out, shaded exactly by light_shading.py with their gates
(light_gates), and the target is the whole environment's exact single scatter. Node image
"lut:mix_<name>" (table_image): (n_rough, K n_mu) RGBA, row i =
rough_i (row 0 = bottom), texel (i, k n_mu + j) = (t_k(mu_j), s_k(mu_j), w_k(mu_j), w^G_k(mu_j)).
"""

from __future__ import annotations

import itertools
import json
import os

import numpy as np

from .bases.lsq import nnls_gram
from .env.prefilter import DEFAULT_ROUGH

ROUGH_NODES = tuple(i / 10 for i in range(11))
MU_NODES = tuple(j / 8 for j in range(9))
K = 6
#: Subsets kept per size in fit_row's search (1 = greedy).
BEAM = 8
CANDIDATE_T = (-0.25, 0.0, 0.25, 0.5, 0.75, 1.0, 1.25)
CANDIDATE_S = (0.5, 0.75, 1.0, 1.5, 2.0)
#: A lookup reads the level of "roughness" clamp(s rough, 0, WIDTH_MAX), the bake's widest level;
#: the levels above rough 1 are the GGX prefilter at alpha > 1, wider than any rough <= 1.
WIDTH_MAX = float(DEFAULT_ROUGH[-1])
FILE = "lookup_mix.json"
#: The dielectric whose grazing excess F(c; GRAZING_R, 0) - GRAZING_R shapes the grazing lobe
#: (Gulbrandsen's Fresnel at edge tint 0: a dielectric of IOR 1.5).
GRAZING_R = 0.04
NAMES = ("full", "residual")


def candidates():
    return [(t, s) for t in CANDIDATE_T for s in CANDIDATE_S]


def lerp_dirs(n, refl, t):
    """normalize((1 - t) n + t R); t (P,) or scalar."""
    t = np.asarray(t, np.float64)
    t = t[..., None] if t.ndim else t
    d = (1.0 - t) * n + t * refl
    return d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-300)


def hat(x, nodes):
    """Piecewise-linear interpolation weights (P, len(nodes)) of x on sorted nodes (clamped)."""
    nodes = np.asarray(nodes, np.float64)
    x = np.clip(np.asarray(x, np.float64), nodes[0], nodes[-1])
    eye = np.eye(len(nodes))
    return np.stack([np.interp(x, nodes, eye[i]) for i in range(len(nodes))], axis=-1)


def mirror_table(k=K):
    """The table of the plain lookup along R (t = 1, s = 1, w = 1): rung 1 as a mixture."""
    keys = np.ones((len(ROUGH_NODES), k, len(MU_NODES), 2))
    w = np.zeros((len(ROUGH_NODES), len(MU_NODES), k))
    w[:, :, 0] = 1.0
    return {
        "rough": list(ROUGH_NODES),
        "mu": list(MU_NODES),
        "keys": keys,
        "weights": w,
    }


def grazing_weights(table):
    """The grazing lobe's weights (n_rough, n_mu, K); a table without them (fitted before the
    grazing lobe) reads its F = 1 weights: M_G = M_1, the plain E_F M_1."""
    return np.asarray(table.get("weights_grazing", table["weights"]), np.float64)


def grazing_excess(c):
    """phi_G(c) = F(c; GRAZING_R, 0) - GRAZING_R: the Fresnel of the grazing lobe (>= 0)."""
    from .fresnel import fresnel_artistic

    c = np.clip(np.asarray(c, np.float64), 0.0, 1.0)
    return np.maximum(fresnel_artistic(c, GRAZING_R, 0.0) - GRAZING_R, 0.0)


def table_image(table):
    """(n_rough, K n_mu, 4) float32 node image (Blender orientation: row 0 = rough 0)."""
    keys, w = per_node_keys(table["keys"]), np.asarray(table["weights"])
    w_g = grazing_weights(table)
    n_r, n_mu, n_k = w.shape
    out = np.zeros((n_r, n_k * n_mu, 4), np.float32)
    for k in range(n_k):
        cols = slice(k * n_mu, (k + 1) * n_mu)
        out[:, cols, 0] = keys[:, k, :, 0]
        out[:, cols, 1] = keys[:, k, :, 1]
        out[:, cols, 2] = w[:, :, k]
        out[:, cols, 3] = w_g[:, :, k]
    return out


def per_node_keys(keys, n_mu=None):
    """Keys (rows, K, n_mu, 2): (t, s) of lookup k at every mu node (refine_row); a table of
    one key per lookup and row, (rows, K, 2), holds it at every node."""
    keys = np.asarray(keys, np.float64)
    if keys.ndim == 3:
        keys = np.repeat(keys[:, :, None, :], n_mu or len(MU_NODES), axis=2)
    return keys


def rows_at(table, rough):
    """(i0, f): the two table rows around each roughness (i0 and i0 + 1) and the blend."""
    n = len(table["rough"])
    t = np.clip(np.asarray(rough, np.float64), 0.0, 1.0) * (n - 1)
    i0 = np.minimum(np.floor(t), n - 2).astype(np.int64)
    return i0, t - i0


def _mixture(table, mu, rough, sample, free_sample=None, free_rough=None, grazing=False):
    """(1 - f) M_i0 + f M_i0+1 with M_i = sum_k w_ik(mu) sample(t_ik(mu), clamp(s_ik(mu)
    rough)): t, s and w hat-linear in mu (the node group reads them by one bilinear tap). A row
    whose roughness is >= free_rough (is_free) samples with free_sample instead (rung 5 on a
    bake with light-free levels); None: every row with `sample`. grazing: the grazing lobe's
    weights w^G (grazing_weights) instead of w."""
    rough = np.broadcast_to(np.asarray(rough, np.float64), mu.shape)
    keys = per_node_keys(table["keys"])
    w = grazing_weights(table) if grazing else np.asarray(table["weights"])
    row_rough = np.asarray(table["rough"], np.float64)
    i0, f = rows_at(table, rough)
    hm = hat(mu, table["mu"])  # (P, M)
    out = 0.0
    for dr, share in ((0, 1.0 - f), (1, f)):
        row = i0 + dr
        free = None if free_sample is None else is_free(row_rough[row], free_rough)
        for k in range(keys.shape[1]):
            wk = np.einsum("pm,pm->p", hm, w[row, :, k]) * share
            if not np.any(wk != 0.0):
                continue
            t = np.einsum("pm,pm->p", hm, keys[row, k, :, 0])
            x = np.clip(np.einsum("pm,pm->p", hm, keys[row, k, :, 1]) * rough, 0.0, WIDTH_MAX)
            val = sample(t, x)
            if free is not None and np.any(free):
                val = np.where(free[:, None], free_sample(t, x), val)
            out = out + wk[:, None] * val
    return out


def predict(
    level_mix, normals, refl, mu, rough, table, free_mix=None, free_rough=None, grazing=False
):
    """(1 - f) M_i0 + f M_i0+1: the mixtures of the two rows around each pixel's roughness,
    M_i = sum_k w_ik(mu) P(d_ik; clamp(s_ik rough)), blended linearly in rough (each row's
    lookups keep their own directions and widths: interpolating t and s between rows that
    chose different lookups would make lookups nobody fitted). (P, 3).
    level_mix(rough (P,), directions (P, 3)) samples the prefiltered levels; free_mix the
    light-free levels, which rows of roughness >= free_rough read (rung 5, is_free).
    grazing: M_G, the same lookups with the grazing lobe's weights (the module docstring)."""

    def sample_of(mix):
        return lambda t, x: mix(x, lerp_dirs(normals, refl, t))

    free = None if free_mix is None else sample_of(free_mix)
    out = _mixture(table, mu, rough, sample_of(level_mix), free, free_rough, grazing)
    return out if np.ndim(out) else np.zeros(np.shape(normals))


def light_gates(table, mu, rough, level_rough, from_level, free_rough=None):
    """(P, L) gates g_j of scheduled lights (light_shading): the share of the mixture's level
    weights on levels >= from_level[j]. A lookup at roughness x reads levels floor(c), floor(c)
    + 1 with weights 1 - fract(c), fract(c), c = the level coordinate of x on level_rough (the
    baked levels' roughness, linear between them, clamped), so its share is
    clamp(c - m_j + 1, 0, 1). Rows of roughness >= free_rough read light-free levels: share 1
    for every light (None: no such rows)."""
    m = np.size(from_level)
    free = None if free_rough is None else (lambda t, x: np.ones((np.size(x), m)))
    out = _mixture(
        table, mu, rough, lambda t, x: level_share(x, level_rough, from_level), free, free_rough
    )
    return out if np.ndim(out) else np.zeros((np.size(mu), m))


def level_share(x, level_rough, from_level):
    """(P, L) clamp(c(x) - m_j + 1, 0, 1): the level weight a lookup at roughness x (P,) puts
    on levels >= from_level[j] (light_gates for one lookup)."""
    nodes = np.asarray(level_rough, np.float64)
    c = np.interp(np.asarray(x, np.float64), nodes, np.arange(nodes.size, dtype=np.float64))
    m = np.asarray(from_level, np.float64).reshape(1, -1)
    return np.clip(np.reshape(c, (-1, 1)) - m + 1.0, 0.0, 1.0)


def free_lowest_read(table, free_rough):
    """The lowest roughness clamp(s rough) that a lookup of a row of `table` whose roughness is
    >= free_rough reads: row i is read by pixels in (rough_{i-1}, rough_{i+1}), so its
    lookups' widths s count from rough_{i-1} (lookups with weight 0 are not read)."""
    nodes = np.asarray(table["rough"], np.float64)
    keys, w = per_node_keys(table["keys"]), np.asarray(table["weights"])
    lowest = 1.0
    for i in np.nonzero(is_free(nodes, free_rough))[0]:
        lo = float(nodes[max(i - 1, 0)])
        s = _read_widths(keys[i], w[i])
        if s.size:
            lowest = min(lowest, float(np.clip(s.min() * lo, 0.0, WIDTH_MAX)))
    return lowest


def _read_widths(keys, w):
    """Widths s that one row's lookups can read: keys (K, n_mu, 2), w (n_mu, K); between two mu
    nodes a lookup reads s interpolated between theirs, so a node counts where the lookup's
    weight is non-zero at it or at a neighbour (the extremes of s sit at nodes)."""
    used = w.T > 0  # (K, n_mu)
    near = used.copy()
    near[:, 1:] |= used[:, :-1]
    near[:, :-1] |= used[:, 1:]
    return keys[:, :, 1][near]


def free_pixels_above(table, free_rough):
    """Pixels of roughness above this read a row >= free_rough (with a weight that goes to 0 at
    it): the roughness of the row before the first such row (1.0: none)."""
    nodes = np.asarray(table["rough"], np.float64)
    rows = np.nonzero(is_free(nodes, free_rough))[0]
    return 1.0 if rows.size == 0 else float(nodes[max(rows[0] - 1, 0)])


def free_first_level(level_rough, free_rough, table):
    """The first level that the rows of roughness >= free_rough read through `table`'s lookups
    (at roughness x a lookup reads levels floor(c(x)) and floor(c(x)) + 1, light_gates). The
    bake's light-free copies start there (env/bake.EnvConfig.lights_free_rough)."""
    nodes = np.asarray(level_rough, np.float64)
    x = free_lowest_read(table, free_rough)
    c = np.interp(x, nodes, np.arange(nodes.size, dtype=np.float64))
    return int(np.floor(c + 1e-9))


def is_free(rough, free_rough):
    """Table rows (by their roughness) whose lookups read the light-free levels and open every
    light's gate (rough >= free_rough; None: none). The node group's test is rough >
    free_rough - FREE_EPS in float32, so both agree at free_rough itself."""
    rough = np.asarray(rough, np.float64)
    if free_rough is None:
        return np.zeros(rough.shape, bool)
    return rough > float(free_rough) - FREE_EPS


#: Tolerance of the free-pixel test (is_free; the node group uses the same constant).
FREE_EPS = 1e-6


#: Floor of the relative term's denominator, as a fraction of the case's mean (fit_weights).
REL_FLOOR = 0.05


def fit_weights(y):
    """Row weights of one case (reference values y, flattened): the squared residual then sums
    the relative L2 term ||a - y||^2 / ||y||^2 and a per-pixel relative term
    mean((a - y)^2 / (|y| + REL_FLOOR mean |y|)^2), so both of issue 4's figures count."""
    y = np.abs(np.asarray(y, np.float64))
    rel = 1.0 / (y.size * np.square(y + REL_FLOOR * max(y.mean(), 1e-300)))
    return np.sqrt(1.0 / max(float(y @ y), 1e-300) + rel)


def _system(cases, cols_of):
    """Normal equations over cases; cols_of(case) -> (rows, unknowns) design, case.y; rows
    weighted by case.scale (a scalar or one weight per row, fit_weights)."""
    g, rhs, yy = 0.0, 0.0, 0.0
    for case in cases:
        scale = np.asarray(case.scale, np.float64)
        a = cols_of(case) * (scale[:, None] if scale.ndim else scale)
        y = case.y * scale
        g = g + a.T @ a
        rhs = rhs + a.T @ y
        yy += float(y @ y)
    return g, rhs, yy


#: Penalty weight (relative to the Gram matrix's mean diagonal) of sum_k w_k(mu_j) = 1.
SUM_PENALTY = 1e6


def _solve_sum_to_one(g, rhs, n_keys):
    """Non-negative weights x (n_keys n_mu,) minimising the quadratic form, with the weights of
    every mu node summing to 1 (a stiff penalty, then an exact renormalisation): the mixture
    only redistributes the lobe, E_F keeps the energy, so a constant environment (the white
    furnace) gives exactly E_F."""
    n_mu = len(MU_NODES)
    c = np.tile(np.eye(n_mu), (1, n_keys))  # (n_mu, n_keys n_mu): rows sum the weights of node j
    lam = SUM_PENALTY * max(float(np.mean(np.diag(g))), 1e-300)
    x = nnls_gram(g + lam * c.T @ c + 1e-12 * np.eye(g.shape[0]), rhs + lam * c.sum(0))
    w = x.reshape(n_keys, n_mu)
    total = w.sum(0)
    w = np.where(total > 0, w / np.where(total > 0, total, 1.0), 1.0 / n_keys)
    return w.ravel()


def _residual(x, g, rhs, yy):
    """||A x - y||^2 from the normal equations: g = A^T A, rhs = A^T y, yy = y.y."""
    return yy - 2 * x @ rhs + x @ g @ x


def _held_out_residual(parts, n_keys):
    """Leave-one-case-out residual of the sum-to-one weights (_solve_sum_to_one): each case's
    normal equations (g, rhs, yy) in `parts` predicted by the weights the others fit, summed;
    with one case, its own fit's residual (fit_row's and refine_row's score)."""
    g = sum(q[0] for q in parts)
    rhs = sum(q[1] for q in parts)
    if len(parts) == 1:
        return _residual(_solve_sum_to_one(g, rhs, n_keys), g, rhs, parts[0][2])
    return sum(
        _residual(_solve_sum_to_one(g - gh, rhs - rh, n_keys), gh, rh, y2) for gh, rh, y2 in parts
    )


def fit_row(cases, rough, k=K, beam=BEAM):
    """k lookups for one roughness row, chosen among every pair of candidates() (k > 2: the
    best pairs extended one lookup at a time, below) by leave-one-case-out cross-validation:
    each case (one HDRI) is predicted by the weights the other cases fit, and the subset with
    the least summed held-out residual wins (a pair that fits the training lamps but nothing else
    loses); its weights are then fitted on all cases. Weights hat-linear in mu, non-negative,
    summing to 1 per mu node. Greedy selection measured about twice the held-out error
    (docs/beyond_split_sum.md). The subsets grow by a beam search: the `beam` best subsets of
    each size are each extended by every candidate (beam=1: the best pair extended greedily).

    cases: objects with .normals .refl .mu .e (P,) .y (ref flattened over interior pixels x 3)
    .interior (P,) bool, .scale, .level_mix(rough, dirs). Returns (keys (k, 2), weights
    (n_mu, k), rss, yy) (rss, yy: the fit on all cases)."""
    cands = candidates()
    n_mu = len(MU_NODES)

    def block(case, key):
        t, s = key
        d = lerp_dirs(case.normals, case.refl, t)
        p = case.level_mix(np.full(case.mu.shape, min(WIDTH_MAX, s * rough)), d)  # (P, 3)
        hm = hat(case.mu, MU_NODES) * case.e[:, None]  # (P, M)
        sel = case.interior
        return (hm[sel][:, None, :] * p[sel][:, :, None]).reshape(-1, n_mu)

    # Per case one Gram matrix over every candidate's columns; a subset's is its sub-block.
    systems = [_system([c], lambda c: np.hstack([block(c, q) for q in cands])) for c in cases]
    g_all = sum(sy[0] for sy in systems)
    rhs_all = sum(sy[1] for sy in systems)
    yy = sum(sy[2] for sy in systems)

    def score(subset):
        cols = np.concatenate([np.arange(i * n_mu, (i + 1) * n_mu) for i in subset])
        sub = [(g[np.ix_(cols, cols)], rhs[cols], y2) for g, rhs, y2 in systems]
        return _held_out_residual(sub, len(subset))

    # Every pair; a third (fourth ...) lookup extends the BEAM best smaller subsets (a beam
    # search: extending the best pair alone can miss a better subset, docs/beyond_split_sum.md).
    def best(subsets):
        scored = sorted((score(q), q) for q in set(subsets))
        return [q for _, q in scored[:beam]]

    front = best(itertools.combinations(range(len(cands)), min(k, 2)))
    while len(front[0]) < k:
        front = best(
            tuple(sorted(q + (i,))) for q in front for i in range(len(cands)) if i not in q
        )
    subset = front[0]
    cols = np.concatenate([np.arange(i * n_mu, (i + 1) * n_mu) for i in subset])
    g, rhs = g_all[np.ix_(cols, cols)], rhs_all[cols]
    x = _solve_sum_to_one(g, rhs, k)
    rss = _residual(x, g, rhs, yy)
    chosen = [cands[i] for i in subset]
    w = fill_uncovered(x.reshape(k, n_mu).T, covered_nodes(cases))
    # Order (t, s) lexicographically, so neighbouring rows that chose the same keys pair them
    # the same way.
    order = sorted(range(k), key=lambda i: chosen[i])
    keys = np.array(chosen, np.float64)[order]
    return keys, w[:, order], float(rss), float(yy)


#: refine_row's sweeps: the step of t and the relative step of s in each (halved, then again).
REFINE_STEPS = ((0.125, 0.15), (0.0625, 0.075), (0.03, 0.04))
#: Bounds of the refined keys: t on the arc (a little beyond n and R, as CANDIDATE_T), s within
#: the levels that scene_needs can bake for them.
T_BOUNDS = (-0.5, 1.5)
S_BOUNDS = (0.4, 3.0)


def refine_row(cases, rough, keys, steps=REFINE_STEPS, max_sweeps=1):
    """Per-mu-node keys for one row: from keys (K, 2) (fit_row's choice, the same at every node) or
    (K, n_mu, 2), coordinate descent on each lookup's (t, s) at each mu node that some pixel
    constrains (covered_nodes): a move of t by +-dt or of s by a factor 1 +- ds is kept when it
    lowers the leave-one-case-out residual (fit_row's score, the weights refitted each time),
    one sweep over every node and lookup per entry of `steps` (max_sweeps > 1: repeated while a
    move is kept, at most that many times; the shipped tables use 1). A pixel between two nodes
    reads t, s and w interpolated between them, as the node group's bilinear tap of the table
    does. The lobe changes shape with mu_o (it leans to n and stretches at grazing), which one
    (t, s) per row cannot follow (docs/beyond_split_sum.md "Keys per mu node"). Uncovered nodes
    take the nearest covered node's keys and weights. A row whose starting weights sit on the
    plain lookup alone (is_plain_row) is returned as it is. Returns (keys (K, n_mu, 2), weights
    (n_mu, K), rss, yy)."""
    n_mu = len(MU_NODES)
    keys = per_node_keys(np.array(keys, np.float64)[None])[0]  # a copy: the search moves it
    n_k = keys.shape[0]
    cover = covered_nodes(cases)
    hats = [hat(c.mu, MU_NODES) for c in cases]

    def block(ci, kk):
        return _lookup_block(cases[ci], hats[ci], kk, rough)

    blocks = [[block(ci, keys[k]) for k in range(n_k)] for ci in range(len(cases))]

    def systems(bl):
        return [_system([c], lambda _, b=b: np.hstack(b)) for c, b in zip(cases, bl, strict=True)]

    def fit_all(sy):
        g, rhs, yy = (sum(q[i] for q in sy) for i in range(3))
        x = _solve_sum_to_one(g, rhs, n_k)
        return x, _residual(x, g, rhs, yy), yy

    sy = systems(blocks)
    if is_plain_row(keys, fill_uncovered(fit_all(sy)[0].reshape(n_k, n_mu).T, cover)):
        steps = ()
    best = _held_out_residual(sy, n_k)
    for dt, ds in steps:
        for _ in range(max_sweeps):
            moved = 0
            for j in np.nonzero(cover)[0]:
                for k in range(n_k):
                    for move in ((dt, 1.0), (-dt, 1.0), (0.0, 1.0 + ds), (0.0, 1.0 - ds)):
                        kk = keys[k].copy()
                        kk[j, 0] = np.clip(kk[j, 0] + move[0], *T_BOUNDS)
                        kk[j, 1] = np.clip(kk[j, 1] * move[1], *S_BOUNDS)
                        if np.array_equal(kk, keys[k]):
                            continue
                        trial = [
                            b[:k] + [block(ci, kk)] + b[k + 1 :] for ci, b in enumerate(blocks)
                        ]
                        got = _held_out_residual(systems(trial), n_k)
                        if got < best * (1.0 - 1e-6):
                            best, keys[k], blocks = got, kk, trial
                            moved += 1
            if not moved:
                break
    idx = np.nonzero(cover)[0]
    for j in np.nonzero(~cover)[0]:
        keys[:, j] = keys[:, idx[np.argmin(np.abs(idx - j))]]
    x, rss, yy = fit_all(systems(blocks))
    w = fill_uncovered(x.reshape(n_k, n_mu).T, cover)
    return keys, w, float(rss), float(yy)


def _lookup_block(case, hm, kk, rough):
    """Design columns (interior pixels x 3, n_mu) of one lookup with per-node keys kk (n_mu, 2):
    E hat_j(mu) P(d(t(mu)); clamp(s(mu) rough)), t and s hat-linear in mu as the node reads them."""
    x = np.clip((hm @ kk[:, 1]) * rough, 0.0, WIDTH_MAX)
    p = case.level_mix(x, lerp_dirs(case.normals, case.refl, hm @ kk[:, 0]))[case.interior]
    he = (hm * case.e[:, None])[case.interior]
    return (he[:, None, :] * p[:, :, None]).reshape(-1, hm.shape[1])


def fit_lobe_weights(cases, rough, keys, fallback):
    """Weights (n_mu, K) of a row's lookups (keys (K, n_mu, 2), fixed) for another lobe's cases
    (the grazing lobe: tools/fit_lookup_mix.fit_grazing), non-negative and summing to 1 per mu
    node, or `fallback` (n_mu, K) (the row's F = 1 weights) where the fit does not predict
    held-out HDRIs better: the leave-one-case-out residual of the fitted weights against the
    residual of `fallback` on the same cases. Returns (weights, fitted: bool, loo, fallback rss,
    yy), the residuals and yy (the weighted targets' squared norm) summed over the cases."""
    keys = per_node_keys(np.array(keys, np.float64)[None])[0]
    n_k = keys.shape[0]
    systems = []
    for c in cases:
        hm = hat(c.mu, MU_NODES)
        cols = np.hstack([_lookup_block(c, hm, keys[k], rough) for k in range(n_k)])
        systems.append(_system([c], lambda _, a=cols: a))
    loo = _held_out_residual(systems, n_k)
    x_fb = np.asarray(fallback, np.float64).T.ravel()
    rss_fb = sum(_residual(x_fb, g, rhs, yy) for g, rhs, yy in systems)
    yy = float(sum(q[2] for q in systems))
    if not loo < rss_fb:
        return np.array(fallback, np.float64), False, float(loo), float(rss_fb), yy
    g, rhs = sum(q[0] for q in systems), sum(q[1] for q in systems)
    x = _solve_sum_to_one(g, rhs, n_k)
    w = fill_uncovered(x.reshape(n_k, -1).T, covered_nodes(cases))
    return w, True, float(loo), float(rss_fb), yy


def is_plain_row(keys, w):
    """True when a row's weights (n_mu, K) sit (PLAIN_SHARE) on the plain lookup along R (t = 1,
    s = 1 at every node of keys (K, 2) or (K, n_mu, 2)) at every mu node: fit_row found nothing
    better there, and refine_row leaves such a row alone. Measured (docs/beyond_split_sum.md
    "Keys per mu node"): refined anyway, rung 5's row 0.1 moved its plain lookup to s 0.82 at
    mu_o 0.5, so 37% of the level weight read rough 0.05, which still holds a compact sun that
    rough 0.1 shades as a light; the small sun of tools/sun_case.py then read 12.6% relL2 at
    rough 0.1 against 1.7% (the training HDRIs have no such sun, so the fit did not see it)."""
    keys = np.asarray(keys, np.float64)
    plain = np.all(np.isclose(keys.reshape(len(keys), -1), 1.0), axis=1)  # (K,): t = s = 1
    w = np.asarray(w, np.float64)
    return bool(plain.any() and np.all(w[:, plain].sum(axis=1) >= PLAIN_SHARE))


#: is_plain_row: the plain lookup's least share at every node (the search's weights for row 0.1
#: of rung 5 give it 0.99993 and more; the file keeps 6 decimals).
PLAIN_SHARE = 0.999


def width_range(tables=None):
    """(s_min, s_max) over the lookups with a non-zero weight in the shipped tables."""
    tables = tables or load()
    widths = []
    for t in tables.values():
        keys, w = per_node_keys(t["keys"]), np.asarray(t["weights"])
        for i in range(keys.shape[0]):
            widths.extend(_read_widths(keys[i], w[i]).tolist())
    return (float(min(widths)), float(max(widths)))


def covered_nodes(cases):
    """(n_mu,) bool: mu nodes whose hat function meets some fitted pixel."""
    cover = np.zeros(len(MU_NODES), bool)
    for case in cases:
        cover |= hat(case.mu[case.interior], MU_NODES).max(0) > 0.0
    return cover


def fill_uncovered(w, covered):
    """Weights (n_mu, K) at mu nodes no pixel constrained (the probe never sees mu_o below
    ~0.4: its outer ring is left out) take the nearest covered node's weights: constant
    extrapolation, so grazing angles keep the nearest fitted lobe and its energy."""
    w = np.array(w, np.float64)
    idx = np.nonzero(covered)[0]
    if idx.size == 0:
        return w
    for j in np.nonzero(~covered)[0]:
        w[j] = w[idx[np.argmin(np.abs(idx - j))]]
    return w


def save(tables, path, meta):
    """Write {name: table} with provenance `meta` as JSON."""
    doc = dict(meta)
    doc["tables"] = {
        name: {
            "rough": list(t["rough"]),
            "mu": list(t["mu"]),
            "keys": np.asarray(t["keys"]).round(6).tolist(),
            "weights": np.asarray(t["weights"]).round(6).tolist(),
            **(
                {"weights_grazing": np.asarray(t["weights_grazing"]).round(6).tolist()}
                if "weights_grazing" in t
                else {}
            ),
        }
        for name, t in tables.items()
    }
    write_doc(doc, path)


def write_doc(doc, path):
    """Write a lookup_mix.json document (save's format: sorted keys, one-space indent)."""
    with open(path, "w") as f:
        json.dump(doc, f, indent=1, sort_keys=True)
        f.write("\n")


def load(lut_dir=None, path=None):
    """{name: table} from luts/lookup_mix.json (keys and weights as arrays)."""
    if path is None:
        from .luts import default_lut_dir

        path = os.path.join(lut_dir or default_lut_dir(), FILE)
    with open(path) as f:
        doc = json.load(f)
    out = {}
    for name, t in doc["tables"].items():
        w = np.asarray(t["weights"], np.float64)
        out[name] = {
            "rough": t["rough"],
            "mu": t["mu"],
            "keys": per_node_keys(t["keys"]),
            # the file rounds to 6 decimals; the weights of every mu node sum to 1 again
            "weights": w / w.sum(axis=-1, keepdims=True),
        }
        if "weights_grazing" in t:
            w_g = np.asarray(t["weights_grazing"], np.float64)
            out[name]["weights_grazing"] = w_g / w_g.sum(axis=-1, keepdims=True)
    return out
