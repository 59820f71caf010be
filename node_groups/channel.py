"""`.IW Channel`: the per-colour-channel directional terms of the Imageworks model.

For one channel's reflectivity r and edge tint g (the tables are grey, so each channel reads
its own (r, g)):
  E_F  = sum_k U_k(mu, rough) V_k(r, g)          rank-4 Fresnel basis (addon/core/ef_basis.py)
  F_ms = F_avg^2 E_avg / (1 - F_avg (1 - E_avg))  (THEORY 2.3; F_avg from luts/F_avg)
  D0   = D0(mu, rough, r)                         luts/D0, trilinear (two r slices)
Basis, Basis A: U_0..2 and U_3 at (mu, rough), looked up once for all channels.
F_avg and the E_F coefficients are read at (r, y), y = the edge-tint coordinate
ln(n_max / n) / ln(n_max / n_min) of addon/core/fresnel.tint_coordinate (along g both jump
within 1 - g ~ (1 - r)^2 of g = 1, where measured metals' red channels sit).
"""

from . import bilerp, lut_taps
from ._spec import Graph

NAME = ".IW Channel"
VERSION = 2  # 2: the tables' edge-tint coordinate


def bilinear(g, key, taps, label=""):
    """Four Closest taps of image `key` at the coordinates of a taps group, blended:
    (Color, Alpha). taps: {"U0", "U1", "V0", "V1", "Fx", "Fy"}."""
    sub = bilerp.build()
    ins = {}
    for k in ("00", "10", "01", "11"):
        uv = g.combine_xyz(taps[f"U{k[0]}"], taps[f"V{k[1]}"])
        col, alpha = g.image(key, uv, label=f"{label} {k}".strip())
        ins[f"C{k}"], ins[f"A{k}"] = col, alpha
    out = g.group(sub, Fx=taps["Fx"], Fy=taps["Fy"], **ins)
    return out["Color"], out["Alpha"]


def table_taps(g, x, y, shape, offset_x=0.0, count_x=None, width=None):
    """LUT Taps instance for a node table of `shape` (height, width) (or a tile of it)."""
    h, w = shape
    return g.group(
        lut_taps.build(),
        X=x,
        Y=y,
        **{
            "Count X": float(count_x or w),
            "Count Y": float(h),
            "Offset X": offset_x,
            "Offset Y": 0.0,
            "Width": float(width or w),
            "Height": float(h),
        },
    )


#: addon.core.fresnel.R_MAX: n_max = inf at r = 1.
R_MAX = 1.0 - 1e-6
#: Base of the Math node's LOGARITHM for the natural logarithm.
E = 2.718281828459045


def ior_range(g, r):
    """(n_min, n_max) of Gulbrandsen's IOR range at reflectivity r (r clamped to R_MAX):
    (1 - r) / (1 + r) and (1 + sqrt r) / (1 - sqrt r) (addon.core.fresnel.n_min, n_max)."""
    rc = g.math("MINIMUM", r, R_MAX)
    s = g.math("SQRT", rc)
    n_min = g.math("DIVIDE", g.math("SUBTRACT", 1.0, rc), g.math("ADD", 1.0, rc))
    n_max = g.math("DIVIDE", g.math("ADD", 1.0, s), g.math("SUBTRACT", 1.0, s))
    return n_min, n_max


def tint_coordinate(g, r, gt):
    """y = ln(n_max / n) / ln(n_max / n_min) with n = n_min + (1 - g) (n_max - n_min) over
    ior_range(r): the node form of addon.core.fresnel.tint_coordinate (y = 0 where the range is
    empty, r = 0: the tables do not depend on g there). Both logarithms' arguments are >= 1."""
    lo, hi = ior_range(g, r)
    n = g.math("MULTIPLY_ADD", g.math("SUBTRACT", 1.0, gt), g.math("SUBTRACT", hi, lo), lo)
    top = g.math("LOGARITHM", g.math("DIVIDE", hi, n), E)
    span = g.math("LOGARITHM", g.math("DIVIDE", hi, lo), E)
    return g.math("DIVIDE", top, span, label="edge-tint coordinate")


def build(lut_shapes):
    g = Graph(NAME, VERSION, "Per-channel E_F, F_ms and D0 from the tables")
    r = g.add_input("R", "float", "Reflectivity of this channel, in [0, 1]", default=0.5)
    gt = g.add_input("G", "float", "Edge tint of this channel, in [0, 1]", default=0.5)
    e_avg = g.add_input("E Avg", "float", "E_avg(rough)", default=1.0)
    basis = g.add_input("Basis", "color", "U_0, U_1, U_2 at (mu, rough)", default=0.0)
    basis_a = g.add_input("Basis A", "float", "U_3 at (mu, rough)", default=0.0)
    d0_taps = {}
    for k, what in (("U0", "u of column i0"), ("U1", "u of column i1")):
        d0_taps[k] = g.add_input(f"D0 {k}", "float", f"D0's first r slice at mu: {what}")
    for k, what in (("V0", "v of row j0"), ("V1", "v of row j1")):
        d0_taps[k] = g.add_input(f"D0 {k}", "float", f"D0 at rough: {what}")
    d0_taps["Fx"] = g.add_input("D0 Fx", "float", "Bilinear fraction along mu", default=0.0)
    d0_taps["Fy"] = g.add_input("D0 Fy", "float", "Bilinear fraction along rough", default=0.0)
    g.add_output("EF", "float", "Fresnel-weighted single-scatter albedo E_F")
    g.add_output("Fms", "float", "Multiple-scattering Fresnel factor F_ms")
    g.add_output("D0", "float", "D0(mu, rough, r): albedo of the g = 0 specular")

    y = tint_coordinate(g, r, gt)
    rg = table_taps(g, r, y, lut_shapes["EF_coeff"])
    v_col, v_a = bilinear(g, "lut:EF_coeff", rg, "V")
    g.set_output("EF", g.math("MULTIPLY_ADD", basis_a, v_a, g.vmath("DOT_PRODUCT", basis, v_col)))

    fa_taps = table_taps(g, r, y, lut_shapes["F_avg"])
    fa_col, _ = bilinear(g, "lut:F_avg", fa_taps, "F_avg")
    f_avg = g.separate_color(fa_col)[0]
    num = g.math("MULTIPLY", g.math("MULTIPLY", f_avg, f_avg), e_avg)
    den = g.math("SUBTRACT", 1.0, g.math("MULTIPLY", f_avg, g.math("SUBTRACT", 1.0, e_avg)))
    g.set_output("Fms", g.math("DIVIDE", num, g.math("MAXIMUM", den, 1e-12)))

    n_r, n_mu = lut_shapes["D0_n_r"], lut_shapes["D0_n_mu"]
    w = lut_shapes["D0"][1]
    t = g.math("MULTIPLY", g.math("ADD", r, 0.0, clamp=True), float(n_r - 1))
    k0 = g.math("MINIMUM", g.math("FLOOR", t), float(max(n_r - 2, 0)))
    k1 = g.math("MINIMUM", g.math("ADD", k0, 1.0), float(n_r - 1))
    fr = g.math("SUBTRACT", t, k0)
    slices = []
    for k in (k0, k1):
        # Slice k is slice 0 shifted by k n_mu texels: shift the shared taps, do not recompute.
        shift = g.math("MULTIPLY", k, float(n_mu) / float(w))
        taps = dict(d0_taps)
        taps.update(U0=g.math("ADD", d0_taps["U0"], shift), U1=g.math("ADD", d0_taps["U1"], shift))
        slices.append(bilinear(g, "lut:D0", taps, "D0")[0])
    d0 = g.separate_color(g.mix(fr, slices[0], slices[1]))[0]
    g.set_output("D0", d0)
    return g
