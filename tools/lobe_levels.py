"""Lobe levels: the residual prefiltered with the exact lobe per (mu_o, orientation), measured.

    nice .venv/bin/python tools/lobe_levels.py --rough 0.2 --hdris forest,courtyard \
        --heights 64,128 --orients 8,16 --mu-nodes 4,6

The residual's fitted lookups (rung 5) read levels prefiltered with an isotropic kernel at
n = v = R. At rough 0.2 their error sits at grazing angles ("What limits rough 0.2" in
docs/beyond_split_sum.md), where the lobe is about twice as long in the plane of incidence as
across it. A lobe level stores, per equirect texel T (height H, width 2 H), per orientation psi_j
(J nodes over 2 pi) and per mu node mu_k, the residual's lobe average

    A(T, psi_j, mu_k) = int L(l) f(v, l) (n.l) dl / int f(v, l) (n.l) dl   (F = 1),

with n = mu_k T + sqrt(1 - mu_k^2) u, v = 2 mu_k n - T, u = cos psi_j e_up(T) + sin psi_j
e_east(T) (the texel's own equirect frame): the exact lobe whose mirror direction is T and whose
plane of incidence leaves T towards u. A pixel with mirror direction R, normal n and mu_o reads
psi = atan2(u.e_east(R), u.e_up(R)) of u = the direction from R towards n, and blends the
2 x 2 x 2 neighbours (bilinear in the texels, linear in psi, linear in mu_o, clamped at the end
nodes) times E(mu_o): what a node group reading such an atlas would compute. This tool
evaluates exactly those lookups (each texel's value from k x k stratified visible-normal
samples of the full-resolution residual, as probe_reference.single_scatter) without baking the
whole atlas, and prints the single-scatter relL2 / MRE of the residual on the 32 px probe
against its exact single scatter, beside the shipped residual table (rung 5's lookups) and an
oracle: the lobe average at each pixel's own (R, psi, mu_o), which is exact but for sampling
noise (the figures' noise floor).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import ggx  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import equirect  # noqa: E402
from tools.row_capacity import figures, residual_case  # noqa: E402

Z = np.array([0.0, 0.0, 1.0])


def east_up(d):
    """The equirect frame at unit directions d (..., 3): e_east (increasing azimuth), e_up
    (towards +Z along the meridian); at the poles e_east = +Y."""
    east = np.stack([-d[..., 1], d[..., 0], np.zeros_like(d[..., 0])], -1)
    norm = np.linalg.norm(east, axis=-1, keepdims=True)
    east = np.where(norm > 1e-12, east / np.maximum(norm, 1e-12), [0.0, 1.0, 0.0])
    return east, np.cross(d, east)


def reference_sources(env, alpha):
    """env as probe_reference.single_scatter sums it at alpha >= ALPHA_TEXEL_SUM: the hot
    texels' quadrature and the residual's texels area-downsampled to residual_height(alpha),
    as one set of (directions (S, 3), solid angles (S,), radiance (S, 3)), and the solid angles
    and directions of every texel of that grid (for the lobe's own integral, E)."""
    if alpha < pr.ALPHA_TEXEL_SUM:
        raise SystemExit(f"alpha {alpha:g} < ALPHA_TEXEL_SUM: the reference samples there")
    _, (q_dirs, q_w, q_l), (t_dirs, t_w, t_l) = pr.decompose(env, alpha)
    height = pr.residual_height(alpha)
    all_dirs = equirect.directions(height, 2 * height).reshape(-1, 3)
    all_w = equirect.solid_angles(height, 2 * height).reshape(-1)
    return (
        np.concatenate([q_dirs, t_dirs]),
        np.concatenate([q_w, t_w]),
        np.concatenate([q_l, t_l]),
        all_dirs,
        all_w,
    )


def _f_mu(n, v, m, dirs, alpha):
    """f(v, l) (n.l)+ (F = 1) at directions dirs (S, 3) for frames n, v (E, 3), mu_o m (E,)."""
    mi = n @ dirs.T
    vl = v @ dirs.T
    nh = (m[:, None] + mi) / np.sqrt(np.maximum(2.0 + 2.0 * vl, 1e-300))
    f = ggx.ndf(nh, alpha) * ggx.smith_g2(m[:, None], np.maximum(mi, ggx.MU_MIN), alpha)
    return np.where(mi > 0.0, f / (4.0 * m[:, None]), 0.0)


def lobe_average(sources, refl, u, mu, alpha, chunk=16):
    """Lobe average (F = 1) for mirror directions refl (N, 3), plane-of-incidence tangents u
    (N, 3) (unit, perpendicular to refl, towards n) and mu_o (N,): sum f (n.l) L dOmega over
    the reference's sources (reference_sources, the same sum probe_reference.single_scatter
    makes) divided by the same sum over every texel of its grid with L = 1 (the lobe's E)."""
    dirs, w, rad, all_dirs, all_w = sources
    out = np.zeros((len(refl), 3))
    for s in range(0, len(refl), chunk):
        sl = slice(s, min(s + chunk, len(refl)))
        m = np.clip(mu[sl], 1e-4, 1.0)
        n = m[:, None] * refl[sl] + np.sqrt(1.0 - m * m)[:, None] * u[sl]
        v = 2.0 * m[:, None] * n - refl[sl]
        total = (_f_mu(n, v, m, dirs, alpha) * w) @ rad
        albedo = _f_mu(n, v, m, all_dirs, alpha) @ all_w
        out[sl] = total / np.maximum(albedo, 1e-300)[:, None]
    return out


def texel_neighbours(refl, height):
    """Bilinear neighbours of directions refl (P, 3) in an equirect map of height H, width 2 H:
    (flat indices (P, 4), weights (P, 4), texel directions (H * 2 H, 3)), sample_bilinear's
    convention (wraps in u, clamps in v)."""
    width = 2 * height
    u, v = equirect.direction_to_uv(refl)
    x, y = u * width - 0.5, np.clip((1.0 - v) * height - 0.5, 0.0, height - 1.0)
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    i0 = np.mod(x0.astype(np.int64), width)
    i1 = np.mod(i0 + 1, width)
    j0 = y0.astype(np.int64)
    j1 = np.minimum(j0 + 1, height - 1)
    idx = np.stack([j0 * width + i0, j0 * width + i1, j1 * width + i0, j1 * width + i1], -1)
    wts = np.stack([(1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy], -1)
    return idx, wts, equirect.directions(height, width).reshape(-1, 3)


def node_weights(x, nodes):
    """Linear interpolation weights over sorted nodes, clamped at the ends: (idx (P, 2), w)."""
    x = np.clip(x, nodes[0], nodes[-1])
    i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
    f = (x - nodes[i]) / (nodes[i + 1] - nodes[i])
    return np.stack([i, i + 1], -1), np.stack([1 - f, f], -1)


def mu_node_set(spec):
    """mu nodes: "6" = 6 nodes uniform in theta_o over [0, acos(MU_LO)], descending in theta,
    returned ascending in mu_o (dense where the lobe changes fastest, towards grazing)."""
    count = int(spec)
    theta = np.linspace(0.0, np.arccos(MU_LO), count)
    return np.sort(np.cos(theta))


#: The lowest mu node: the probe's metric pixels reach mu_o ~ 0.17 at 32 px.
MU_LO = 0.15


def lobe_level_estimate(case, sources, alpha, height, orients, mu_nodes):
    """What a node group reading lobe levels (height, orients, mu_nodes) gives on the probe:
    the residual's single scatter (P, 3), and the number of distinct texel values it read."""
    normals, mu = case.normals, case.mu
    refl = 2.0 * mu[:, None] * normals - pr.VIEW
    refl /= np.linalg.norm(refl, axis=-1, keepdims=True)
    toward_n = normals - mu[:, None] * refl
    toward_n /= np.maximum(np.linalg.norm(toward_n, axis=-1, keepdims=True), 1e-12)
    east, up = east_up(refl)
    psi = np.mod(np.arctan2(np.sum(toward_n * east, -1), np.sum(toward_n * up, -1)), 2 * np.pi)
    step = 2.0 * np.pi / orients
    j0 = np.floor(psi / step).astype(np.int64) % orients
    fj = psi / step - np.floor(psi / step)
    o_idx, o_w = np.stack([j0, (j0 + 1) % orients], -1), np.stack([1 - fj, fj], -1)
    m_idx, m_w = node_weights(mu, mu_nodes)
    t_idx, t_w, t_dirs = texel_neighbours(refl, height)
    # every (texel, orientation, mu node) the pixels read: (P, 4, 2, 2)
    keys = (
        t_idx[:, :, None, None] * orients + o_idx[:, None, :, None]
    ) * len(mu_nodes) + m_idx[:, None, None, :]
    weights = t_w[:, :, None, None] * o_w[:, None, :, None] * m_w[:, None, None, :]
    uniq, inverse = np.unique(keys.ravel(), return_inverse=True)
    texel, rest = np.divmod(uniq, orients * len(mu_nodes))
    orient, node = np.divmod(rest, len(mu_nodes))
    d = t_dirs[texel]
    e_east, e_up = east_up(d)
    ang = orient * step
    u = np.cos(ang)[:, None] * e_up + np.sin(ang)[:, None] * e_east
    values = lobe_average(sources, d, u, mu_nodes[node], alpha)
    per = values[inverse].reshape(keys.shape + (3,))
    est = np.einsum("pabc,pabcx->px", weights, per)
    return est * case.e, len(uniq)


def oracle(case, sources, alpha):
    """The lobe average at each pixel's own (R, psi, mu_o), times E: the reference's own sum
    but for E (the model's tabulated E against the sum's), so the check of this tool."""
    normals, mu = case.normals, case.mu
    refl = 2.0 * mu[:, None] * normals - pr.VIEW
    refl /= np.linalg.norm(refl, axis=-1, keepdims=True)
    toward_n = normals - mu[:, None] * refl
    toward_n /= np.maximum(np.linalg.norm(toward_n, axis=-1, keepdims=True), 1e-12)
    return lobe_average(sources, refl, toward_n, mu, alpha) * case.e


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rough", type=float, default=0.2)
    ap.add_argument("--hdris", default="forest,courtyard")
    ap.add_argument("--heights", default="64,128", help="lobe levels' equirect heights")
    ap.add_argument("--orients", default="8,16", help="orientation nodes over 2 pi")
    ap.add_argument("--mu-nodes", default="4,6", help="mu node counts (uniform in theta_o)")
    args = ap.parse_args()
    alpha = max(float(ggx.alpha_from_rough(args.rough)), ggx.ALPHA_EVAL_MIN)
    for name in args.hdris.split(","):
        case = residual_case(args.rough, name)
        sources = reference_sources(case.residual, alpha)
        print(f"{name} rough {args.rough:g}: shipped residual table {figures(case, case.table)}")
        t0 = time.time()
        print(
            f"{name}: oracle (each pixel's own lobe) "
            f"{figures(case, oracle(case, sources, alpha))} ({time.time() - t0:.0f} s)",
            flush=True,
        )
        for height in (int(x) for x in args.heights.split(",")):
            for orients in (int(x) for x in args.orients.split(",")):
                for spec in args.mu_nodes.split(","):
                    t0 = time.time()
                    nodes = mu_node_set(spec)
                    est, count = lobe_level_estimate(
                        case, sources, alpha, height, orients, nodes
                    )
                    print(
                        f"{name}: lobe levels H {height}, J {orients}, mu nodes {spec}: "
                        f"{figures(case, est)} ({count} texel values, {time.time() - t0:.0f} s)",
                        flush=True,
                    )


if __name__ == "__main__":
    main()
