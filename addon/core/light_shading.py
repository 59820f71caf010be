"""Extracted lights shaded with the exact single-scatter BRDF (issue 4, rung 5).

A light j (env/lights.py) is a compact bright region of the environment: unit direction l_j,
RGB power Phi_j = sum of its excess radiance x solid angle (W sr^-1 m^-2 x sr, i.e. the
irradiance it gives at normal incidence) and spread sigma_j (RMS angle of its power about l_j,
lights.Light.spread). Its single-scatter radiance towards v is the GGX microfacet BRDF
(Walter 2007; height-correlated Smith, Heitz 2014) times the cosine:

    L_j = D(h; alpha_x, alpha_y) G2(n.v, n.l; alpha) F(v.h; r, g) / (4 n.v) Phi_j,
    h = (v + l) / |v + l|

zero when n.l <= 0. F is the project's Fresnel (Gulbrandsen 2014 through the approximate
conductor formula, fresnel.fresnel_artistic). A point light is right while the lobe is much
wider than the region; for sharper lobes the region's extent is folded into the distribution by
widening it (Karis 2013's sphere-light idea), anisotropically: near the highlight an offset
dl of the light direction moves h by |dl| / 2 in the plane of incidence (the plane of l and v)
and by |dl| / (2 v.h) across it. So D is the anisotropic GGX (Burley 2012; Heitz 2014) with axes x
in that plane and y across it (both tangent to n),

    alpha_x^2 = alpha^2 + WIDEN sigma_j^2,
    alpha_y^2 = alpha^2 + WIDEN sigma_j^2 / max(v.h^2, VH2_MIN)

(each at most 1), normalised at the widened alphas (so the light's energy is kept); with
c = l x v, its y slope is h_y^2 = (n.c)^2 (n.h)^2 / (|c|^2 - (n.c)^2) and h_x^2 = 1 - (n.h)^2 -
h_y^2. At v.h = 1 (light behind the viewer) the two axes agree. WIDEN is chosen by measurement
(tools/light_sweep.py prints the sweep; docs/beyond_split_sum.md); the isotropic widening of
earlier versions is widen_across=False.

Widening fixes the highlight's core but not its tail: away from a compact light, the lobe
convolved with the light is the lobe itself, while the widened GGX's tail is heavier by
alpha_x alpha_y / alpha^2 (GGX falls as alpha^2 / theta^4). So D is capped by the unwidened
GGX at the light's representative point (Karis 2013, sphere lights): l moved towards the mirror
direction R = 2 (n.v) n - v by at most TAIL_REACH x sigma,

    D = min(D_widened(h), D(h'; alpha)),  h' = normalize(v + l'),
    l' = normalize(l + t c_R),  c_R = max(l.R, 0) R - l,  t = min(1, TAIL_REACH sigma / |c_R|)

(l' = l when l is more than 90 degrees from R). Within the light's reach of R the point lobe at
l' is its peak and the widened D stays; beyond it the cap is the point light's own tail, a
little closer to R. TAIL_REACH is measured (tools/light_sweep.py); tail_reach=None is the
widening alone (before the cap; studies).

Lights scheduled by roughness (bake.EnvConfig.lights_wide_deg): a light j is taken out of the
specular levels from level index m_j on (its "from level"; 0 for a compact light, taken out of
every level); the levels below keep it. A pixel reads levels through its lookups, so light j is
shaded exactly with the gate g_j = the share of the lookups' level weights that fall on levels
>= m_j (lookup_mix.light_gates): the lights' energy is counted once whatever the roughness.

Layout of the node image "env:lights" (node_images.lights_image): 2 texels per light,
(l_x, l_y, l_z, sigma) and (Phi_r, Phi_g, Phi_b, m_j); unused lights have Phi = 0.
"""

from __future__ import annotations

import numpy as np

from . import ggx
from .fresnel import fresnel_artistic

#: alpha_x^2 = alpha^2 + WIDEN sigma_j^2 (measured: tools/light_sweep.py).
WIDEN = 0.375
#: Floor of (v.h)^2 in the across-plane widening (grazing half angles).
VH2_MIN = 0.05
#: Floor of |c|^2 - (n.c)^2 in h_y^2 (c = l x v; the light behind the viewer).
CROSS2_MIN = 1e-12
#: The tail cap's representative point moves l towards R by at most TAIL_REACH x sigma
#: (measured: tools/light_sweep.py).
TAIL_REACH = 0.25
#: Floor of |c_R| in the representative point (l on the line of R).
REACH_MIN = 1e-12
#: Texels per light in the node image.
TEXELS_PER_LIGHT = 2
#: Columns of a lights array: direction (3), spread (rad), RGB power (3), solid angle (sr),
#: from level m_j (the first specular level the light is taken out of).
COLUMNS = 9
FROM_LEVEL = 8


def lights_array(lights, max_lights, from_level=None):
    """(max_lights, COLUMNS) float64: direction, spread (rad), RGB power, solid angle and from
    level (default 0: out of every level) per light."""
    out = np.zeros((int(max_lights), COLUMNS))
    for j, light in enumerate(list(lights)[: int(max_lights)]):
        out[j, :3] = light.direction
        out[j, 3] = light.spread
        out[j, 4:7] = light.power
        out[j, 7] = light.solid_angle
        out[j, FROM_LEVEL] = 0.0 if from_level is None else float(from_level[j])
    return out


def as_array(lights):
    """(L, COLUMNS) float64 from a lights array; 8-column arrays (bakes before the roughness
    schedule) get from level 0: their lights were out of every level."""
    arr = np.asarray(lights, np.float64)
    arr = arr.reshape(-1, arr.shape[-1] if arr.ndim == 2 else COLUMNS)
    if arr.shape[1] == COLUMNS - 1:
        arr = np.concatenate([arr, np.zeros((arr.shape[0], 1))], axis=1)
    if arr.shape[1] != COLUMNS:
        raise ValueError(f"a lights array has {COLUMNS} columns, got shape {arr.shape}")
    return arr


def widened_ndf(n, view, d, nh, vh, alpha, spread, widen=WIDEN, across=True):
    """D of light direction d (3,) at the pixels, sr^-1: the anisotropic widening of the module
    docstring (across=False: isotropic, alpha'^2 = alpha^2 + widen spread^2)."""
    a2, grow = np.square(alpha), widen * spread * spread
    ax2 = np.minimum(a2 + grow, 1.0)
    if not across:
        return ggx.ndf(nh, np.sqrt(ax2))
    ay2 = np.minimum(a2 + grow / np.maximum(vh * vh, VH2_MIN), 1.0)
    c = np.cross(d[None, :], view)
    nc = np.sum(n * c, -1)
    nh2 = np.square(np.clip(nh, 0.0, 1.0))
    hy2 = nc * nc * nh2 / np.maximum(np.sum(c * c, -1) - nc * nc, CROSS2_MIN)
    hx2 = np.maximum(1.0 - nh2 - hy2, 0.0)
    q = hx2 / ax2 + hy2 / ay2 + nh2
    return np.where(nh > 0.0, 1.0 / (np.pi * np.sqrt(ax2 * ay2) * q * q), 0.0)


def tail_cap(n, view, refl, d, alpha, spread, reach=TAIL_REACH):
    """(P,) the unwidened GGX D at the representative point of light d (3,), sr^-1: the cap
    of the widened D (module docstring); refl (P, 3) the mirror directions 2 (n.v) n - v."""
    c_r = np.maximum(refl @ d, 0.0)[:, None] * refl - d[None, :]
    t = np.minimum(1.0, reach * spread / np.maximum(np.linalg.norm(c_r, axis=-1), REACH_MIN))
    moved = d[None, :] + t[:, None] * c_r
    moved /= np.maximum(np.linalg.norm(moved, axis=-1, keepdims=True), 1e-300)
    h = view + moved
    h /= np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
    return ggx.ndf(np.sum(n * h, -1), alpha)


def shade(
    lights,
    normals,
    view,
    rough,
    r,
    g,
    widen=WIDEN,
    gates=None,
    each=False,
    widen_across=True,
    tail_reach=TAIL_REACH,
):
    """Sum over lights of g_j L_j: (P, 3). lights: (L, COLUMNS) (lights_array); normals, view:
    (P, 3) unit (view towards the viewer); rough scalar or (P,); r, g: RGB (3,) or (P, 3);
    gates (P, L) or None (all 1). each=True: (L, P, 3), every light's L_j ungated.
    widen_across=False: the isotropic widening (before the anisotropic one; studies);
    tail_reach: the tail cap's TAIL_REACH; None: the widening alone, without the cap (before
    it; studies)."""
    lights = as_array(lights)
    n = np.asarray(normals, np.float64)
    v = np.asarray(view, np.float64)
    p = n.shape[0]
    rough = np.broadcast_to(np.clip(np.asarray(rough, np.float64), 0.0, 1.0), (p,))
    alpha = np.maximum(rough * rough, ggx.ALPHA_EVAL_MIN)
    r = np.broadcast_to(np.asarray(r, np.float64), (p, 3))
    g = np.broadcast_to(np.asarray(g, np.float64), (p, 3))
    nv = np.maximum(np.sum(n * v, -1), ggx.MU_MIN)
    refl = 2.0 * np.sum(n * v, -1, keepdims=True) * n - v  # the tail cap's R, once per call
    out = np.zeros((p, 3))
    per = np.zeros((lights.shape[0], p, 3))
    for j, (d, spread, power) in enumerate(
        zip(lights[:, :3], lights[:, 3], lights[:, 4:7], strict=True)
    ):
        if not np.any(power > 0.0):
            continue
        nl = n @ d
        h = v + d[None, :]
        h /= np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
        nh = np.sum(n * h, -1)
        vh = np.clip(h @ d, 0.0, 1.0)  # = v.h
        dist = widened_ndf(n, v, d, nh, vh, alpha, spread, widen, widen_across)
        if tail_reach is not None:
            dist = np.minimum(dist, tail_cap(n, v, refl, d, alpha, spread, tail_reach))
        g2 = ggx.smith_g2(nv, np.maximum(nl, ggx.MU_MIN), alpha)
        f = fresnel_artistic(vh[:, None], r, g)
        scale = np.where(nl > 0.0, dist * g2 / (4.0 * nv), 0.0)
        per[j] = scale[:, None] * f * power[None, :]
        out += per[j] if gates is None else gates[:, j, None] * per[j]
    return per if each else out
