"""Lobe levels: an environment prefiltered with the exact single-scatter lobe per (mu_o, psi).

The fitted rungs read levels prefiltered with an isotropic kernel at n = v = R; at grazing
angles the exact lobe is longer in the plane of incidence than across it, and rough 0.2's
residual error sits there (docs/beyond_split_sum.md, "What limits rough 0.2"). A lobe level
stores, per equirect texel T (height H, width 2 H, as env.equirect), per orientation node
psi_j = 2 pi j / J and per mu node mu_k, the lobe average (F = 1)

    A(T, psi_j, mu_k) = sum_l L(l) f(v, l) (n.l)+ dOmega_l / sum_l f(v, l) (n.l)+ dOmega_l,
    n = mu_k T + sqrt(1 - mu_k^2) u,   v = 2 mu_k n - T,
    u = cos psi_j e_up(T) + sin psi_j e_east(T),

f the GGX single-scatter BRDF with Heitz's height-correlated G2 (ggx.brdf_single, F = 1), the
sums over the texels of L area-downsampled to `source_height`: the exact lobe whose mirror
direction is T and whose plane of incidence leaves T towards u (e_up, e_east: east_up).

Bake: a turn about +Z maps the texels of a row onto each other and keeps e_up and e_east, so
for each output row, orientation and mu node one kernel over the source grid (centred on the
row's first texel) gives the whole row by circular cross-correlation in azimuth (an FFT per
source row): H x J x M kernels, not H x 2H x J x M.

Read (`sample`): a point with mirror direction R, normal n and mu_o = n.v reads psi of the
direction from R towards n in R's own frame, and blends the 4 x 2 x 2 neighbours (bilinear in
the texels as env.equirect.sample_bilinear, linear in psi over the J nodes, linear in
theta_o = acos(mu_o) over the mu nodes, clamped at the end nodes): what a node group reading
the levels as an atlas of M x J tiles would compute. Times E_F(mu_o) it is the single scatter
(the lobe's Fresnel taken at its mean, as rungs 1-3 do); levels baked with the grazing lobe's
Fresnel (bake's fresnel) give the Fresnel split of rungs 4-5 instead.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import ggx
from . import equirect

#: The lowest mu node: below it a point reads the node's levels (the probe's metric pixels reach
#: mu_o ~ 0.17 at 32 px).
MU_LO = 0.15


def east_up(d):
    """The equirect frame at unit directions d (..., 3): e_east (increasing azimuth), e_up
    (towards +Z along the meridian), both unit; at the poles e_east = +Y."""
    d = np.asarray(d, np.float64)
    east = np.stack([-d[..., 1], d[..., 0], np.zeros_like(d[..., 0])], -1)
    norm = np.linalg.norm(east, axis=-1, keepdims=True)
    east = np.where(norm > 1e-12, east / np.maximum(norm, 1e-12), [0.0, 1.0, 0.0])
    return east, np.cross(d, east)


def mu_nodes(count, mu_lo=MU_LO):
    """`count` mu nodes uniform in theta_o over [0, acos(mu_lo)], ascending in mu_o (denser
    towards grazing, where the lobe changes fastest)."""
    if count < 2:
        raise ValueError(f"lobe levels need at least 2 mu nodes, got {count}")
    return np.sort(np.cos(np.linspace(0.0, np.arccos(mu_lo), int(count))))


def frame_at(refl, u, mu):
    """Normal n and view v of the lobe with mirror direction refl, plane-of-incidence tangent u
    (towards n, perpendicular to refl) and mu_o: (n, v), (..., 3) each."""
    m = np.clip(mu, 1e-4, 1.0)[..., None]
    n = m * refl + np.sqrt(1.0 - m * m) * u
    return n, 2.0 * m * n - refl


def f_cos(n, v, mu, dirs, alpha, fresnel=None):
    """f(v, l) (n.l)+ (sr^-1) at directions dirs (S, 3) for frames n, v (E, 3) and mu_o (E,):
    (E, S); F = 1, or fresnel(c) of c = v.h = sqrt((1 + v.l) / 2). n.h = (n.v + n.l) / |v + l|."""
    m = np.clip(mu, 1e-4, 1.0)
    mi = n @ dirs.T
    vl = v @ dirs.T
    nh = (m[:, None] + mi) / np.sqrt(np.maximum(2.0 + 2.0 * vl, 1e-300))
    f = ggx.ndf(nh, alpha) * ggx.smith_g2(m[:, None], np.maximum(mi, ggx.MU_MIN), alpha)
    if fresnel is not None:
        f = f * fresnel(half_cos(vl))
    return np.where(mi > 0.0, f / (4.0 * m[:, None]), 0.0)


def half_cos(vl):
    """c = v.h = sqrt((1 + v.l) / 2) of the half vector h of v and l, from v.l."""
    return np.sqrt(np.clip(0.5 + 0.5 * vl, 0.0, 1.0))


@dataclasses.dataclass
class LobeLevels:
    """values (M, J, H, 2 H, 3) float32: the lobe averages A; rough the material roughness
    (alpha = rough^2); mu (M,) the mu nodes; source_height the height L was summed at."""

    values: np.ndarray
    rough: float
    mu: np.ndarray
    source_height: int

    @property
    def orients(self):
        return self.values.shape[1]

    @property
    def height(self):
        return self.values.shape[2]

    @property
    def nbytes_half(self):
        """Size as an RGB half-float atlas, bytes."""
        return int(np.prod(self.values.shape)) * 2


def source_grid(env, source_height):
    """env area-downsampled to source_height: (radiance (H', 2 H', 3) float64, directions
    (H', 2 H', 3), solid angles (H',))."""
    env = np.asarray(env, np.float32)[..., :3]
    factor = env.shape[0] // int(source_height)
    if factor < 1 or env.shape[0] % int(source_height):
        raise ValueError(
            f"source_height {source_height} must divide the environment's height {env.shape[0]}"
        )
    small = equirect.area_downsample(env, factor) if factor > 1 else env
    h, w = small.shape[:2]
    return (
        small.astype(np.float64),
        equirect.directions(h, w),
        equirect.row_solid_angles(h, w),
    )


def bake(env, rough, height=128, orients=16, mu=None, source_height=256, fresnel=None):
    """Lobe levels of env (H0, W0, 3 linear radiance, finite, >= 0) at roughness `rough`:
    LobeLevels of `height` (power of two dividing source_height), `orients` orientation nodes and
    the mu nodes `mu` (default mu_nodes(8)); the sums run over env area-downsampled to
    source_height (probe_reference.residual_height(alpha) is the reference's own). fresnel:
    F(c) weighting the lobe (f_cos; lookup_mix.grazing_excess gives the grazing lobe's levels)."""
    return bake_sets(env, rough, height, orients, mu, source_height, (fresnel,))[0]


def bake_sets(env, rough, height=128, orients=16, mu=None, source_height=256, fresnels=(None,)):
    """bake for each F(c) of `fresnels` (None: F = 1) in one pass over the kernels: a list of
    LobeLevels (the plain and the grazing lobe's levels cost about one bake)."""
    height, orients = int(height), int(orients)
    env = np.asarray(env)
    if not np.all(np.isfinite(env[..., :3])):
        raise ValueError("lobe levels need a finite environment (env/hdri.prepare cleans one)")
    if np.any(env[..., :3] < 0):
        raise ValueError("lobe levels need a non-negative environment (env/hdri.prepare)")
    mu = mu_nodes(8) if mu is None else np.asarray(mu, np.float64)
    alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
    rad, dirs, omega = source_grid(env, source_height)
    hs, ws = rad.shape[:2]
    width = 2 * height
    if ws % width:
        raise ValueError(f"lobe level width {width} must divide the source width {ws}")
    step = ws // width
    spectrum = np.fft.rfft(rad, axis=1)  # (hs, F, 3)
    flat_dirs = dirs.reshape(-1, 3)
    lat = equirect.row_latitudes(height)
    az0 = equirect.column_azimuths(width)[0]
    outs = [np.empty((len(mu), orients, height, width, 3), np.float32) for _ in fresnels]
    psi = 2.0 * np.pi * np.arange(orients) / orients
    for i in range(height):
        t = np.array([np.cos(lat[i]) * np.cos(az0), np.cos(lat[i]) * np.sin(az0), np.sin(lat[i])])
        east, up = east_up(t)
        u = np.cos(psi)[:, None] * up + np.sin(psi)[:, None] * east  # (J, 3)
        uu = np.repeat(u, len(mu), axis=0)
        mm = np.tile(mu, orients)
        n, v = frame_at(np.broadcast_to(t, uu.shape), uu, mm)
        base = f_cos(n, v, mm, flat_dirs, alpha) * np.repeat(omega, ws)[None, :]
        c = None
        for out, fresnel in zip(outs, fresnels, strict=True):
            k = base
            if fresnel is not None:
                if c is None:
                    c = half_cos(v @ flat_dirs.T)
                k = base * fresnel(c)
            k = k.reshape(-1, hs, ws)
            albedo = k.sum(axis=(1, 2))
            k_hat = np.conj(np.fft.rfft(k, axis=2))  # (JM, hs, F)
            # row value at azimuth shift c: sum_rows sum_m k[m] L[m + c] (cross-correlation)
            prod = np.einsum("arf,rfc->afc", k_hat, spectrum, optimize=True)
            row = np.fft.irfft(prod, n=ws, axis=1)[:, ::step]  # (JM, width, 3)
            row /= np.maximum(albedo, 1e-300)[:, None, None]
            out[:, :, i] = row.reshape(orients, len(mu), width, 3).transpose(1, 0, 2, 3)
    return [LobeLevels(out, float(rough), mu, int(source_height)) for out in outs]


def direct(env, rough, refl, u, mu, source_height=256, fresnel=None):
    """The lobe average at arbitrary (refl, u, mu_o) (N,) by the direct sum over the source
    grid: bake's definition, for tests and for a point's own lobe."""
    alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
    rad, dirs, omega = source_grid(env, source_height)
    flat_dirs = dirs.reshape(-1, 3)
    w = np.repeat(omega, rad.shape[1])
    flat = rad.reshape(-1, 3)
    out = np.empty((len(refl), 3))
    for s in range(0, len(refl), 16):
        sl = slice(s, min(s + 16, len(refl)))
        n, v = frame_at(refl[sl], u[sl], mu[sl])
        k = f_cos(n, v, mu[sl], flat_dirs, alpha, fresnel) * w
        out[sl] = (k @ flat) / np.maximum(k.sum(-1), 1e-300)[:, None]
    return out


def orientation(refl, n):
    """psi in [0, 2 pi) of the direction from refl towards n in refl's (e_up, e_east) frame,
    and that unit direction u: (psi (P,), u (P, 3))."""
    u = n - np.sum(n * refl, -1, keepdims=True) * refl
    u /= np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-12)
    east, up = east_up(refl)
    return np.mod(np.arctan2(np.sum(u * east, -1), np.sum(u * up, -1)), 2.0 * np.pi), u


def _mu_weights(mu, nodes):
    """Indices (P, 2) into the ascending mu nodes and weights linear in theta_o = acos(mu_o)
    between them, clamped at the end nodes (with nodes uniform in theta_o, mu_nodes, a node
    group's t = theta_o / step)."""
    theta = np.arccos(np.clip(mu, nodes[0], nodes[-1]))
    node_theta = np.arccos(np.clip(nodes, -1.0, 1.0))[::-1]  # ascending in theta
    i = np.clip(np.searchsorted(node_theta, theta, side="right") - 1, 0, len(nodes) - 2)
    f = (theta - node_theta[i]) / (node_theta[i + 1] - node_theta[i])
    top = len(nodes) - 1
    return np.stack([top - i, top - i - 1], -1), np.stack([1.0 - f, f], -1)


def sample(levels, n, v):
    """The lobe average read from `levels` at points with unit normals n and views v (P, 3):
    (P, 3) float64 (module docstring, "Read")."""
    n = np.asarray(n, np.float64)
    v = np.asarray(v, np.float64)
    mu = np.clip(np.sum(n * v, -1), 0.0, 1.0)
    refl = 2.0 * mu[:, None] * n - v
    refl /= np.maximum(np.linalg.norm(refl, axis=-1, keepdims=True), 1e-300)
    psi, _ = orientation(refl, n)
    j_count = levels.orients
    x = psi / (2.0 * np.pi / j_count)
    j0 = np.floor(x).astype(np.int64) % j_count
    fj = x - np.floor(x)
    m_idx, m_w = _mu_weights(mu, levels.mu)
    out = np.zeros((len(n), 3))
    for a, wa in ((j0, 1.0 - fj), ((j0 + 1) % j_count, fj)):
        for b in range(2):
            k = m_idx[:, b]
            w = wa * m_w[:, b]
            for kk in np.unique(k):
                for jj in np.unique(a[k == kk]):
                    sel = (k == kk) & (a == jj)
                    out[sel] += w[sel, None] * equirect.sample_bilinear(
                        levels.values[kk, jj], refl[sel]
                    )
    return out
