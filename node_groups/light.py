"""`.IW Light`: one extracted light shaded with the exact single-scatter BRDF (issue 4, rung 5).

    L = D(h) G2(n.v, n.l; alpha) F(v.h) / (4 n.v) Phi,  h = normalize(v + l),  n.l > 0,
    D = GGX averaged over the ellipse of the light's half vectors, the light a uniform disc
    of radius DISC_RADIUS sigma, or the uniform ellipse of its Axis and Aspect (light_shading's
    module docstring, "Elongated lights": light_ellipse gives the ellipse's semi-axes and
    orientation, and the sums below run in its frame with the centre's offsets across and
    along its major axis in place of m_x, m_y, its minor semi-axis in place of b_x, the major in
    place of b_y; written here for a round light): with c = l x v,
    h_y^2 = (n.c)^2 (n.h)^2 / max(|c|^2 - (n.c)^2, CROSS2_MIN), h_x^2 = 1 - n.h^2 - h_y^2,
    m^2 = h^2 / max(n.h^2, NH2_MIN), b_x = max(DISC_RADIUS sigma / 2, SPREAD_MIN),
    vh = sqrt(max(v.h^2, VH2_MIN)), b_y = b_x / vh,
    D = mean(m_x^2 + m_y^2, b_x^2, alpha^2) (S(b_y) / S(b_x)) vh / max(n.h^2, NH2_MIN)^2,
    mean(d2, b2, a2) = 2 a2 / (pi root (root + p - b2)) for p = a2 + d2 >= b2, else
    (root + b2 - p) / (2 pi b2 root); root = sqrt((p + b2)^2 - 4 b2 d2),
    S(b) = sum_i dy_i C(m_x, b_x sqrt(1 - ((y_i - m_y) / b)^2), alpha^2 + y_i^2) over
    ELLIPSE_NODES Gauss-Legendre nodes in s (y = alpha tan s, s = s_c + d, s_c = atan(m_y /
    alpha), d from -atan2(b alpha, alpha^2 + m_y^2 - m_y b) to atan2(b alpha, alpha^2 + m_y^2 +
    m_y b), y_i - m_y = alpha sin d / (cos s cos s_c)), C the chord integral
    ((d - sin d) + 2 sin^2(phi) sin d) / (2 A^1.5), d = atan2(2 h sqrt A, A + x^2 - h^2),
    phi = (atan2(sqrt A, x - h) + atan2(sqrt A, x + h)) / 2, d - sin d by its series below
    SERIES_BELOW

D is GGX, G2 height-correlated Smith with Lambda = x / (2 (1 + sqrt(1 + x))),
x = alpha^2 (1 - mu^2) / mu^2 (ggx.smith_lambda, no cancellation), mu >= MU_MIN; F is the
approximate conductor Fresnel of Gulbrandsen's (n, k) (fresnel.fresnel_conductor_approx), per
channel from N and NK2 = n^2 + k^2. Mirrors addon/core/light_shading.shade (tests compare them).
"""

import math

import numpy as np

from ._spec import Graph
from .channel import ior_range

NAME = ".IW Light"
VERSION = 6  # 5: the ellipse model; 6: elongated lights (Axis, Aspect)
#: = addon.core.light_shading.DISC_RADIUS, ELLIPSE_NODES, SPREAD_MIN, SERIES_BELOW, VH2_MIN,
#: CROSS2_MIN, NH2_MIN, DISC_FLOOR and ggx.MU_MIN, ggx.ALPHA_EVAL_MIN (tests check).
DISC_RADIUS = math.sqrt(2.0)
ELLIPSE_NODES = 4
SPREAD_MIN = 1e-6
SERIES_BELOW = 0.5
VH2_MIN = 0.05
CROSS2_MIN = 1e-12
NH2_MIN = 1e-12
DISC_FLOOR = 1e-30
MU_MIN = 1e-6
ALPHA_MIN = 1e-3
#: = addon.core.light_shading.TEXELS_PER_LIGHT: texels per light in "env:lights".
TEXELS = 3


def smith_lambda(g, mu, alpha2):
    mu = g.math("MAXIMUM", mu, MU_MIN)
    mu2 = g.math("MULTIPLY", mu, mu)
    x = g.math("MULTIPLY", alpha2, g.math("DIVIDE", g.math("SUBTRACT", 1.0, mu2), mu2))
    root = g.math("SQRT", g.math("ADD", 1.0, x))
    return g.math("DIVIDE", x, g.math("MULTIPLY", 2.0, g.math("ADD", 1.0, root)))


def _square_less_4(g, s, p, q):
    """max(s^2 - 4 p q, DISC_FLOOR): the closed forms' discriminants."""
    four_pq = g.math("MULTIPLY", g.math("MULTIPLY", p, q), 4.0)
    return g.math("MAXIMUM", g.math("SUBTRACT", g.math("MULTIPLY", s, s), four_pq), DISC_FLOOR)


def disc_mean(g, d2, b2, a2):
    """Mean of the isotropic slope-space GGX over a disc (light_shading.disc_mean)."""
    p = g.math("ADD", a2, d2)
    pb = g.math("ADD", p, b2)
    root = g.math("SQRT", _square_less_4(g, pb, b2, d2))
    gap = g.math("SUBTRACT", p, b2)
    outside = g.math(
        "DIVIDE",
        g.math("MULTIPLY", a2, 2.0 / math.pi),
        g.math("MULTIPLY", root, g.math("MAXIMUM", g.math("ADD", root, gap), DISC_FLOOR)),
    )
    inside = g.math(
        "DIVIDE",
        g.math("SUBTRACT", root, gap),
        g.math(
            "MULTIPLY", g.math("MULTIPLY", g.math("MAXIMUM", b2, DISC_FLOOR), 2.0 * math.pi), root
        ),
    )
    # p >= b2: outside (the node's GREATER_THAN is strict; at p = b2 the branches agree)
    sel = g.math("LESS_THAN", gap, 0.0)
    return g.math("MULTIPLY_ADD", sel, g.math("SUBTRACT", inside, outside), outside)


def chord_integral(g, x, h, big_a, root_a, two_a_root):
    """int_{x-h}^{x+h} dt / (A + t^2)^2 (light_shading.chord_integral), from x, h, A, sqrt A and
    2 A sqrt A: ((d - sin d) + 2 sin^2(phi) sin d) / (2 A^1.5), d - sin d by its series below
    SERIES_BELOW."""
    d = g.math(
        "ARCTAN2",
        g.math("MULTIPLY", g.math("MULTIPLY", h, root_a), 2.0),
        g.math("SUBTRACT", g.math("MULTIPLY_ADD", x, x, big_a), g.math("MULTIPLY", h, h)),
    )
    phi = g.math(
        "ADD",
        g.math("ARCTAN2", root_a, g.math("SUBTRACT", x, h)),
        g.math("ARCTAN2", root_a, g.math("ADD", x, h)),
    )
    sin_phi = g.math("SINE", g.math("MULTIPLY", phi, 0.5))
    d2 = g.math("MULTIPLY", d, d)
    # d^3 / 6 (1 - d^2 / 20 (1 - d^2 / 42))
    inner = g.math("MULTIPLY_ADD", d2, -1.0 / 42.0, 1.0)
    series = g.math("MULTIPLY_ADD", g.math("MULTIPLY", d2, inner), -1.0 / 20.0, 1.0)
    series = g.math("MULTIPLY", g.math("MULTIPLY", d2, d), g.math("MULTIPLY", series, 1.0 / 6.0))
    sin_d = g.math("SINE", d)
    direct = g.math("SUBTRACT", d, sin_d)
    small = g.math("LESS_THAN", d, SERIES_BELOW)
    d_less_sin = g.math("MULTIPLY_ADD", small, g.math("SUBTRACT", series, direct), direct)
    spread = g.math("MULTIPLY", g.math("MULTIPLY", sin_phi, sin_phi), 2.0)
    return g.math("DIVIDE", g.math("MULTIPLY_ADD", spread, sin_d, d_less_sin), two_a_root)


def ellipse_sum(g, mx, my, bx, by, alpha, a2, nodes=ELLIPSE_NODES):
    """The GGX measure of the ellipse (light_shading.ellipse_sum) without its a^2 / pi: the nodes
    at offsets d from s_c = atan(my / alpha), y - my = alpha sin d / (cos s cos s_c)."""
    centre = g.math("ARCTAN2", my, alpha)
    cos_c = g.math("COSINE", centre)
    by_a = g.math("MULTIPLY", by, alpha)
    r2 = g.math("MULTIPLY_ADD", my, my, a2)
    my_by = g.math("MULTIPLY", my, by)
    lo = g.math("MULTIPLY", g.math("ARCTAN2", by_a, g.math("SUBTRACT", r2, my_by)), -1.0)
    width = g.math("SUBTRACT", g.math("ARCTAN2", by_a, g.math("ADD", r2, my_by)), lo)
    width_a = g.math("MULTIPLY", width, alpha)
    total = None
    for ti, wi in zip(*np.polynomial.legendre.leggauss(int(nodes)), strict=True):
        d = g.math("MULTIPLY_ADD", width, 0.5 * (1.0 + float(ti)), lo)
        c = g.math("COSINE", g.math("ADD", centre, d))
        offset = g.math(
            "DIVIDE", g.math("MULTIPLY", alpha, g.math("SINE", d)), g.math("MULTIPLY", c, cos_c)
        )
        y = g.math("ADD", my, offset)
        dy = g.math(
            "DIVIDE", g.math("MULTIPLY", width_a, 0.5 * float(wi)), g.math("MULTIPLY", c, c)
        )
        u = g.math("DIVIDE", offset, by)
        inside = g.math("MAXIMUM", g.math("SUBTRACT", 1.0, g.math("MULTIPLY", u, u)), 0.0)
        half = g.math("MULTIPLY", bx, g.math("SQRT", inside))
        big_a = g.math("MULTIPLY_ADD", y, y, a2)
        root_a = g.math("SQRT", big_a)
        two_a_root = g.math("MULTIPLY", g.math("MULTIPLY", big_a, root_a), 2.0)
        term = g.math("MULTIPLY", dy, chord_integral(g, mx, half, big_a, root_a, two_a_root))
        total = term if total is None else g.math("ADD", total, term)
    return total


def light_ellipse(g, c, ldir, vhc, bx, axis, aspect):
    """(minor, major semi-axis, cos theta, sin theta) of the light's half-vector ellipse in
    slope space (light_shading.light_ellipse)."""
    ex = g.vmath("DOT_PRODUCT", g.vmath("CROSS_PRODUCT", c, ldir), axis)
    ey = g.vmath("DOT_PRODUCT", c, axis)
    ex2 = g.math("MULTIPLY", ex, ex)
    norm2 = g.math("MULTIPLY_ADD", ey, ey, ex2)
    some = g.math("GREATER_THAN", norm2, CROSS2_MIN)  # no axis or no plane of incidence: round
    q = g.math("ADD", aspect, 0.0, clamp=True)
    q = g.math("MULTIPLY_ADD", some, g.math("SUBTRACT", q, 1.0), 1.0)
    q2 = g.math("MULTIPLY", q, q)
    s1_2 = g.math(
        "DIVIDE", g.math("MULTIPLY", g.math("MULTIPLY", bx, bx), 2.0), g.math("ADD", q2, 1.0)
    )
    s2_2 = g.math("MULTIPLY", q2, s1_2)
    safe = g.math("MAXIMUM", norm2, CROSS2_MIN)
    cos2 = g.math("MULTIPLY_ADD", some, g.math("SUBTRACT", g.math("DIVIDE", ex2, safe), 1.0), 1.0)
    sin2 = g.math("SUBTRACT", 1.0, cos2)
    sc = g.math("MULTIPLY", some, g.math("DIVIDE", g.math("MULTIPLY", ex, ey), safe))
    diff = g.math("SUBTRACT", s1_2, s2_2)
    vh2 = g.math("MULTIPLY", vhc, vhc)
    a = g.math("MULTIPLY_ADD", diff, cos2, s2_2)
    b = g.math("DIVIDE", g.math("MULTIPLY", diff, sc), vhc)
    cc = g.math("DIVIDE", g.math("MULTIPLY_ADD", diff, sin2, s2_2), vh2)
    half = g.math("MULTIPLY", g.math("SUBTRACT", a, cc), 0.5)
    major2 = g.math(
        "ADD",
        g.math("MULTIPLY", g.math("ADD", a, cc), 0.5),
        g.math("SQRT", g.math("MULTIPLY_ADD", b, b, g.math("MULTIPLY", half, half))),
    )
    minor2 = g.math("DIVIDE", g.math("DIVIDE", g.math("MULTIPLY", s1_2, s2_2), vh2), major2)
    theta = g.math("MULTIPLY", g.math("ARCTAN2", b, half), 0.5)
    return (
        g.math("SQRT", minor2),
        g.math("SQRT", major2),
        g.math("COSINE", theta),
        g.math("SINE", theta),
    )


def ellipse_ndf(g, n, v, ldir, h, nh, vh, alpha, a2, theta, axis, aspect):
    """GGX averaged over the ellipse of the light's half vectors (module docstring;
    light_shading.ellipse_ndf)."""
    bx = g.math("MAXIMUM", g.math("MULTIPLY", theta, 0.5 * DISC_RADIUS), SPREAD_MIN)
    vhc = g.math("SQRT", g.math("MAXIMUM", g.math("MULTIPLY", vh, vh), VH2_MIN))
    c = g.vmath("CROSS_PRODUCT", ldir, v)
    nc = g.vmath("DOT_PRODUCT", n, c)
    nc2 = g.math("MULTIPLY", nc, nc)
    nh2 = g.math("MULTIPLY", nh, nh)
    side = g.math("MAXIMUM", g.math("SUBTRACT", g.vmath("DOT_PRODUCT", c, c), nc2), CROSS2_MIN)
    hy2 = g.math("DIVIDE", g.math("MULTIPLY", nc2, nh2), side)
    hx2 = g.math("MAXIMUM", g.math("SUBTRACT", g.math("SUBTRACT", 1.0, nh2), hy2), 0.0)
    nh2s = g.math("MAXIMUM", nh2, NH2_MIN)
    mx2 = g.math("DIVIDE", hx2, nh2s)
    my2 = g.math("DIVIDE", hy2, nh2s)
    # signed slopes (light_shading._signed_slopes): x along c x l's image, y along c's
    sx = g.vmath("DOT_PRODUCT", c, g.vmath("CROSS_PRODUCT", n, h))
    sx = g.math("MULTIPLY_ADD", g.math("LESS_THAN", sx, 0.0), -2.0, 1.0)
    sy = g.math("MULTIPLY_ADD", g.math("GREATER_THAN", nc, 0.0), -2.0, 1.0)
    mx = g.math("MULTIPLY", sx, g.math("SQRT", mx2))
    my = g.math("MULTIPLY", sy, g.math("SQRT", my2))
    minor, major, cos_t, sin_t = light_ellipse(g, c, ldir, vhc, bx, axis, aspect)
    minor = g.math("MAXIMUM", minor, SPREAD_MIN)
    along = g.math("ABSOLUTE", g.math("MULTIPLY_ADD", cos_t, mx, g.math("MULTIPLY", sin_t, my)))
    across = g.math(
        "ABSOLUTE", g.math("SUBTRACT", g.math("MULTIPLY", cos_t, my), g.math("MULTIPLY", sin_t, mx))
    )
    on_ellipse = ellipse_sum(g, across, along, minor, major, alpha, a2)
    on_disc = ellipse_sum(g, across, along, minor, minor, alpha, a2)
    # (sum_E / sum_disc) minor / major; 1 where the disc's sum is 0 (light_shading.ellipse_ndf)
    some = g.math("GREATER_THAN", on_disc, DISC_FLOOR)
    ratio = g.math(
        "DIVIDE",
        g.math("MULTIPLY", on_ellipse, minor),
        g.math("MULTIPLY", major, g.math("MAXIMUM", on_disc, DISC_FLOOR)),
    )
    ratio = g.math("MULTIPLY_ADD", some, g.math("SUBTRACT", ratio, 1.0), 1.0)
    mean = disc_mean(g, g.math("ADD", mx2, my2), g.math("MULTIPLY", minor, minor), a2)
    dist = g.math(
        "DIVIDE", g.math("MULTIPLY", mean, ratio), g.math("MULTIPLY", nh2s, nh2s), label="D"
    )
    return g.math("MULTIPLY", dist, g.math("GREATER_THAN", nh, 0.0))


def build():
    g = Graph(NAME, VERSION, "One extracted light through the exact single-scatter BRDF")
    n = g.add_input("Normal", "vector", "Unit shading normal (world)", hide_value=True)
    v = g.add_input("View", "vector", "Unit direction towards the viewer (world)", hide_value=True)
    alpha = g.add_input("Alpha", "float", "GGX alpha = roughness^2", default=0.09)
    lam_o = g.add_input("Lambda O", "float", "Smith Lambda(n.v)", default=0.0)
    nv = g.add_input("NV", "float", "n.v, at least MU_MIN", default=1.0)
    ior = g.add_input("N", "vector", "Gulbrandsen n per channel", hide_value=True)
    nk2 = g.add_input("NK2", "vector", "n^2 + k^2 per channel", hide_value=True)
    ldir = g.add_input("Direction", "vector", "Unit direction to the light", hide_value=True)
    theta = g.add_input(
        "Spread", "float", "RMS angle of the light's power about Direction (radians)", default=0.0
    )
    power = g.add_input("Power", "color", "RGB power: radiance x solid angle", default=0.0)
    axis = g.add_input(
        "Axis",
        "vector",
        "Unit major axis of the light's shape, perpendicular to Direction (zero: round)",
        hide_value=True,
    )
    aspect = g.add_input(
        "Aspect",
        "float",
        "Minor over major RMS angle of the light's shape (1: round)",
        default=1.0,
        min=0.0,
        max=1.0,
    )
    g.add_output("Color", "color", "Reflected radiance of this light")

    nl = g.vmath("DOT_PRODUCT", n, ldir)
    h = g.vmath("NORMALIZE", g.vmath("ADD", v, ldir))
    nh = g.math("MAXIMUM", g.vmath("DOT_PRODUCT", n, h), 0.0)
    vh = g.math("ADD", g.vmath("DOT_PRODUCT", v, h), 0.0, clamp=True)
    a = g.math("MAXIMUM", alpha, ALPHA_MIN)
    a2 = g.math("MULTIPLY", a, a)
    dist = ellipse_ndf(g, n, v, ldir, h, nh, vh, a, a2, theta, axis, aspect)
    lam_i = smith_lambda(g, nl, a2)
    g2 = g.math("DIVIDE", 1.0, g.math("ADD", g.math("ADD", 1.0, lam_o), lam_i), label="G2")
    scale = g.math("DIVIDE", g.math("MULTIPLY", dist, g2), g.math("MULTIPLY", 4.0, nv))
    scale = g.math("MULTIPLY", scale, g.math("GREATER_THAN", nl, 0.0))
    # F = (rs + rp) / 2, rs = (nk2 - 2nc + c^2) / (nk2 + 2nc + c^2),
    # rp = (nk2 c^2 - 2nc + 1) / (nk2 c^2 + 2nc + 1), c = v.h
    c2 = g.math("MULTIPLY", vh, vh)
    two_nc = g.vmath("SCALE", ior, scale=g.math("MULTIPLY", vh, 2.0))
    c2v = g.vmath("SCALE", (1.0, 1.0, 1.0), scale=c2)
    rs = g.vmath(
        "DIVIDE",
        g.vmath("ADD", g.vmath("SUBTRACT", nk2, two_nc), c2v),
        g.vmath("ADD", g.vmath("ADD", nk2, two_nc), c2v),
    )
    nk2c2 = g.vmath("SCALE", nk2, scale=c2)
    rp = g.vmath(
        "DIVIDE",
        g.vmath("ADD", g.vmath("SUBTRACT", nk2c2, two_nc), (1.0, 1.0, 1.0)),
        g.vmath("ADD", g.vmath("ADD", nk2c2, two_nc), (1.0, 1.0, 1.0)),
    )
    f = g.vmath("SCALE", g.vmath("ADD", rs, rp), scale=0.5, label="F")
    g.set_output("Color", g.vmath("SCALE", g.vmath("MULTIPLY", f, power), scale=scale))
    return g


def ior_terms(g, r, tint):
    """(N, NK2) per channel from Gulbrandsen's reflectivity r and edge tint (fresnel.rg_to_nk),
    scalars per channel -> two vectors (channel.ior_range: r clamped to R_MAX as in the core)."""
    ns, nk2s = [], []
    for c in range(3):
        n_min, n_max = ior_range(g, r[c])
        n = g.math("MULTIPLY_ADD", tint[c], g.math("SUBTRACT", n_min, n_max), n_max)
        k2 = g.math(
            "MULTIPLY",
            g.math("SUBTRACT", n_max, n),
            g.math("SUBTRACT", n, g.math("DIVIDE", 1.0, n_max)),
        )
        k2 = g.math("MAXIMUM", k2, 0.0)
        ns.append(n)
        nk2s.append(g.math("MULTIPLY_ADD", n, n, k2))
    return g.combine_xyz(*ns), g.combine_xyz(*nk2s)
