"""Ground truth for the standard probe: the exact Imageworks model under an environment.

The standard probe (issue 4): a unit sphere at the origin seen by an orthographic camera at
(0, -5, 0) looking along +Y, Z up, ortho scale 2, so pixel (row j from the top, column i) of an
N x N image looks at x = -1 + (i + 0.5) 2 / N, z = 1 - (j + 0.5) 2 / N, and hits the sphere at
n = (x, -sqrt(1 - x^2 - z^2), z) with view direction wo = (0, -1, 0).

Per pixel, the outgoing radiance L(wo) = int L_env(wi) f(wo, wi) mu_i dwi of the full model
(model.Lobes: single + multiple + diffuse) is computed as
  * single scattering: a stratified product grid of visible-normal samples (Heitz 2018), one
    Cranley-Patterson rotation per pixel from a seeded generator, over the environment with its
    hot texels (> 50 x the mean luminance: suns, lamps) removed; the hot texels' share of the
    bilinearly interpolated environment is integrated by Gauss-Legendre quadrature over each
    texel's footprint (exact decomposition, since bilinear interpolation is linear in the texels);
  * multiple scattering and diffuse: both lobes depend on directions only through mu_o and mu_i,
    so their integrals are exact sums over the texels of the environment (area-downsampled to
    `zonal_height`, the lobes being as wide as a cosine lobe, with the hot texels' excess over
    the clamp at full resolution: zonal_sources), weighted by exact solid angles.
`split_sum_floor` renders the split-sum approximation itself with exact ingredients (Karis 2013
prefilter with n = v = R at the pixel's own R, evaluated by GGX sampling, times the exact E_F),
which is the floor of any table-based implementation of the talk's method.

Metrics (issue 4), over the sphere's pixels without the outermost ring:
    rel_l2 = ||a - b|| / ||b||,   mre = mean |a - b| / (|b| + 1e-3 mean(b)).
"""

from __future__ import annotations

import numpy as np

from . import ggx
from . import kulla_conty as kc
from .env import equirect
from .env.luma import LUMA
from .fresnel import fresnel_artistic
from .model import Lobes
from .quadrature import gauss_legendre, seeded_rng

VIEW = np.array([0.0, -1.0, 0.0])


def probe_pixels(size):
    """Normals of the probe's sphere pixels: (normals (P, 3), rows, cols, metric_mask (P,)).

    metric_mask leaves out the outermost ring: pixels with a 4-neighbour off the sphere.
    """
    c = -1.0 + (np.arange(size) + 0.5) * 2.0 / size
    x, z = np.meshgrid(c, -c, indexing="xy")  # row j -> z = 1 - (j + 0.5) 2 / N
    rho2 = x * x + z * z
    inside = rho2 < 1.0
    pad = np.pad(inside, 1, constant_values=False)
    interior = inside & pad[:-2, 1:-1] & pad[2:, 1:-1] & pad[1:-1, :-2] & pad[1:-1, 2:]
    rows, cols = np.nonzero(inside)
    y = -np.sqrt(np.maximum(0.0, 1.0 - rho2[rows, cols]))
    normals = np.stack([x[rows, cols], y, z[rows, cols]], -1)
    return normals, rows, cols, interior[rows, cols]


def local_frames(normals, wo=VIEW):
    """Tangent t (towards wo in the tangent plane), bitangent b = n x t, per normal."""
    mu_o = normals @ wo
    t = wo[None, :] - mu_o[:, None] * normals
    tl = np.linalg.norm(t, axis=-1, keepdims=True)
    fallback = np.cross(normals, [0.0, 0.0, 1.0])
    fallback /= np.maximum(np.linalg.norm(fallback, axis=-1, keepdims=True), 1e-300)
    t = np.where(tl > 1e-9, t / np.maximum(tl, 1e-300), fallback)
    return t, np.cross(normals, t), np.clip(mu_o, 0.0, 1.0)


def _image(values, rows, cols, size):
    out = np.zeros((size, size, values.shape[-1]), np.float32)
    out[rows, cols] = values
    return out


def _stratified(k, p, rng):
    """k x k stratified points in [0, 1)^2, rotated per pixel: (p, k*k) each."""
    i = (np.arange(k) + 0.5) / k
    u1, u2 = (a.ravel() for a in np.meshgrid(i, i, indexing="ij"))
    shift = rng.random((p, 2))
    return (u1[None, :] + shift[:, :1]) % 1.0, (u2[None, :] + shift[:, 1:]) % 1.0


#: Texels brighter than HOT_FACTOR x the mean luminance are integrated by quadrature.
HOT_FACTOR = 50.0
#: At most this many hot texels (the brightest); the rest stay in the sampled residual.
HOT_MAX = 1500


def luminance(env):
    """Rec. 709 luminance (H, W) float64 of an RGB(A) environment (env/luma.LUMA)."""
    return env[..., :3].astype(np.float64) @ LUMA


def hot_texels(env, factor=None, limit=HOT_MAX):
    """Indices (rows, cols) of the brightest texels: luminance > factor x mean, at most limit
    (factor None: HOT_FACTOR, read at the call, so a test can set it to inf: no hot texel)."""
    factor = HOT_FACTOR if factor is None else factor
    lum = luminance(env)
    flat = np.flatnonzero(lum.ravel() > factor * lum.mean())
    if flat.size > limit:
        flat = flat[np.argsort(lum.ravel()[flat])[::-1][:limit]]
    return np.divmod(flat, env.shape[1])


def hot_quadrature(env, rows, cols, n=3):
    """Quadrature of each hot texel's share of the bilinear environment.

    Bilinear interpolation is linear in the texel values, L(w) = sum_t L_t tent_t(w), so a texel's
    contribution is L_t int tent_t(w) f mu dw over its 2 x 2 texel support. Returns directions
    (Q, 3), weights tent dOmega (Q,) and the radiance L_t (Q, 3) per quadrature point, with
    n x n Gauss-Legendre points in each of the 4 quadrants (rows clamp at the poles as
    sample_bilinear does, columns wrap).
    """
    h, w = env.shape[:2]
    x, wx = gauss_legendre(n, 0.0, 1.0)
    # Offsets from the texel centre in texel units for the two halves of each axis.
    off = np.concatenate([x - 1.0, x])  # [-1, 0] then [0, 1]
    woff = np.concatenate([wx, wx])
    oy, ox = np.meshgrid(off, off, indexing="ij")
    wy2, wx2 = np.meshgrid(woff, woff, indexing="ij")
    ys = rows[:, None] + oy.ravel()[None, :]
    xs = cols[:, None] + ox.ravel()[None, :]
    inside = (ys >= -0.5) & (ys <= h - 0.5)
    tent = (1.0 - np.abs(np.clip(ys, 0.0, h - 1.0) - rows[:, None])) * (1.0 - np.abs(ox.ravel()))
    tent = np.where(inside & (np.abs(np.clip(ys, 0.0, h - 1.0) - rows[:, None]) < 1.0), tent, 0.0)
    u = (xs + 0.5) / w
    v = 1.0 - (np.clip(ys, -0.5, h - 0.5) + 0.5) / h
    lat = np.pi * (v - 0.5)
    d_omega = np.cos(lat) * (2.0 * np.pi / w) * (np.pi / h) * (wy2 * wx2).ravel()[None, :]
    dirs = equirect.uv_to_direction(u, v)
    radiance = np.repeat(env[rows, cols, :3].astype(np.float64)[:, None, :], ys.shape[1], axis=1)
    return dirs.reshape(-1, 3), (tent * d_omega).ravel(), radiance.reshape(-1, 3)


#: Nodes of the Fresnel table over c = o.h in [0, 1] (linear interpolation between them).
FRESNEL_NODES = 4097


def _fresnel_table(r, g, n=FRESNEL_NODES):
    c = np.linspace(0.0, 1.0, n)
    return fresnel_artistic(c[:, None], r[None, :], g[None, :])  # (n, 3)


def _fresnel_lookup(table, c):
    n = table.shape[0] - 1
    x = np.clip(c, 0.0, 1.0) * n
    i = np.minimum(x.astype(np.int64), n - 1)
    t = (x - i)[..., None]
    return table[i] * (1.0 - t) + table[i + 1] * t


#: Above this alpha the residual is summed over texels; below it, visible normals are sampled.
ALPHA_TEXEL_SUM = 0.03


def residual_height(alpha):
    """Equirect height for the residual's texel sum: texel angle pi / H <= alpha / 2."""
    h = 2 ** int(np.ceil(np.log2(2.0 * np.pi / alpha)))
    return int(np.clip(h, 32, 256))


def decompose(env, alpha):
    """The exact split of the bilinear environment used by the references.

    Returns (residual, hot, texels): the environment with its hot texels set to 0; the hot
    texels' quadrature (directions, weights, radiance; hot_quadrature); and, for alpha >=
    ALPHA_TEXEL_SUM, the residual's non-zero texels area-downsampled to residual_height(alpha)
    as (directions, solid angles, radiance), else None (the caller samples the residual).
    """
    rows, cols = hot_texels(env)
    residual = np.array(env[..., :3], dtype=np.float32)
    residual[rows, cols] = 0.0
    hot = hot_quadrature(env, rows, cols)
    if alpha < ALPHA_TEXEL_SUM:
        return residual, hot, None
    small = _downsample(residual, residual_height(alpha))
    t_dirs = equirect.directions(*small.shape[:2]).reshape(-1, 3)
    t_w = equirect.solid_angles(*small.shape[:2]).reshape(-1)
    t_l = small.reshape(-1, 3).astype(np.float64)
    keep = t_l.max(-1) > 0.0
    return residual, hot, (t_dirs[keep], t_w[keep], t_l[keep])


def _hot_part(normals, mo, q_dirs, q_w, q_l, alpha, table):
    """sum over quadrature points of f mu_i L dOmega for the hot texels: (p, 3)."""
    mi = normals @ q_dirs.T  # (p, Q)
    hv = VIEW[None, :] + q_dirs
    hv = hv / np.maximum(np.linalg.norm(hv, axis=-1, keepdims=True), 1e-300)
    nh = normals @ hv.T
    oh = np.clip(hv @ VIEW, 0.0, 1.0)
    f_mu = ggx.ndf(nh, alpha) * ggx.smith_g2(mo[:, None], np.maximum(mi, ggx.MU_MIN), alpha)
    f_mu = np.where(mi > 0.0, f_mu / (4.0 * mo[:, None]), 0.0) * q_w[None, :]
    return np.einsum("pq,qc->pc", f_mu, _fresnel_lookup(table, oh) * q_l)


def single_scatter(env, normals, rough, r, g, k=64, seed=0, chunk=32, fresnel=None):
    """Single-scatter radiance (P, 3) under the bilinearly interpolated environment.

    Exact decomposition: L = sum of the hot texels' tents (Gauss-Legendre quadrature over each
    texel's footprint, hot_quadrature) + the residual environment (hot texels set to 0). The
    residual is summed over its texels, area-downsampled to residual_height(alpha) (BRDF at the
    texel centres; texels at most half the lobe's width), when alpha >= ALPHA_TEXEL_SUM, and
    otherwise integrated with k x k stratified visible-normal samples (the lobe is then narrow).
    fresnel: F(c) (N,) -> (N,) in place of Gulbrandsen's F(c; r, g), for every channel (the
    lobe of lookup_mix's grazing weights).
    """
    rng = seeded_rng(seed)
    alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
    t, b, mu_o = local_frames(normals)
    mo_all = np.maximum(mu_o, ggx.MU_MIN)
    r = np.broadcast_to(np.asarray(r, np.float64), (3,))
    g = np.broadcast_to(np.asarray(g, np.float64), (3,))
    if fresnel is None:
        table = _fresnel_table(r, g)
    else:
        c = np.linspace(0.0, 1.0, FRESNEL_NODES)
        table = np.repeat(np.asarray(fresnel(c), np.float64)[:, None], 3, axis=1)
    residual, (q_dirs, q_w, q_l), texels = decompose(env, alpha)
    texel_sum = texels is not None
    if texel_sum:
        t_dirs, t_w, t_l = texels
    n_b = k * k
    out = np.zeros((normals.shape[0], 3))
    for s in range(0, normals.shape[0], chunk):
        sl = slice(s, min(s + chunk, normals.shape[0]))
        mo = mo_all[sl]
        total = _hot_part(normals[sl], mo, q_dirs, q_w, q_l, alpha, table) if q_w.size else 0.0
        if texel_sum:
            total = total + _hot_part(normals[sl], mo, t_dirs, t_w, t_l, alpha, table)
        else:
            p = sl.stop - sl.start
            wo = ggx.direction_from_mu(mo)[:, None, :]
            u1, u2 = _stratified(k, p, rng)
            h = ggx.sample_vndf(np.broadcast_to(wo, (p, n_b, 3)), alpha, u1, u2)
            wi = ggx.reflect(np.broadcast_to(wo, h.shape), h)
            c = np.clip(np.sum(wo * h, -1), 0.0, 1.0)
            w = np.where(wi[..., 2] > 0, ggx.g2_over_g1(wo[..., 2], wi[..., 2], alpha), 0.0)
            world = (
                wi[..., :1] * t[sl, None, :]
                + wi[..., 1:2] * b[sl, None, :]
                + wi[..., 2:] * normals[sl, None, :]
            )
            lookup = equirect.sample_bilinear(residual, world)
            total = total + np.einsum("ps,psc->pc", w, _fresnel_lookup(table, c) * lookup) / n_b
        out[sl] = total
    return out


def _zonal_sum(sources, normals, kernel_of_mu, chunk=128):
    """sum_texels L(w) kernel(n.w) dOmega for each normal; sources: (directions (T, 3), solid
    angles (T,), radiance (T, 3)) (zonal_sources); kernel_of_mu maps (P, T) -> (P, T, C)."""
    dirs, omega, radiance = sources
    out = np.zeros((normals.shape[0], 3))
    for s in range(0, normals.shape[0], chunk):
        sl = slice(s, min(s + chunk, normals.shape[0]))
        mu = normals[sl] @ dirs.T
        k = kernel_of_mu(np.clip(mu, 0.0, 1.0)) * (mu > 0)[..., None] * omega[None, :, None]
        out[sl] = np.einsum("ptc,tc->pc", k, radiance)
    return out


def _downsample(env, height):
    factor = max(1, env.shape[0] // height)
    return equirect.area_downsample(env, factor) if factor > 1 else env


def zonal_sources(env, zonal_height=128):
    """The texels the zonal sums run over: the environment with its hot texels (hot_texels)
    clamped to HOT_FACTOR x the mean luminance, area-downsampled to zonal_height, plus each hot
    texel's excess over the clamp at full resolution (its own direction and solid angle). The
    split is exact (clamp + excess = the texel), and the downsampling only moves radiance of at
    most HOT_FACTOR x the mean: downsampling a sun with the rest moved it by up to half a coarse
    texel, which near a normal's horizon is a first-order error (sunrise.exr, whose sun sits on
    the horizon: 1.14% relL2 of the diffuse at height 64, 0.29% at 128; docs/accuracy.md's
    reference check). Returns (directions (T, 3), solid angles (T,), radiance (T, 3)) float64."""
    env = np.asarray(env[..., :3], np.float64)
    h, w = env.shape[:2]
    rows, cols = hot_texels(env)
    base = env.copy()
    if rows.size:
        lum = luminance(env)
        clamp = HOT_FACTOR * lum.mean()
        base[rows, cols] *= (clamp / lum[rows, cols])[:, None]
    small = _downsample(base, zonal_height)
    sh, sw = small.shape[:2]
    dirs = [equirect.directions(sh, sw).reshape(-1, 3), equirect.directions(h, w)[rows, cols]]
    omega = [equirect.solid_angles(sh, sw).reshape(-1), equirect.solid_angles(h, w)[rows, cols]]
    radiance = [small.reshape(-1, 3), env[rows, cols] - base[rows, cols]]
    return np.concatenate(dirs), np.concatenate(omega), np.concatenate(radiance)


def zonal_terms(env, normals, lobes, zonal_height=128):
    """Exact multiple-scattering and diffuse radiance for each normal (wo = VIEW): (P, 3) each."""
    sources = zonal_sources(env, zonal_height)
    _, _, mu_o = local_frames(normals)
    e_o = lobes._interp(lobes.e, mu_o)
    ms_norm = 1.0 - lobes.e_avg
    if ms_norm > kc.AVG_EPS:
        m = _zonal_sum(
            sources,
            normals,
            lambda mu: ((1.0 - lobes._interp(lobes.e, mu)) * mu)[..., None] * np.ones(3),
        ) / (np.pi * ms_norm)
        ms = (1.0 - e_o)[:, None] * lobes.f_ms[None, :] * m
    else:
        ms = np.zeros_like(normals)
    if lobes.variant == "conventional":
        curve, avg, factor = lobes.dp, lobes.dp_avg, np.ones(3)
    else:
        curve, avg, factor = lobes.d0, lobes.d0_avg, lobes.factor
    ok = 1.0 - avg > kc.AVG_EPS
    q = _zonal_sum(sources, normals, lambda mu: (1.0 - lobes._interp(curve, mu)) * mu[..., None])
    q = q / (np.pi * np.where(ok, 1.0 - avg, 1.0))[None, :] * ok[None, :]
    diffuse = lobes.rho * factor * (1.0 - lobes._interp(curve, mu_o)) * q
    return ms, diffuse


def render_exact(
    env,
    size,
    rough,
    r,
    g,
    albedo,
    variant="improved",
    k=48,
    n_light=2304,
    seed=0,
    zonal_height=128,
):
    """Reference probe image (size, size, 3) float32 of the exact model; 0 off the sphere.

    env: (H, W, 3) equirect, row 0 top (sanitised). r, g, albedo: RGB or scalars.
    Returns (image, parts) with parts = {"single", "multiple", "diffuse"} images.
    """
    env = np.asarray(env, np.float32)
    normals, rows, cols, _ = probe_pixels(size)
    lobes = Lobes(rough, r, g, albedo, variant)
    ss = single_scatter(env, normals, rough, lobes.r, lobes.g, k=k, seed=seed)
    ms, diffuse = zonal_terms(env, normals, lobes, zonal_height)
    parts = {
        "single": _image(ss, rows, cols, size),
        "multiple": _image(ms, rows, cols, size),
        "diffuse": _image(diffuse, rows, cols, size),
    }
    return parts["single"] + parts["multiple"] + parts["diffuse"], parts


def prefilter_normaliser(alpha, n=2048):
    """Z = int D(h) (R.l)+ dl for the Karis kernel with n = v = R (dl = 4 (R.h) dh)."""
    theta, w = gauss_legendre(n, 0.0, np.pi / 4)  # (R.l) > 0 <=> theta_h < 45 degrees
    c = np.cos(theta)
    return float(
        np.sum(w * 2.0 * np.pi * ggx.ndf(c, alpha) * (2 * c * c - 1) * 4 * c * np.sin(theta))
    )


def _karis_kernel(refl, dirs, alpha):
    """D(h) (R.l)+ for directions l (Q, 3) about each R (p, 3): (p, Q)."""
    rl = refl @ dirs.T
    hv = refl[:, None, :] + dirs[None, :, :]
    hv = hv / np.maximum(np.linalg.norm(hv, axis=-1, keepdims=True), 1e-300)
    rh = np.einsum("pc,pqc->pq", refl, hv)
    return np.where(rl > 0.0, ggx.ndf(rh, alpha) * rl, 0.0)


def prefiltered_at(env, directions, rough, k=48, seed=1, chunk=32):
    """Karis 2013 prefiltered radiance at unit directions R (P, 3), n = v = R:
    int L(l) D(h) (R.l)+ dl / int D(h) (R.l)+ dl, with the same exact decomposition as
    single_scatter (hot texels by quadrature, the residual by a texel sum or, for sharp lobes,
    by k x k stratified GGX samples of h). rough > 1 gives alpha = rough^2 > 1, the bake's wider
    levels (env/prefilter.DEFAULT_ROUGH)."""
    rng = seeded_rng(seed)
    alpha = max(max(float(rough), 0.0) ** 2, ggx.ALPHA_EVAL_MIN)
    z = prefilter_normaliser(alpha)
    residual, (q_dirs, q_w, q_l), texels = decompose(env, alpha)
    texel_sum = texels is not None
    if texel_sum:
        t_dirs, t_w, t_l = texels
    t, b, _ = local_frames(directions, wo=np.array([0.0, 0.0, 1.0]))
    out = np.zeros((directions.shape[0], 3))
    for s in range(0, directions.shape[0], chunk):
        sl = slice(s, min(s + chunk, directions.shape[0]))
        refl = directions[sl]
        total = 0.0
        if q_w.size:
            total = (_karis_kernel(refl, q_dirs, alpha) * q_w[None]) @ q_l
        if texel_sum:
            total = total + (_karis_kernel(refl, t_dirs, alpha) * t_w[None]) @ t_l
        else:
            p = sl.stop - sl.start
            u1, u2 = _stratified(k, p, rng)
            cos2 = (1.0 - u1) / (1.0 + (alpha * alpha - 1.0) * u1)  # NDF sampling of h
            ch = np.sqrt(cos2)
            sh = np.sqrt(np.maximum(0.0, 1.0 - cos2))
            phi = 2.0 * np.pi * u2
            nl = 2.0 * ch * ch - 1.0  # n = v: l = 2 (v.h) h - v, n.l = 2 (n.h)^2 - 1
            lx, ly = 2.0 * ch * sh * np.cos(phi), 2.0 * ch * sh * np.sin(phi)
            world = (
                lx[..., None] * t[sl, None, :]
                + ly[..., None] * b[sl, None, :]
                + nl[..., None] * refl[:, None, :]
            )
            # pdf(l) = D(h) (n.h) / (4 (v.h)) = D / 4, so L K / pdf = 4 L (R.l)+.
            radiance = equirect.sample_bilinear(residual, world)
            total = total + 4.0 * np.einsum("ps,psc->pc", np.maximum(nl, 0.0), radiance) / (k * k)
        out[sl] = total / z
    return out


def split_sum_floor(env, size, rough, r, g, albedo, variant="improved", k=48, zonal_height=128):
    """The talk's split sum with exact ingredients: P(R; rough) E_F(mu_o) + exact MS + diffuse."""
    from .albedo import albedo_ss

    env = np.asarray(env, np.float32)
    normals, rows, cols, _ = probe_pixels(size)
    lobes = Lobes(rough, r, g, albedo, variant)
    _, _, mu_o = local_frames(normals)
    refl = 2.0 * mu_o[:, None] * normals - VIEW[None, :]
    prefiltered = prefiltered_at(env, refl, rough, k=k)
    e_f = albedo_ss(
        mu_o,
        rough,
        np.broadcast_to(lobes.r, (mu_o.size, 3)),
        np.broadcast_to(lobes.g, (mu_o.size, 3)),
    )
    ms, diffuse = zonal_terms(env, normals, lobes, zonal_height)
    return _image(prefiltered * e_f + ms + diffuse, rows, cols, size)


def metrics(a, b, size=None):
    """(rel_l2, mre) of image a against reference b over the probe's interior sphere pixels."""
    size = size or b.shape[0]
    _, rows, cols, interior = probe_pixels(size)
    av = np.asarray(a, np.float64)[rows, cols][interior, :3]
    bv = np.asarray(b, np.float64)[rows, cols][interior, :3]
    rel_l2 = np.linalg.norm(av - bv) / max(np.linalg.norm(bv), 1e-300)
    mre = np.mean(np.abs(av - bv) / (np.abs(bv) + 1e-3 * np.mean(bv)))
    return float(rel_l2), float(mre)


def disc_light_case(mu_o, rough, rho_deg=1.0, k=48, span=2.5, aspect=1.0, angle_deg=0.0):
    """A uniform disc light of radiance 1 and radius rho_deg at the mirror direction of a normal
    at mu_o, seen from v = -y: (normals (P, 3), view (P, 3), the exact single scatter (F = 1)
    of the disc at the normals (P,) by a polar grid of k x k directions, its light_shading
    lights-array row (spread = the RMS angle of the sampled directions, power = solid angle,
    axis and aspect of the shape)). The normals are 21 x 21 around that normal, +-span lobe
    widths (max(alpha, rho / 2)). aspect < 1: a uniform ellipse of semi-axes rho_deg and
    aspect x rho_deg, its major axis angle_deg from the plane of incidence (the grid mapped
    onto it, directions by the exponential map at the light's centre)."""
    from . import light_shading

    rho = np.radians(rho_deg)
    v = np.array([0.0, -1.0, 0.0])
    th = np.arccos(mu_o)
    n0 = np.array([np.sin(th), -np.cos(th), 0.0])
    l0 = 2.0 * mu_o * n0 - v

    def frame(d):
        t = np.cross(d, [0.0, 0.0, 1.0])
        t /= np.linalg.norm(t)
        return t, np.cross(d, t)

    t1, t2 = frame(n0)
    offs = np.linspace(-span, span, 21) * max(rough * rough, rho / 2.0)
    a, b = (q.reshape(-1, 1) for q in np.meshgrid(offs, offs))
    n = n0 + a * t1 + b * t2
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    u1, u2 = frame(l0)  # u1 lies in the plane of incidence (the xy plane), u2 = +-z across it
    psi = np.radians(angle_deg)
    major = np.cos(psi) * u1 + np.sin(psi) * u2
    minor = np.cross(l0, major)
    r = (np.sqrt((np.arange(k) + 0.5) / k) * rho)[None, :]
    ph = ((np.arange(k) + 0.5) / k * 2.0 * np.pi)[:, None]
    off = (r * np.cos(ph))[..., None] * major + (aspect * r * np.sin(ph))[..., None] * minor
    size = np.linalg.norm(off, axis=-1, keepdims=True)
    unit = off / np.maximum(size, 1e-300)
    dirs = (np.cos(size) * l0 + np.sin(size) * unit).reshape(-1, 3)
    omega = 2.0 * np.pi * (1.0 - np.cos(rho)) * aspect  # the small ellipse's area, to O(rho^4)
    alpha = rough * rough
    nv = np.maximum(n @ v, ggx.MU_MIN)
    nl = n @ dirs.T  # (P, S)
    h = v + dirs
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    f = ggx.ndf(n @ h.T, alpha) * ggx.smith_g2(nv[:, None], np.maximum(nl, ggx.MU_MIN), alpha)
    ref = np.sum(np.where(nl > 0.0, f / (4.0 * nv[:, None]), 0.0), -1) * omega / dirs.shape[0]
    row = np.zeros((1, light_shading.COLUMNS))
    row[0, :3], row[0, 4:7], row[0, 7] = l0, omega, omega
    row[0, 3] = np.sqrt(np.mean(np.square(np.arccos(np.clip(dirs @ l0, -1.0, 1.0)))))
    row[0, light_shading.AXIS : light_shading.AXIS + 3] = major
    row[0, light_shading.ASPECT] = aspect
    return n, np.broadcast_to(v, n.shape), ref, row
