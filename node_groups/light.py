"""`.IW Light`: one extracted light shaded with the exact single-scatter BRDF (issue 4, rung 5).

    L = D(h) G2(n.v, n.l; alpha) F(v.h) / (4 n.v) Phi,  h = normalize(v + l),  n.l > 0,
    D = GGX averaged over the light as a uniform disc of radius DISC_RADIUS sigma
    (light_shading's module docstring): with c = l x v,
    h_y^2 = (n.c)^2 (n.h)^2 / max(|c|^2 - (n.c)^2, CROSS2_MIN), h_x^2 = 1 - n.h^2 - h_y^2,
    m^2 = h^2 / max(n.h^2, NH2_MIN), b_x^2 = (DISC_RADIUS sigma / 2)^2,
    vh = sqrt(max(v.h^2, VH2_MIN)), k = vh^(b_x^2 / (alpha^2 + b_x^2 + ASPECT_FALLOFF m^2)),
    D = k mean(m_x^2 + k^2 m_y^2, b_x^2 k / vh, alpha^2 k) / max(n.h^2, NH2_MIN)^2,
    mean(d2, b2, a2) = 2 a2 / (pi root (root + p - b2)) for p = a2 + d2 >= b2, else
    (root + b2 - p) / (2 pi b2 root); root = sqrt((p + b2)^2 - 4 b2 d2)

D is GGX, G2 height-correlated Smith with Lambda = x / (2 (1 + sqrt(1 + x))),
x = alpha^2 (1 - mu^2) / mu^2 (ggx.smith_lambda, no cancellation), mu >= MU_MIN; F is the
approximate conductor Fresnel of Gulbrandsen's (n, k) (fresnel.fresnel_conductor_approx), per
channel from N and NK2 = n^2 + k^2. Mirrors addon/core/light_shading.shade (tests compare them).
"""

import math

from ._spec import Graph

NAME = ".IW Light"
VERSION = 4
#: = addon.core.light_shading.DISC_RADIUS, ASPECT_FALLOFF, VH2_MIN, CROSS2_MIN, NH2_MIN,
#: DISC_FLOOR and ggx.MU_MIN, ggx.ALPHA_EVAL_MIN (tests check).
DISC_RADIUS = math.sqrt(2.0)
ASPECT_FALLOFF = 0.25
VH2_MIN = 0.05
CROSS2_MIN = 1e-12
NH2_MIN = 1e-12
DISC_FLOOR = 1e-30
MU_MIN = 1e-6
ALPHA_MIN = 1e-3


def smith_lambda(g, mu, alpha2):
    mu = g.math("MAXIMUM", mu, MU_MIN)
    mu2 = g.math("MULTIPLY", mu, mu)
    x = g.math("MULTIPLY", alpha2, g.math("DIVIDE", g.math("SUBTRACT", 1.0, mu2), mu2))
    root = g.math("SQRT", g.math("ADD", 1.0, x))
    return g.math("DIVIDE", x, g.math("MULTIPLY", 2.0, g.math("ADD", 1.0, root)))


def disc_mean(g, d2, b2, a2):
    """Mean of the isotropic slope-space GGX over a disc (light_shading.disc_mean)."""
    p = g.math("ADD", a2, d2)
    pb = g.math("ADD", p, b2)
    root = g.math(
        "SQRT",
        g.math(
            "MAXIMUM",
            g.math(
                "SUBTRACT",
                g.math("MULTIPLY", pb, pb),
                g.math("MULTIPLY", 4.0, g.math("MULTIPLY", b2, d2)),
            ),
            DISC_FLOOR,
        ),
    )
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


def disc_ndf(g, n, v, ldir, nh, vh, a2, theta):
    """GGX averaged over the light as a uniform disc (module docstring; light_shading.disc_ndf)."""
    bx2 = g.math("MULTIPLY", g.math("MULTIPLY", theta, theta), 0.25 * DISC_RADIUS * DISC_RADIUS)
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
    spread = g.math("MULTIPLY_ADD", g.math("ADD", mx2, my2), ASPECT_FALLOFF, g.math("ADD", a2, bx2))
    k = g.math("POWER", vhc, g.math("DIVIDE", bx2, spread), label="k")
    d2 = g.math("MULTIPLY_ADD", g.math("MULTIPLY", k, k), my2, mx2)
    b2 = g.math("DIVIDE", g.math("MULTIPLY", bx2, k), vhc)
    mean = disc_mean(g, d2, b2, g.math("MULTIPLY", a2, k))
    dist = g.math("DIVIDE", g.math("MULTIPLY", k, mean), g.math("MULTIPLY", nh2s, nh2s), label="D")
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
    g.add_output("Color", "color", "Reflected radiance of this light")

    nl = g.vmath("DOT_PRODUCT", n, ldir)
    h = g.vmath("NORMALIZE", g.vmath("ADD", v, ldir))
    nh = g.math("MAXIMUM", g.vmath("DOT_PRODUCT", n, h), 0.0)
    vh = g.math("ADD", g.vmath("DOT_PRODUCT", v, h), 0.0, clamp=True)
    a = g.math("MAXIMUM", alpha, ALPHA_MIN)
    a2 = g.math("MULTIPLY", a, a)
    dist = disc_ndf(g, n, v, ldir, nh, vh, a2, theta)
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
    scalars per channel -> two vectors. R_MAX = 1 - 1e-6 as in the core."""
    ns, nk2s = [], []
    for c in range(3):
        rc = g.math("MINIMUM", r[c], 1.0 - 1e-6)
        sr = g.math("SQRT", rc)
        n_min = g.math("DIVIDE", g.math("SUBTRACT", 1.0, rc), g.math("ADD", 1.0, rc))
        n_max = g.math("DIVIDE", g.math("ADD", 1.0, sr), g.math("SUBTRACT", 1.0, sr))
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
