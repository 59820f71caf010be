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
source row): H x J x M kernels, not H x 2H x J x M. Orientation J - j's kernel is j's mirrored
in the row's meridian plane, so J / 2 + 1 of the J are evaluated. Near: with near =
(near_height, band) the source rows within band of the output row's latitude are summed at
near_height instead (their sub-rows), where the lobe's peak needs texels finer than the row's.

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
from types import SimpleNamespace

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


def _tangent(n, v, m):
    """Unit tangent t along v's part perpendicular to n (any tangent where v = n): (E, 3)."""
    t = v - m[:, None] * n
    norm = np.linalg.norm(t, axis=-1, keepdims=True)
    axis = np.where(np.abs(n[:, 2:]) < 0.9, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0])
    other = np.cross(axis, n)
    other /= np.linalg.norm(other, axis=-1, keepdims=True)
    return np.where(norm > 1e-9, t / np.maximum(norm, 1e-300), other)


def f_cos(n, v, mu, dirs, alpha, fresnel=None):
    """f(v, l) (n.l)+ (sr^-1) at directions dirs (S, 3) for frames n, v (E, 3) and mu_o (E,):
    (E, S) float32; F = 1, or fresnel(c) of c = v.h (f_cos_sets)."""
    return f_cos_sets(n, v, mu, dirs, alpha, (fresnel,))[0]


def f_cos_sets(n, v, mu, dirs, alpha, fresnels=(None,)):
    """f_cos for each F(c) of `fresnels` (None: F = 1), the GGX part evaluated once: a list of
    (E, S) float32.

    Evaluated in float32 in each n's frame (t along v's tangential part, b, n), where
    v = (sqrt(1 - mu_o^2), 0, mu_o) and h = v + l unnormalised: D = a2 |h|^4 / (pi (a2 h_z^2 +
    h_x^2 + h_y^2)^2) and Lambda(l) from tan^2 = (l_x^2 + l_y^2) / l_z^2 add only
    positive terms, so float32 keeps ~1e-6 relative (the textbook 1 - (n.h)^2 in float32 loses
    1e-3 at the peak at rough 0.2), and c from |v - l|^2 keeps 1 - c where the grazing lobe's
    Fresnel vanishes; test_lobe_levels checks it against ggx.brdf_single."""
    m = np.clip(np.asarray(mu, np.float64), 1e-4, 1.0)
    n = np.asarray(n, np.float64)
    t = _tangent(n, np.asarray(v, np.float64), m)
    frame = np.stack([t, np.cross(n, t), n], 1).astype(np.float32)  # (E, 3 axes, 3)
    d32 = np.asarray(dirs, np.float32)
    x, y, z = (frame[:, a] @ d32.T for a in range(3))
    vx = np.sqrt(1.0 - m * m).astype(np.float32)[:, None]
    mz = m.astype(np.float32)[:, None]
    hx = x + vx
    hz = z + mz
    side2 = hx * hx + y * y
    h2 = side2 + hz * hz
    a2 = np.float32(max(float(alpha), ggx.ALPHA_EVAL_MIN) ** 2)
    denom = np.maximum(a2 * hz * hz + side2, np.float32(1e-30))
    d = a2 * h2 * h2 / (np.float32(np.pi) * denom * denom)
    zc = np.maximum(z, np.float32(ggx.MU_MIN))
    xl = a2 * (x * x + y * y) / (zc * zc)
    lam_i = xl / (2.0 * (1.0 + np.sqrt(1.0 + xl)))
    lam_o = ggx.smith_lambda(m, np.sqrt(a2)).astype(np.float32)[:, None]
    f = np.where(z > 0.0, d / ((1.0 + lam_o + lam_i) * (4.0 * mz)), np.float32(0.0))
    out, c = [], None
    for fresnel in fresnels:
        if fresnel is None:
            out.append(f)
            continue
        if c is None:  # c^2 = 1 - |v - l|^2 / 4: 1 - c keeps its digits near c = 1
            q = (x - vx) ** 2 + y * y + (z - mz) ** 2
            c = np.sqrt(np.clip(1.0 - 0.25 * q.astype(np.float64), 0.0, 1.0))
        out.append(f * np.asarray(fresnel(c), np.float32))
    return out


@dataclasses.dataclass
class LobeLevels:
    """values (M, J, H, 2 H, 3) float32: the lobe averages A; rough the material roughness
    (alpha = rough^2); mu (M,) the mu nodes; source_height the height L was summed at;
    near (near_height, band radians) or None: the source rows within band of the texel's latitude
    were summed at near_height instead (Near)."""

    values: np.ndarray
    rough: float
    mu: np.ndarray
    source_height: int
    near: tuple | None = None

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
        equirect.row_latitudes(h),
        equirect.row_solid_angles(h, w),
    )


def _tier_rows(lat, source_height, near):
    """The source rows each height sums for a texel at latitude lat: [(height, row mask)], the
    rows of source_height outside near's band and, with near = (near_height, band), the
    near_height rows inside it (each source row's sub-rows: the two sets tile the sphere)."""
    far_lat = equirect.row_latitudes(source_height)
    if near is None:
        return [(int(source_height), np.ones(len(far_lat), bool))]
    near_height, band = int(near[0]), float(near[1])
    inside = np.abs(far_lat - lat) < band
    return [
        (int(source_height), ~inside),
        (near_height, np.repeat(inside, near_height // len(far_lat))),
    ]


def _check_near(near, source_height, env_height):
    if near is None:
        return None
    near_height, band = int(near[0]), float(near[1])
    if near_height % int(source_height) or near_height <= source_height or env_height % near_height:
        raise ValueError(
            f"near height {near_height} must be a multiple of source_height {source_height} "
            f"above it that divides the environment's height {env_height}"
        )
    if not band >= 0.0:
        raise ValueError(f"near band must be >= 0 radians, got {band}")
    return (near_height, band)


def bake(env, rough, height=128, orients=16, mu=None, source_height=256, fresnel=None, near=None):
    """Lobe levels of env (H0, W0, 3 linear radiance, finite, >= 0) at roughness `rough`:
    LobeLevels of `height` (power of two dividing source_height), `orients` orientation nodes and
    the mu nodes `mu` (default mu_nodes(8)); the sums run over env area-downsampled to
    source_height (probe_reference.residual_height(alpha) is the reference's own), and with
    near = (near_height, band) over env at near_height within band radians of each texel's
    latitude. fresnel: F(c) weighting the lobe (f_cos; lookup_mix.grazing_excess gives the
    grazing lobe's levels)."""
    return bake_sets(env, rough, height, orients, mu, source_height, (fresnel,), near)[0]


def bake_sets(
    env, rough, height=128, orients=16, mu=None, source_height=256, fresnels=(None,), near=None
):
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
    near = _check_near(near, source_height, env.shape[0])
    width = 2 * height
    grids = {}
    for h in (source_height,) + (() if near is None else (near[0],)):
        rad, dirs, _, omega = source_grid(env, h)
        ws = rad.shape[1]
        if ws % width:
            raise ValueError(f"lobe level width {width} must divide the source width {ws}")
        step = ws // width
        grids[int(h)] = SimpleNamespace(
            spectrum=np.fft.rfft(rad, axis=1),  # (hs, F, 3)
            dirs=dirs.astype(np.float32),
            weights=omega.astype(np.float32),
            ws=ws,
            step=step,
            # psi -> -psi is the mirror in the meridian plane of the row's first texel, which
            # maps the source columns m -> (step - 1 - m) mod ws onto each other: orientation
            # J - j's kernel is j's with its columns so flipped, conj(K) e^(-2 pi i f s / ws).
            turn=np.exp(2j * np.pi * np.arange(ws // 2 + 1) * (step - 1) / ws),
        )
    lat = equirect.row_latitudes(height)
    az0 = equirect.column_azimuths(width)[0]
    outs = [np.empty((len(mu), orients, height, width, 3), np.float32) for _ in fresnels]
    evaluated = orients // 2 + 1
    mirrored = np.arange(1, orients - evaluated + 1)[::-1]  # j whose J - j is not evaluated
    psi = 2.0 * np.pi * np.arange(evaluated) / orients
    for i in range(height):
        t = np.array([np.cos(lat[i]) * np.cos(az0), np.cos(lat[i]) * np.sin(az0), np.sin(lat[i])])
        east, up = east_up(t)
        u = np.cos(psi)[:, None] * up + np.sin(psi)[:, None] * east  # (J', 3)
        uu = np.repeat(u, len(mu), axis=0)
        mm = np.tile(mu, evaluated)
        n, v = frame_at(np.broadcast_to(t, uu.shape), uu, mm)
        sums = [np.zeros((orients, len(mu), width, 3)) for _ in fresnels]
        albedos = [np.zeros((orients, len(mu))) for _ in fresnels]
        for h, rows in _tier_rows(lat[i], source_height, near):
            if not rows.any():
                continue
            g = grids[h]
            dirs = g.dirs[rows].reshape(-1, 3)
            kernels = f_cos_sets(n, v, mm, dirs, alpha, fresnels)
            for total, albedo, k in zip(sums, albedos, kernels, strict=True):
                k = (k * np.repeat(g.weights[rows], g.ws)[None, :]).reshape(-1, rows.sum(), g.ws)
                a_half = k.sum(axis=(1, 2), dtype=np.float64).reshape(evaluated, len(mu))
                albedo += np.concatenate([a_half, a_half[mirrored]], axis=0)
                k_hat = np.conj(np.fft.rfft(k, axis=2)).reshape(evaluated, len(mu), k.shape[1], -1)
                k_hat = np.concatenate([k_hat, np.conj(k_hat[mirrored]) * g.turn], axis=0)
                # row value at azimuth shift c: sum_rows sum_m k[m] L[m + c] (cross-correlation)
                prod = np.einsum("jmrf,rfc->jmfc", k_hat, g.spectrum[rows], optimize=True)
                total += np.fft.irfft(prod, n=g.ws, axis=2)[:, :, :: g.step]  # (J, M, width, 3)
        for out, total, albedo in zip(outs, sums, albedos, strict=True):
            row = total / np.maximum(albedo, 1e-300)[:, :, None, None]
            out[:, :, i] = row.transpose(1, 0, 2, 3)
    return [LobeLevels(out, float(rough), mu, int(source_height), near) for out in outs]


def direct(env, rough, refl, u, mu, source_height=256, fresnel=None, near=None):
    """The lobe average at arbitrary (refl, u, mu_o) (N,) by the direct sum over the source
    grid (and near's rows within its band of refl's latitude): bake's definition, for tests and
    for a point's own lobe."""
    alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
    env = np.asarray(env)
    near = _check_near(near, source_height, env.shape[0])
    refl = np.asarray(refl, np.float64)
    lat = np.arcsin(np.clip(refl[:, 2], -1.0, 1.0))
    out = np.empty((len(refl), 3))
    for s in range(0, len(refl), 16):
        sl = slice(s, min(s + 16, len(refl)))
        n, v = frame_at(refl[sl], u[sl], mu[sl])
        num, den = 0.0, 0.0
        heights = (source_height,) + (() if near is None else (near[0],))
        for tier, h in enumerate(heights):
            rad, dirs, _, omega = source_grid(env, h)
            mask = np.stack([_tier_rows(x, source_height, near)[tier][1] for x in lat[sl]])
            w = (mask * omega[None, :]).repeat(rad.shape[1], axis=1)  # (E, h * 2 h)
            k = f_cos(n, v, mu[sl], dirs.reshape(-1, 3), alpha, fresnel) * w
            num = num + k @ rad.reshape(-1, 3)
            den = den + k.sum(-1)
        out[sl] = num / np.maximum(den, 1e-300)[:, None]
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
