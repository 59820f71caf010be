"""Extracted lights shaded with the exact single-scatter BRDF (issue 4, rung 5).

A light j (env/lights.py) is a compact bright region of the environment: unit direction l_j,
RGB power Phi_j = sum of its excess radiance x solid angle (W sr^-1 m^-2 x sr, i.e. the
irradiance it gives at normal incidence) and spread sigma_j (RMS angle of its power about l_j,
lights.Light.spread). Its single-scatter radiance towards v is the GGX microfacet BRDF
(Walter 2007; height-correlated Smith, Heitz 2014) times the cosine:

    L_j = D(h) G2(n.v, n.l; alpha) F(v.h; r, g) / (4 n.v) Phi_j,
    h = (v + l) / |v + l|

zero when n.l <= 0. F is the project's Fresnel (Gulbrandsen 2014 through the approximate
conductor formula, fresnel.fresnel_artistic).

D is the GGX lobe convolved with the light, the light taken as a uniform disc of angular radius
rho = DISC_RADIUS sigma (a uniform disc's RMS angle is rho / sqrt 2). In the slope space of n
(m = tan theta_h, where GGX is P22(m) = 1 / (pi alpha^2 (1 + |m|^2 / alpha^2)^2) and
D = P22 / (n.h)^4) the light's half vectors near the highlight fill an ellipse about the centre
half vector h: an offset dl of the light direction moves h by |dl| / 2 in the plane of l and v
(axis x) and by |dl| / (2 v.h) across it (axis y). For an isotropic GGX and a disc of radius^2
b2 whose centre lies at distance^2 d2 from n the average of P22 over the disc is closed-form (the
disc's share of the GGX measure, a spherical cap's area under the projection that makes P22 the
uniform measure on a sphere):

    mean(d2, b2, a2) = (1 / (2 pi b2)) (1 + (b2 - d2 - a2) / root),
    root = sqrt((a2 + b2 + d2)^2 - 4 b2 d2),

evaluated without cancellation as 2 a2 / (pi root (root + a2 + d2 - b2)) (its b2 -> 0 limit is
the point light's P22(d)); at d = 0 it is 1 / (pi (alpha^2 + b^2)), so the old widening with
WIDEN = 0.5 had the peak right and the profile wrong (tools/light_sweep.py).
The shipped model ("ellipse") averages P22 over that ellipse, semi-axes b_x = rho / 2 and
b_y = b_x / v.h about the centre (m_x, m_y): each chord at height y in closed form
(chord_integral), y by ELLIPSE_NODES-point Gauss-Legendre in s with y = alpha tan s (nodes on the
lobe however narrow; ellipse_sum); the mean is the closed form over the disc of radius b_x times
the ratio of the two quadratures, ellipse over that disc, so that it stays exact on a round disc
(v.h = 1) and for a point light whatever the quadrature's own error:

    D = mean(m_x^2 + m_y^2, b_x^2, alpha^2) (S_E / S_disc) v.h / (n.h)^4.

Against the exact single scatter of a uniform 1-degree disc, relL2 over its highlight at rough
0.1 is 0.8 / 0.6 / 0.4 / 0.2 / 0.1% at mu_o 0.25 / 0.35 / 0.5 / 0.7 / 0.95, where the disc model
below errs 29.7 / 19.6 / 8.8 / 2.5 / 0.2% (tools/light_sweep.py --disc-only,
tests/test_light_shading.py).

model="disc" is the model shipped before it (studies): the ellipse made a disc by scaling y by k,
which makes GGX anisotropic (alpha, k alpha); both are then taken as circles of the
geometric-mean radii. k interpolates between 1 (the lobe stays
round: right for a point light and far from any light) and v.h (the light becomes round: right
for a light much wider than the lobe):

    b_x^2 = (rho / 2)^2,  w = b_x^2 / (alpha^2 + b_x^2 + ASPECT_FALLOFF |m_h|^2),  k = vh^w,
    D = k mean(m_x^2 + k^2 m_y^2, b_x^2 k / vh, alpha^2 k) / (n.h)^4,
    vh = sqrt(max(v.h^2, VH2_MIN)),

with m_x, m_y the slope components of h (c = l x v: m_y^2 = (n.c)^2 / (|c|^2 - (n.c)^2),
m_x^2 = (1 - (n.h)^2) / (n.h)^2 - m_y^2), as in the ellipse model. Exact for a round disc at
v.h = 1 and for a point light (spread 0); against the 1-degree disc at rough 0.1, 2.5% at mu_o
0.7 and 0.2% at 0.95 (the widened GGX: 12.4% and 9.8%), but 19.6% at 0.35, where the ellipse's
aspect is 2.9. ASPECT_FALLOFF was measured for it; DISC_RADIUS for both models
(tools/light_sweep.py --disc-sweep).

model="widened" is the model shipped before (studies): D the anisotropic GGX (Burley 2012;
Heitz 2014) widened by the spread, alpha_x^2 = alpha^2 + WIDEN sigma^2 in the plane,
alpha_y^2 = alpha^2 + WIDEN sigma^2 / max(v.h^2, VH2_MIN) across (each at most 1;
widen_across=False: isotropic), capped by the unwidened GGX at the light's representative point
(Karis 2013, sphere lights) so that its tail is the lobe's own:

    D = min(D_widened(h), D(h'; alpha)),  h' = normalize(v + l'),
    l' = normalize(l + t c_R),  c_R = max(l.R, 0) R - l,  t = min(1, TAIL_REACH sigma / |c_R|)

(tail_reach=None: the widening alone).

Lights scheduled by roughness (bake.EnvConfig.lights_wide_deg): a light j is taken out of the
specular levels from level index m_j on (its "from level"; 0 for a compact light, taken out of
every level); the levels below keep it. A pixel reads levels through its lookups, so light j is
shaded exactly with the gate g_j = the share of the lookups' level weights that fall on levels
>= m_j (lookup_mix.light_gates): the lights' energy is counted once whatever the roughness.

Elongated lights (docs/beyond_split_sum.md "Elongated lights"). A region is not always round:
studio.exr's strip light has RMS angles of 3.97 x 0.41 degrees along and across its major axis
(env/lights.py step 4b). A light with major axis a (unit, perpendicular to l) and aspect q (the
ratio of its RMS angles) is taken as the uniform ellipse of those second moments, semi-axes
s_1 = b_x sqrt(2 / (1 + q^2)) along a and s_2 = q s_1 across (in slope units; b_x = rho / 2 of
the round light of the same spread, s_1^2 + s_2^2 = 2 b_x^2). In the half vectors' slope
space (x: the image of the plane of incidence, y: across it, signed: _signed_slopes) the
light's axis is at angle psi with cos psi = a.(c x l), sin psi = a.c (c normalised), and the map
diag(1/2, 1/(2 v.h)) turns the light's ellipse into one of quadratic form [[A, B], [B, C]]
(light_ellipse), whose eigenvectors are its axes. P22 is isotropic, so the ellipse_sum above
runs in that ellipse's own frame: the centre's offsets across and along its major axis, chords
along the minor one, nodes along the major one; the mean is the closed form over the disc of
the minor semi-axis times the quadratures' ratio (area ratio minor / major). A round light (q
= 1) is exactly the ellipse above whatever a. Against the exact single scatter of a uniform 4
x 0.6 degree ellipse at rough 0.2 / 0.3, mu_o 0.25-0.95, at 0, 45 and 90 degrees to the plane
of incidence: 0.1-4.0% relL2, where the round light of the same spread errs 2.6-51%
(tools/light_shapes.py --strip; tests/test_light_shading.py checks the bounds); the remaining
error is the linear map of the light's offsets.

Layout of the node image "env:lights" (node_images.lights_image): 3 texels per light,
(l_x, l_y, l_z, sigma), (Phi_r, Phi_g, Phi_b, m_j) and (a_x, a_y, a_z, q); unused lights have
Phi = 0. A layout without "light_texels" (bakes before the lights' shape) has the first two
only, and the node group shades its lights round.
"""

from __future__ import annotations

import numpy as np

from . import ggx
from .fresnel import fresnel_artistic

#: The light's disc radius rho = DISC_RADIUS x its spread sigma: a uniform disc
#: (tools/light_sweep.py measured 1, 1.2 and sqrt 2 on the bundled HDRIs' lights: sqrt 2 best).
DISC_RADIUS = float(np.sqrt(2.0))
#: w = b^2 / (alpha^2 + b^2 + ASPECT_FALLOFF |m_h|^2): how soon, away from the light, the
#: ellipse's frame gives way to the round lobe's (measured: tools/light_sweep.py --disc-only).
ASPECT_FALLOFF = 0.25
#: The light models of shade(): "ellipse" (shipped), "disc" and "widened" (before; studies).
MODELS = ("ellipse", "disc", "widened")
#: model="ellipse": Gauss-Legendre nodes across the plane of incidence (ellipse_sum; measured:
#: tools/light_sweep.py --disc-only).
ELLIPSE_NODES = 4
#: model="ellipse": floor of the disc's half-vector radius b_x (a point light, spread 0).
SPREAD_MIN = 1e-6
#: model="ellipse": below this angle chord_integral takes d - sin d from its series (no
#: cancellation).
SERIES_BELOW = 0.5
#: model="widened": alpha_x^2 = alpha^2 + WIDEN sigma^2 (measured: tools/light_sweep.py).
WIDEN = 0.375
#: Floor of (v.h)^2 in the across-plane stretch (grazing half angles).
VH2_MIN = 0.05
#: Floor of |c|^2 - (n.c)^2 in h_y^2 (c = l x v; the light behind the viewer).
CROSS2_MIN = 1e-12
#: Floor of (n.h)^2 in the slopes (half vectors at the horizon) and of the closed form's
#: denominators (float32-safe, as in the node group).
NH2_MIN = 1e-12
DISC_FLOOR = 1e-30
#: model="widened": the tail cap's representative point moves l towards R by at most
#: TAIL_REACH x sigma (measured: tools/light_sweep.py).
TAIL_REACH = 0.25
#: Floor of |c_R| in the representative point (l on the line of R).
REACH_MIN = 1e-12
#: Texels per light in the node image.
TEXELS_PER_LIGHT = 3
#: Columns of a lights array: direction (3), spread (rad), RGB power (3), solid angle (sr),
#: from level m_j (the first specular level the light is taken out of), major axis (3, unit,
#: perpendicular to the direction; zeros: round) and aspect (minor / major RMS angle, 1: round).
COLUMNS = 13
FROM_LEVEL = 8
AXIS = 9
ASPECT = 12
#: Arrays of earlier bakes: 8 columns (before the schedule), 9 (before the lights' shape).
OLD_COLUMNS = (8, 9)


def lights_array(lights, max_lights, from_level=None):
    """(max_lights, COLUMNS) float64: direction, spread (rad), RGB power, solid angle, from
    level (default 0: out of every level), major axis and aspect per light."""
    out = np.zeros((int(max_lights), COLUMNS))
    for j, light in enumerate(list(lights)[: int(max_lights)]):
        out[j, :3] = light.direction
        out[j, 3] = light.spread
        out[j, 4:7] = light.power
        out[j, 7] = light.solid_angle
        out[j, FROM_LEVEL] = 0.0 if from_level is None else float(from_level[j])
        out[j, AXIS : AXIS + 3] = light.axis
        out[j, ASPECT] = light.aspect
    return out


def as_array(lights):
    """(L, COLUMNS) float64 from a lights array; 8-column arrays (bakes before the roughness
    schedule) get from level 0: their lights were out of every level; 8- and 9-column arrays
    (before the lights' shape) get round lights (aspect 1), as they were shaded."""
    arr = np.asarray(lights, np.float64)
    arr = arr.reshape(-1, arr.shape[-1] if arr.ndim == 2 else COLUMNS)
    if arr.shape[1] in OLD_COLUMNS:
        pad = np.zeros((arr.shape[0], COLUMNS - arr.shape[1]))
        pad[:, ASPECT - arr.shape[1]] = 1.0
        arr = np.concatenate([arr, pad], axis=1)
    if arr.shape[1] != COLUMNS:
        raise ValueError(f"a lights array has {COLUMNS} columns, got shape {arr.shape}")
    return arr


def _slopes(n, view, d, nh):
    """(n.h^2, m_x^2, m_y^2): the half vector's squared cosine and slope components in the plane
    of light d (3,) and v (x) and across it (y), per pixel."""
    c = np.cross(d[None, :], view)
    nc = np.sum(n * c, -1)
    nh2 = np.square(np.clip(nh, 0.0, 1.0))
    hy2 = nc * nc * nh2 / np.maximum(np.sum(c * c, -1) - nc * nc, CROSS2_MIN)
    hx2 = np.maximum(1.0 - nh2 - hy2, 0.0)
    return nh2, hx2, hy2


def disc_mean(d2, b2, a2):
    """Mean over a disc (radius^2 b2, centre at squared distance d2 from the origin) of the
    isotropic slope-space GGX density 1 / (pi a2 (1 + r^2 / a2)^2); a2 > 0. The module
    docstring's closed form, in the branch without cancellation on each side of p = b2."""
    d2, b2, a2 = (np.asarray(x, np.float64) for x in (d2, b2, a2))
    p = a2 + d2
    root = np.sqrt(np.maximum(np.square(p + b2) - 4.0 * b2 * d2, DISC_FLOOR))
    outside = 2.0 * a2 / (np.pi * root * np.maximum(root + p - b2, DISC_FLOOR))
    inside = (root + b2 - p) / (2.0 * np.pi * np.maximum(b2, DISC_FLOOR) * root)
    return np.where(p >= b2, outside, inside)


def disc_ndf(n, view, d, nh, vh, alpha, spread, radius=DISC_RADIUS, aspect_falloff=ASPECT_FALLOFF):
    """D of a uniform disc light (direction d (3,), RMS angle spread) at the pixels, sr^-1: GGX
    averaged over the light's half vectors (module docstring; radius, aspect_falloff: studies)."""
    a2 = np.square(alpha)
    bx2 = np.square(0.5 * radius * spread)
    vhc = np.sqrt(np.maximum(vh * vh, VH2_MIN))
    nh2, hx2, hy2 = _slopes(n, view, d, nh)
    nh2s = np.maximum(nh2, NH2_MIN)
    mx2, my2 = hx2 / nh2s, hy2 / nh2s
    k = vhc ** (bx2 / (a2 + bx2 + aspect_falloff * (mx2 + my2)))
    mean = disc_mean(mx2 + k * k * my2, bx2 * k / vhc, a2 * k)
    return np.where(nh > 0.0, k * mean / np.square(nh2s), 0.0)


def shipped_model():
    """The shipped light model and its constants, as luts/lookup_mix.json records the model its
    residual table was fitted with (tools/fit_lookup_mix.py; a test compares them)."""
    return {
        "model": MODELS[0],
        "disc_radius": DISC_RADIUS,
        "ellipse_nodes": ELLIPSE_NODES,
        "shape": "axis and aspect",
    }


def chord_integral(x, h, big_a):
    """int_{x-h}^{x+h} dt / (A + t^2)^2 for h >= 0, A > 0, without cancellation. With
    t = sqrt A tan theta it is (d + cos(theta_1 + theta_2) sin d) / (2 A^1.5), d = theta_2 -
    theta_1, which is written as

        ((d - sin d) + 2 sin^2(phi) sin d) / (2 A^1.5),
        d = atan2(2 h sqrt A, A + x^2 - h^2),
        phi = (atan2(sqrt A, x - h) + atan2(sqrt A, x + h)) / 2

    (phi is half the sum of the chord ends' angles from the t axis, small far from the lobe, where
    the antiderivative's two terms would cancel), d - sin d from its series below SERIES_BELOW."""
    ra = np.sqrt(big_a)
    d = np.arctan2(2.0 * h * ra, big_a + x * x - h * h)
    phi = 0.5 * (np.arctan2(ra, x - h) + np.arctan2(ra, x + h))
    d2 = d * d
    series = d * d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0))
    d_less_sin = np.where(d < SERIES_BELOW, series, d - np.sin(d))
    return (d_less_sin + 2.0 * np.square(np.sin(phi)) * np.sin(d)) / (2.0 * big_a * ra)


def ellipse_sum(mx, my, bx, by, alpha, nodes=ELLIPSE_NODES):
    """pi^-1 alpha^2 int int_E dx dy / (alpha^2 + x^2 + y^2)^2, the isotropic slope-space GGX
    measure of the ellipse E with centre (mx, my) (mx, my >= 0) and semi-axes bx, by > 0: the
    chord at height y in closed form (chord_integral), y by `nodes`-point Gauss-Legendre in s,
    y = alpha tan s, which puts the nodes on the lobe however narrow it is against E.

    s runs over s_c + d with s_c = atan(my / alpha) and d from -atan2(by alpha, alpha^2 + my^2 -
    my by) to atan2(by alpha, alpha^2 + my^2 + my by), and each node's offset from the centre is
    y - my = alpha sin d / (cos s cos s_c): no difference of nearly equal numbers, so a light
    far smaller than its distance from the lobe (by << my, float32 in the node group) keeps its
    nodes on its chords."""
    a2 = alpha * alpha
    centre = np.arctan2(my, alpha)
    cos_c = np.cos(centre)
    lo = -np.arctan2(by * alpha, a2 + my * my - my * by)
    width = np.arctan2(by * alpha, a2 + my * my + my * by) - lo
    t, w = np.polynomial.legendre.leggauss(int(nodes))
    total = 0.0
    for ti, wi in zip(t, w, strict=True):
        d = lo + 0.5 * (1.0 + ti) * width
        cos_s = np.cos(centre + d)
        offset = alpha * np.sin(d) / (cos_s * cos_c)
        y = my + offset
        dy = 0.5 * wi * width * alpha / np.square(cos_s)
        u = offset / by
        half = bx * np.sqrt(np.maximum(1.0 - u * u, 0.0))
        total = total + dy * chord_integral(mx, half, a2 + y * y)
    return total * a2 / np.pi


def _signed_slopes(n, view, d, nh):
    """(m_x, m_y, max(n.h^2, NH2_MIN), c = d x v): the half vector's slopes, signed, in the frame
    y = the direction of c projected on the tangent plane of n, x = y x n (module docstring: an
    offset of the light along c x d moves m along +x, along c along +y)."""
    nh2, hx2, hy2 = _slopes(n, view, d, nh)
    nh2s = np.maximum(nh2, NH2_MIN)
    c = np.cross(d[None, :], view)
    nc = np.sum(n * c, -1)
    h = view + d[None, :]
    sx = np.where(np.sum(c * np.cross(n, h), -1) >= 0.0, 1.0, -1.0)
    mx = sx * np.sqrt(hx2 / nh2s)
    my = np.where(nc > 0.0, -1.0, 1.0) * np.sqrt(hy2 / nh2s)
    return mx, my, nh2s, c


def light_ellipse(c, d, vhc, bx, axis, aspect):
    """The ellipse of an elliptical light's half vectors in slope space (module docstring,
    "Elongated lights"): (minor semi-axis, major semi-axis, cos theta, sin theta), theta the
    major axis's angle from x. bx: the semi-axis of a round light of the same spread
    (radius spread / 2); the light's own semi-axes are s_1 = bx sqrt(2 / (1 + q^2)) along its
    axis and s_2 = q s_1 across (q = aspect; s_1^2 + s_2^2 = 2 bx^2: the spread is kept), the
    axis at angle psi from the plane of incidence (cos psi = axis.(c x d), sin psi = axis.c,
    normalised). The map of the light's offsets to half-vector slopes, diag(1/2, 1/(2 v.h))
    (the light's semi-axes already halved in bx), gives the quadratic form
    [[A, B], [B, C]] = M M^T, A = s_2^2 + (s_1^2 - s_2^2) cos^2 psi,
    B = (s_1^2 - s_2^2) sin psi cos psi / vh, C = (s_2^2 + (s_1^2 - s_2^2) sin^2 psi) / vh^2;
    its eigenvalues are the squared semi-axes (the minor one as det / major: det = (s_1 s_2 /
    vh)^2, no cancellation). A round light (q = 1) is the ellipse (bx, bx / vh) about the plane
    of incidence whatever its axis, and so is a light without an axis (zeros) whatever its q."""
    ex = np.sum(np.cross(c, d[None, :]) * axis[None, :], -1)
    ey = c @ axis
    norm2 = ex * ex + ey * ey
    some = norm2 > CROSS2_MIN  # no axis (zeros), or no plane of incidence (l = +-v): round
    q = np.where(some, np.clip(aspect, 0.0, 1.0), 1.0)
    s1_2 = 2.0 * bx * bx / (1.0 + q * q)
    s2_2 = q * q * s1_2
    cos2 = np.where(some, ex * ex / np.where(some, norm2, 1.0), 1.0)
    sin2 = 1.0 - cos2
    sc = np.where(some, ex * ey / np.where(some, norm2, 1.0), 0.0)
    diff = s1_2 - s2_2
    a = s2_2 + diff * cos2
    b = diff * sc / vhc
    cc = (s2_2 + diff * sin2) / (vhc * vhc)
    half = 0.5 * (a - cc)
    major2 = 0.5 * (a + cc) + np.sqrt(half * half + b * b)
    minor2 = s1_2 * s2_2 / (vhc * vhc) / major2
    theta = 0.5 * np.arctan2(b, half)
    return np.sqrt(minor2), np.sqrt(major2), np.cos(theta), np.sin(theta)


def ellipse_ndf(
    n,
    view,
    d,
    nh,
    vh,
    alpha,
    spread,
    radius=DISC_RADIUS,
    nodes=ELLIPSE_NODES,
    axis=None,
    aspect=1.0,
):
    """D of a uniform elliptical light (direction d (3,), RMS angle spread, major axis axis (3,)
    and aspect; None / 1: a round disc) at the pixels, sr^-1: GGX averaged over the ellipse of
    the light's half vectors (light_ellipse; a round light's is b_x = radius spread / 2 in the
    plane of incidence, b_x / v.h across; module docstring), the closed-form mean over the
    disc of the ellipse's minor semi-axis times the quadratures' ratio of the ellipse to that
    disc (exact at v.h = 1 for a round light and for a point light, whatever the quadrature's
    own error there). The chords run along the minor axis, the quadrature nodes along the
    major one."""
    a2 = np.square(alpha)
    bx = np.maximum(0.5 * radius * spread, SPREAD_MIN)
    vhc = np.sqrt(np.maximum(vh * vh, VH2_MIN))
    mx, my, nh2s, c = _signed_slopes(n, view, d, nh)
    axis = np.zeros(3) if axis is None else np.asarray(axis, np.float64)
    minor, major, cos_t, sin_t = light_ellipse(c, d, vhc, bx, axis, aspect)
    minor = np.maximum(minor, SPREAD_MIN)
    along = np.abs(cos_t * mx + sin_t * my)  # the centre's offset along the major axis
    across = np.abs(cos_t * my - sin_t * mx)
    on_ellipse = ellipse_sum(across, along, minor, major, alpha, nodes)
    on_disc = ellipse_sum(across, along, minor, minor, alpha, nodes)
    # mean_E / mean_disc = (sum_E / (pi minor major)) / (sum_disc / (pi minor^2))
    ratio = np.where(
        on_disc > DISC_FLOOR, on_ellipse * minor / (major * np.maximum(on_disc, DISC_FLOOR)), 1.0
    )
    mean = disc_mean(mx * mx + my * my, minor * minor, a2) * ratio
    return np.where(nh > 0.0, mean / np.square(nh2s), 0.0)


def widened_ndf(n, view, d, nh, vh, alpha, spread, widen=WIDEN, across=True):
    """model="widened": D of light direction d (3,) at the pixels, sr^-1, the anisotropic
    widening of the module docstring (across=False: isotropic, alpha'^2 = alpha^2 + widen
    spread^2)."""
    a2, grow = np.square(alpha), widen * spread * spread
    ax2 = np.minimum(a2 + grow, 1.0)
    if not across:
        return ggx.ndf(nh, np.sqrt(ax2))
    ay2 = np.minimum(a2 + grow / np.maximum(vh * vh, VH2_MIN), 1.0)
    nh2, hx2, hy2 = _slopes(n, view, d, nh)
    q = hx2 / ax2 + hy2 / ay2 + nh2
    return np.where(nh > 0.0, 1.0 / (np.pi * np.sqrt(ax2 * ay2) * q * q), 0.0)


def tail_cap(n, view, refl, d, alpha, spread, reach=TAIL_REACH):
    """model="widened": (P,) the unwidened GGX D at the representative point of light d (3,),
    sr^-1, the cap of the widened D (module docstring); refl (P, 3) the mirror directions
    2 (n.v) n - v."""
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
    model="ellipse",
    disc_radius=DISC_RADIUS,
    aspect_falloff=ASPECT_FALLOFF,
    ellipse_nodes=ELLIPSE_NODES,
    fresnel=None,
):
    """Sum over lights of g_j L_j: (P, 3). lights: (L, COLUMNS) (lights_array); normals, view:
    (P, 3) unit (view towards the viewer); rough scalar or (P,); r, g: RGB (3,) or (P, 3);
    gates (P, L) or None (all 1). each=True: (L, P, 3), every light's L_j ungated.
    model: "ellipse" (shipped; disc_radius, ellipse_nodes: its constants, for studies), "disc"
    (before; disc_radius, aspect_falloff) or "widened" (before that; studies), whose options are
    widen, widen_across (False: the isotropic widening) and tail_reach (the tail cap's
    TAIL_REACH; None: the widening alone). fresnel: F(v.h) (P,) -> (P,) in place of
    Gulbrandsen's F(r, g), for every channel (the fit of a lobe's weights: lookup_mix's
    grazing lobe)."""
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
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
        axis, aspect = lights[j, AXIS : AXIS + 3], lights[j, ASPECT]
        if not np.any(power > 0.0):
            continue
        nl = n @ d
        h = v + d[None, :]
        h /= np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), 1e-300)
        nh = np.sum(n * h, -1)
        vh = np.clip(h @ d, 0.0, 1.0)  # = v.h
        if model == "ellipse":
            dist = ellipse_ndf(
                n, v, d, nh, vh, alpha, spread, disc_radius, ellipse_nodes, axis, aspect
            )
        elif model == "disc":
            dist = disc_ndf(n, v, d, nh, vh, alpha, spread, disc_radius, aspect_falloff)
        else:
            dist = widened_ndf(n, v, d, nh, vh, alpha, spread, widen, widen_across)
            if tail_reach is not None:
                dist = np.minimum(dist, tail_cap(n, v, refl, d, alpha, spread, tail_reach))
        g2 = ggx.smith_g2(nv, np.maximum(nl, ggx.MU_MIN), alpha)
        f = fresnel_artistic(vh[:, None], r, g) if fresnel is None else fresnel(vh)[:, None]
        scale = np.where(nl > 0.0, dist * g2 / (4.0 * nv), 0.0)
        per[j] = scale[:, None] * f * power[None, :]
        out += per[j] if gates is None else gates[:, j, None] * per[j]
    return per if each else out
