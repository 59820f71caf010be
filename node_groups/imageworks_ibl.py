"""`Imageworks IBL`: the whole material under the baked environment (issue 4).

    L = P(R; rough) E_F(mu_o)                                single scatter (split integral)
      + (1 - E(mu_o)) F_ms M(n; rough)                       multiple scattering (KC17)
      + rho (1 - g) (1 - D0(mu_o)) Q(n; rough, r)            improved diffuse (Square Enix 2020)
    conventional variant: rho (1 - D'(mu_o)) Q(n; rough, r), D' = E_F + (1 - E) F_ms
    (it reuses the D0-kernel map Q; documented approximation, docs/node_group.md)

THEORY 5.6 and 10. mu_o = n.v clamped to [0, 1]; R = 2 (n.v) n - v; every input is clamped to
[0, 1] first. Sampling:
  P    default: the levels in one atlas ("env:spec_atlas", tiles listed in "env:spec_dir"),
       Closest taps with manual bilinear at the two nearest levels (exact); option
       "environment": Environment Texture Linear per level ("env:spec:<l>", no mipmaps, no
       seam, but the GPU's bilinear weights: measured coarse on llvmpipe).
  M, Q Closest taps with manual bilinear into one atlas each ("env:M": levels stacked in y;
       "env:Q": x = reflectivity slice, y = roughness level), exact.
  LUTs Closest taps with manual bilinear (".IW LUT Taps"), exact.
Outputs: Shader = Emission of L (strength 1, so Eevee's own lighting adds nothing), Color = L.
"""

import math

from . import channel, equirect_taps, light
from ._spec import Graph

NAME = "Imageworks IBL"
VERSION = 1

#: Default table shapes (height, width) of luts/ (checked by the builder against the images).
LUT_SHAPES = {
    "ggx_E": (32, 32),
    "ggx_E_avg": (1, 32),
    "EF_basis": (32, 32),
    "EF_coeff": (64, 128),
    "F_avg": (32, 32),
    "D0": (32, 1024),
    "D0_n_mu": 32,
    "D0_n_r": 32,
    "mix_full": (11, 54),
    "mix_residual": (11, 54),
    "mix_n_mu": 9,
}


#: Roughness of the bake's default specular levels (addon/core/env/prefilter.DEFAULT_ROUGH;
#: tests/test_node_groups.py checks they agree).
SPECULAR_ROUGH = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0) + (
    1.25,
    1.5,
    2.0,
)


def default_layout():
    """A layout with the environment-bake defaults (17 specular levels, 8 M levels, Q at 7
    roughness x 4 reflectivity nodes)."""
    return {
        "lut": dict(LUT_SHAPES),
        "specular_rough": list(SPECULAR_ROUGH),
        "specular_sampling": "atlas",
        "specular_atlas": {"width": 1024, "height": 1024},
        "light_texels": light.TEXELS,
        "multiple": {"width": 64, "height": 32, "levels": 8, "rough0": 0.0, "rough_step": 1 / 7},
        "diffuse": {
            "width": 64,
            "height": 32,
            "n_rough": 7,
            "n_r": 4,
            "rough0": 0.0,
            "rough_step": 1 / 6,
            "r0": 0.0,
            "r_step": 1 / 3,
        },
    }


def default_lobe_layout(lights=0, roughs=(0.3,), orients=16, mu_count=8, mu_lo=0.15):
    """layout["lobe"] of rung 6's rows at `roughs` with the bake's defaults (node_images.
    lobe_atlas; env/bake.lobe_height: 128 below rough 0.35, else 64), every light shaded: for
    builds without a bake (benches, tests)."""
    rows, y0 = [], 0
    for r in roughs:
        h = 128 if r < 0.35 else 64
        rows.append({"rough": float(r), "height": h, "y0": y0, "gates": [1.0] * lights})
        y0 += 2 * mu_count * h
    return {
        "rows": rows,
        "orients": orients,
        "mu_count": mu_count,
        "theta_step": math.acos(mu_lo) / (mu_count - 1),
        "width": max(orients * 2 * r["height"] for r in rows),
        "height": y0,
    }


def _hat_weights(g, x, nodes):
    """Piecewise-linear hat weight of each node of the sorted list `nodes` at x."""
    out = []
    for i, b in enumerate(nodes):
        parts = []
        if i > 0:
            a = nodes[i - 1]
            parts.append(g.math("MULTIPLY_ADD", x, 1.0 / (b - a), -a / (b - a)))
        if i < len(nodes) - 1:
            c = nodes[i + 1]
            parts.append(g.math("MULTIPLY_ADD", x, -1.0 / (c - b), c / (c - b)))
        if not parts:
            out.append(1.0)
        elif len(parts) == 1:
            out.append(g.math("ADD", parts[0], 0.0, clamp=True))
        else:
            out.append(g.math("MINIMUM", parts[0], parts[1], clamp=True))
    return out


def _axis_t(g, x, first, step, count):
    """Continuous index t = (x - first) / step of a uniform axis, clamped to [0, count - 1]."""
    t = g.math("MULTIPLY_ADD", x, 1.0 / step, -first / step)
    return g.math("MINIMUM", g.math("MAXIMUM", t, 0.0), float(count - 1))


def _level(g, x, first, step, count):
    """Uniform levels first + l step: (l0, fraction) with l0 <= count - 2."""
    t = _axis_t(g, x, first, step, count)
    l0 = g.math("MINIMUM", g.math("FLOOR", t), float(max(count - 2, 0)))
    return l0, g.math("SUBTRACT", t, l0)


def _atlas_taps(g, uv, tile):
    """Taps of tile (0, 0) of an equirect atlas; other tiles shift them (_atlas)."""
    return g.group(
        equirect_taps.build(),
        X=uv["U"],
        Y=uv["V"],
        **{
            "Count X": float(tile["width"]),
            "Count Y": float(tile["height"]),
            "Offset X": 0.0,
            "Offset Y": 0.0,
            "Width": float(tile["atlas_width"]),
            "Height": float(tile["atlas_height"]),
        },
    )


def _atlas(g, key, base, tile, offset_x, offset_y, alpha=False):
    """Bilinear lookup in the tile at texel offset (offset_x, offset_y) of an equirect atlas:
    its Color, or (Color, Alpha) with alpha=True."""
    fx = offset_x / float(tile["atlas_width"]) if isinstance(offset_x, float) else None
    sx = fx if fx is not None else g.math("DIVIDE", offset_x, float(tile["atlas_width"]))
    sy = g.math("DIVIDE", offset_y, float(tile["atlas_height"]))
    taps = dict(base)
    if not (isinstance(sx, float) and sx == 0.0):
        taps.update(U0=g.math("ADD", base["U0"], sx), U1=g.math("ADD", base["U1"], sx))
    taps.update(V0=g.math("ADD", base["V0"], sy), V1=g.math("ADD", base["V1"], sy))
    out = channel.bilinear(g, key, taps, key)
    return out if alpha else out[0]


def _level_index(g, x, nodes):
    """Continuous level index t(x) on sorted nodes: sum of clamped ramps, t in [0, L - 1]."""
    t = 0.0
    for a, b in zip(nodes[:-1], nodes[1:], strict=True):
        ramp = g.math("MULTIPLY_ADD", x, 1.0 / (b - a), -a / (b - a), clamp=True)
        t = ramp if isinstance(t, float) else g.math("ADD", t, ramp)
    return t


def _specular_atlas(g, rough, refl_dir, lay, t=None, free=None):
    """P(R; rough) from the level atlas: the two nearest levels, exact manual bilinear each.

    The tile of level l comes from the directory image (Closest): (x0, y0, width, height).
    t: the level coordinate of rough, when the caller has it (_level_index). A bake with
    light-free copies has a second directory row (layout "specular_atlas" "free_rough"): free
    (a 0/1 socket) picks it; without free, row 0 (the levels as scheduled).
    """
    nodes = list(lay["specular_rough"])
    count = len(nodes)
    atlas = lay["specular_atlas"]
    if t is None:
        t = _level_index(g, rough, nodes) if count > 1 else 0.0
    l0 = g.math("MINIMUM", g.math("FLOOR", t), float(max(count - 2, 0)))
    frac = g.math("SUBTRACT", t, l0)
    uv = g.group(equirect_taps.build_uv(), Direction=refl_dir)
    cols = []
    rows = 2 if "free_rough" in atlas else 1  # the directory's rows (free copies: 2)
    v = 0.5 / rows if free is None else g.math("MULTIPLY_ADD", free, 0.5, 0.25)
    for dl in (0.0, 1.0):
        lev = g.math("MINIMUM", g.math("ADD", l0, dl), float(count - 1))
        u = g.math("DIVIDE", g.math("ADD", lev, 0.5), float(count))
        tile, height = g.image("env:spec_dir", g.combine_xyz(u, v), label="level tile")
        x0, y0, width = g.separate_color(tile)
        taps = g.group(
            equirect_taps.build(),
            X=uv["U"],
            Y=uv["V"],
            **{
                "Count X": width,
                "Count Y": height,
                "Offset X": x0,
                "Offset Y": y0,
                "Width": float(atlas["width"]),
                "Height": float(atlas["height"]),
            },
        )
        cols.append(channel.bilinear(g, "env:spec_atlas", taps, "specular")[0])
    return g.mix(frac, cols[0], cols[1])


#: The sub-group of one fitted lookup (rungs 4 and 5 instance it 2 K times). Its nodes depend on
#: the layout's levels, atlas, table and light count, like the main group's, and it is rebuilt
#: with it (nodes.build).
SPECULAR_LOOKUP = ".IW Specular Lookup"
_TAPS = ("U0", "U1", "V0", "V1", "Fx", "Fy")


def free_switch(g, row_rough, lay):
    """1 for a table row whose lookups read the light-free levels and open every light's gate
    (its roughness >= the bake's free_rough, lookup_mix.is_free), else 0; None for a bake
    without copies. Per row, not per pixel: a pixel between rows blends a scheduled and a free
    row linearly, so the radiance stays continuous in roughness."""
    free_rough = lay.get("specular_atlas", {}).get("free_rough")
    if free_rough is None:
        return None
    return g.math("GREATER_THAN", row_rough, float(free_rough) - FREE_EPS, label="row free")


#: Tolerance of the free-pixel test (addon/core/lookup_mix.FREE_EPS; a test checks they agree).
FREE_EPS = 1e-6


def specular_lookup(lay, table, n_lights=0):
    """`.IW Specular Lookup`: lookup k of a fitted mixture's table row (_fitted_pair).

    Reads (t, s, w, w^G) from "lut:<table>" at the row's taps shifted by Column (k n_mu / width);
    Color = w P(normalize(n + t (R - n)); min(s rough, the last level's rough)) from the level atlas
    and Grazing = w^G P (the grazing lobe's weight, lookup_mix.grazing_weights)
    (the levels above rough 1 are wider GGX kernels that only these lookups read)
    (_specular_atlas); Gate j = w Share clamp(c - m_j + 1, 0, 1), c the level coordinate of
    that roughness and m_j = From Level j, light j's first level (lookup_mix.light_gates).
    On a bake with light-free copies (rung 5), Lights Free = 1 reads them (the directory's
    second row) and opens every gate: Gate j = w Share (free_switch).

    A sub-group so that the main group stays small: Blender updates a node tree on every
    node, link and value set while it is built, at a cost that grows with the tree, so one
    tree of N nodes costs ~N^2 to build (bench build).
    """
    g = Graph(SPECULAR_LOOKUP, 2, "One fitted prefiltered lookup of the level atlas")
    n = g.add_input("Normal", "vector", "Unit shading normal n (world space)", hide_value=True)
    refl_dir = g.add_input("Reflection", "vector", "Mirror direction R", hide_value=True)
    rough = g.add_input(
        "Roughness", "float", "Perceptual roughness in [0, 1]", default=0.3, min=0.0, max=1.0
    )
    taps = {
        k: g.add_input(f"Table {k}", "float", f"The table row's taps: {k} (LUT Taps)")
        for k in _TAPS
    }
    column = g.add_input("Column", "float", "u offset of lookup k's columns: k n_mu / width")
    share = g.add_input("Row Share", "float", "Weight of this table row (for the gates)")
    from_levels = [
        g.add_input(f"From Level {j}", "float", f"First level without light {j}")
        for j in range(n_lights)
    ]
    has_free = n_lights > 0 and "free_rough" in lay.get("specular_atlas", {})
    free = None
    if has_free:
        free = g.add_input(
            "Lights Free", "float", "1: read the light-free levels, every gate open", default=0.0
        )
    g.add_output("Color", "color", "w times the prefiltered radiance of the lookup")
    g.add_output("Grazing", "color", "The grazing lobe's weight times the same radiance")
    for j in range(n_lights):
        g.add_output(f"Gate {j}", "float", f"This lookup's share of light {j}'s gate")
    tk = dict(taps)
    tk.update(U0=g.math("ADD", taps["U0"], column), U1=g.math("ADD", taps["U1"], column))
    mix_col, w_g = channel.bilinear(g, f"lut:{table}", tk, "mix")
    t, s, w = g.separate_color(mix_col)
    nodes = list(lay["specular_rough"])
    d = g.vmath(
        "NORMALIZE",
        g.vmath("ADD", n, g.vmath("SCALE", g.vmath("SUBTRACT", refl_dir, n), scale=t)),
        label="lookup direction",
    )
    r_k = g.math("MINIMUM", g.math("MULTIPLY", s, rough), float(nodes[-1]))
    c_k = _level_index(g, r_k, nodes) if len(nodes) > 1 else 0.0
    col = _specular_atlas(g, r_k, d, lay, t=c_k, free=free)
    g.set_output("Color", g.vmath("SCALE", col, scale=w))
    g.set_output("Grazing", g.vmath("SCALE", col, scale=w_g))
    if n_lights:
        w_eff = g.math("MULTIPLY", w, share)
        for j, m_j in enumerate(from_levels):
            on = g.math("ADD", g.math("SUBTRACT", c_k, m_j), 1.0, clamp=True)
            if free is not None:
                on = g.math("MAXIMUM", on, free)
            g.set_output(f"Gate {j}", g.math("MULTIPLY", w_eff, on))
    return g


TERMS = ("single", "multiple", "diffuse")


#: Where the single-scatter lookup reads the prefiltered levels (issue 4's quality ladder):
#: "reflection" = rung 1, the mirror direction R of the talk / Karis 2013; "dominant" = rung 2,
#: Frostbite's dominant direction normalize(lerp(n, R, s (sqrt s + alpha))), s = 1 - alpha
#: (Lagarde & de Rousiers 2014 listing 22; Eevee, Filament), faded in with roughness; "fitted" =
#: rung 4, six lookups on the n..R arc with directions, widths and weights per (mu_o, rough
#: row) fitted offline against the exact lobe (addon/core/lookup_mix.py, table "lut:mix_full");
#: "lights" = rung 5, the bake's extracted lights shaded with the exact BRDF (.IW Light) plus
#: the residual's levels read by its own fitted lookups ("lut:mix_residual"; the layout must
#: come from a bake with lights); "lobe" = rung 6, lobe levels (the environment prefiltered
#: with the exact lobe per mu_o and orientation, addon/core/env/lobe_levels.py; a bake with
#: EnvConfig.lobe_rough) plus the lights its rows do not keep (.IW Light). Measured error and
#: cost of each: docs/beyond_split_sum.md, docs/accuracy.md.
LOOKUPS = ("dominant", "reflection", "fitted", "lights", "lobe")
#: The default rung (probe, world bakes, build(lookup=None)): chosen on the speed/error front,
#: docs/accuracy.md. A layout without lights (a bake made without extraction) has nothing for
#: rung 5 to shade, so the default resolves to rung 4 there (resolve_lookup).
DEFAULT_LOOKUP = "lights"


def resolve_lookup(lookup, layout):
    """lookup, or for None the default rung the layout supports (DEFAULT_LOOKUP; "fitted" when
    the default is "lights" and the layout has no lights)."""
    if lookup is not None:
        return lookup
    if DEFAULT_LOOKUP == "lights" and not (layout or {}).get("lights"):
        return "fitted"
    return DEFAULT_LOOKUP


#: The dominant direction's lean fades in over rough [GATE_LO, GATE_LO + GATE_SPAN].
GATE_LO = 0.3
GATE_SPAN = 0.25


def _fitted_pair(g, table, mu, rough, n, refl_dir, lay, from_levels=()):
    """(1 - f) M_i0 + f M_i0+1 with M_i = sum_k w_ik(mu_o) P(normalize(lerp(n, R, t_ik));
    clamp(s_ik rough)): the fitted mixtures of the two table rows around rough, each read at
    its own row (linear in mu_o only) from "lut:<table>" (lookup_mix.table_image, predict).

    Returns (prefiltered, grazing, gates): grazing = the same lookups with the grazing lobe's
    weights (M_G, lookup_mix.grazing_weights); gates[j] = sum over the lookups of their weight times
    clamp(c_k - m_j + 1, 0, 1), c_k the lookup's level coordinate and m_j = from_levels[j] (a
    socket): the share of the level weights on levels without light j
    (lookup_mix.light_gates).
    """
    shape = lay["lut"][table]
    n_rows, n_mu = shape[0], lay["lut"]["mix_n_mu"]
    lookup_sub = specular_lookup(lay, table, len(from_levels))
    gates = [None] * len(from_levels)
    t_row = g.math("MULTIPLY", rough, float(n_rows - 1))
    r0 = g.math("MINIMUM", g.math("FLOOR", t_row), float(n_rows - 2))
    frac = g.math("SUBTRACT", t_row, r0)
    rows = []
    for dr in (0.0, 1.0):
        y = g.math("DIVIDE", g.math("ADD", r0, dr), float(n_rows - 1))  # the row's roughness
        taps = channel.table_taps(g, mu, y, shape, count_x=n_mu, width=shape[1])
        share = frac if dr else g.math("SUBTRACT", 1.0, frac)
        free = free_switch(g, y, lay) if from_levels else None  # rung 5 only
        extra = {} if free is None else {"Lights Free": free}
        total = total_g = None
        for k in range(shape[1] // n_mu):  # the table's lookups per row (lookup_mix.K)
            one = g.group(
                lookup_sub,
                label=f"lookup {int(dr)}{k}",
                Normal=n,
                Reflection=refl_dir,
                Roughness=rough,
                Column=float(k * n_mu) / float(shape[1]),
                **{f"Table {key}": taps[key] for key in _TAPS},
                **{"Row Share": share},
                **{f"From Level {j}": m_j for j, m_j in enumerate(from_levels)},
                **extra,
            )
            term, term_g = one["Color"], one["Grazing"]
            total = term if total is None else g.vmath("ADD", total, term)
            total_g = term_g if total_g is None else g.vmath("ADD", total_g, term_g)
            for j in range(len(from_levels)):
                part = one[f"Gate {j}"]
                gates[j] = part if gates[j] is None else g.math("ADD", gates[j], part)
        rows.append((total, total_g))
    mixed = [g.mix(frac, rows[0][i], rows[1][i]) for i in (0, 1)]
    return mixed[0], mixed[1], gates


#: The sub-group of one row of rung 6's lobe levels (one per row: its tile size and place are
#: constants of the layout, like the main group's).
LOBE_ROW = ".IW Lobe Row"


def lobe_row(lay, i):
    """`.IW Lobe Row <i>`: row i of "env:lobe" (node_images.lobe_atlas) read at mirror direction R
    for orientation nodes J0, J1 = J0 + 1 (mod J) with weight Fj on J1 and theta nodes Q0, Q0 + 1
    with weight Fq on Q0 + 1: Plain = sum of the 2 x 2 tiles' bilinear reads of set 0 (F = 1) with
    weights (1 - Fj or Fj) (1 - Fq or Fq), Grazing = the same of set 1 (the grazing lobe)."""
    lobe = lay["lobe"]
    row = lobe["rows"][i]
    h, m_count = int(row["height"]), int(lobe["mu_count"])
    g = Graph(f"{LOBE_ROW} {i}", 1, f"Lobe levels of rough {row['rough']:g} (rung 6)")
    refl_dir = g.add_input("Reflection", "vector", "Mirror direction R", hide_value=True)
    j0 = g.add_input("J0", "float", "Orientation node below psi")
    j1 = g.add_input("J1", "float", "Orientation node above psi (mod J)")
    fj = g.add_input("Fj", "float", "Weight of J1")
    q0 = g.add_input("Q0", "float", "theta_o node below theta_o (<= M - 2)")
    fq = g.add_input("Fq", "float", "Weight of Q0 + 1")
    g.add_output("Plain", "color", "Lobe average, F = 1")
    g.add_output("Grazing", "color", "Lobe average weighted by the grazing lobe's Fresnel")
    tile = {
        "width": 2 * h,
        "height": h,
        "atlas_width": lobe["width"],
        "atlas_height": lobe["height"],
    }
    uv = g.group(equirect_taps.build_uv(), Direction=refl_dir)
    base = _atlas_taps(g, uv, tile)
    wj = ((j0, g.math("SUBTRACT", 1.0, fj)), (j1, fj))
    q1 = g.math("ADD", q0, 1.0)
    wq = ((q0, g.math("SUBTRACT", 1.0, fq)), (q1, fq))
    for s, name in enumerate(("Plain", "Grazing")):
        total = None
        for j, w_j in wj:
            off_x = g.math("MULTIPLY", j, float(2 * h))
            for q, w_q in wq:
                off_y = g.math("MULTIPLY_ADD", q, float(h), float(row["y0"] + s * m_count * h))
                col = _atlas(g, "env:lobe", base, tile, off_x, off_y)
                term = g.vmath("SCALE", col, scale=g.math("MULTIPLY", w_j, w_q))
                total = term if total is None else g.vmath("ADD", total, term)
        g.set_output(name, total)
    return g


def _lobe_levels(g, n, refl_dir, mu, rough, lay):
    """Rung 6: (A_1, A_G, gates) from "env:lobe" (node_images.lobe_atlas): psi = atan2(u.e_east,
    u.e_up) of u = n - (n.R) R in R's equirect frame (e_east = normalize(-R_y, R_x, 0), e_up = R x
    e_east), x = psi J / (2 pi) wrapped into [0, J); theta_o = atan2(sqrt(1 - mu^2), mu), t =
    min(theta_o / step, M - 1); each row (.IW Lobe Row) blends its 2 x 2 tiles, the rows blend by
    their hat weights in roughness (clamped at the end rows), and gates[j] = the same blend of
    the rows' gates (lobe_levels.sample, split_model.lobe_reads)."""
    lobe = lay["lobe"]
    rows = lobe["rows"]
    j_count, m_count = float(lobe["orients"]), int(lobe["mu_count"])
    rx, ry, _ = g.separate_xyz(refl_dir)
    east = g.vmath("NORMALIZE", g.combine_xyz(g.math("MULTIPLY", ry, -1.0), rx, 0.0))
    up = g.vmath("CROSS_PRODUCT", refl_dir, east)
    u = g.vmath(
        "SUBTRACT", n, g.vmath("SCALE", refl_dir, scale=g.vmath("DOT_PRODUCT", n, refl_dir))
    )
    psi = g.math("ARCTAN2", g.vmath("DOT_PRODUCT", u, east), g.vmath("DOT_PRODUCT", u, up))
    x = g.math("WRAP", g.math("MULTIPLY", psi, j_count / (2.0 * math.pi)), j_count, 0.0)
    j0 = g.math("FLOOR", x)
    fj = g.math("SUBTRACT", x, j0)
    j1 = g.math("WRAP", g.math("ADD", j0, 1.0), j_count, 0.0)
    sin_o = g.math("SQRT", g.math("MULTIPLY_ADD", mu, g.math("MULTIPLY", mu, -1.0), 1.0))
    theta = g.math("ARCTAN2", sin_o, mu)
    t = g.math("MINIMUM", g.math("DIVIDE", theta, float(lobe["theta_step"])), float(m_count - 1))
    q0 = g.math("MINIMUM", g.math("FLOOR", t), float(m_count - 2))
    fq = g.math("SUBTRACT", t, q0)
    weights = _hat_weights(g, rough, [float(r["rough"]) for r in rows]) if len(rows) > 1 else [1.0]
    a_1 = a_g = None
    count = len(rows[0]["gates"])
    gates = [0.0] * count
    for i, w in enumerate(weights):
        out = g.group(
            lobe_row(lay, i),
            label=f"lobe row {i}",
            Reflection=refl_dir,
            J0=j0,
            J1=j1,
            Fj=fj,
            Q0=q0,
            Fq=fq,
        )
        plain, grazing = out["Plain"], out["Grazing"]
        if not isinstance(w, float):
            plain, grazing = g.vmath("SCALE", plain, scale=w), g.vmath("SCALE", grazing, scale=w)
        a_1 = plain if a_1 is None else g.vmath("ADD", a_1, plain)
        a_g = grazing if a_g is None else g.vmath("ADD", a_g, grazing)
        for j, gate in enumerate(rows[i]["gates"]):
            if isinstance(w, float):
                gates[j] = gates[j] + w * float(gate)
            elif gate:
                gates[j] = g.math("MULTIPLY_ADD", w, float(gate), gates[j])
    return a_1, a_g, gates


#: Texels per light in "env:lights" (node_images.lights_image) of a layout that does not say
#: (layout "light_texels"; bakes before the lights' shape: direction and power only).
LIGHT_TEXELS_BEFORE = 2


def _light_texel_u(j, count, which, per=light.TEXELS):
    """u of texel `which` (0: direction and spread, 1: power and from level, 2: axis and
    aspect) of light j, `per` texels per light."""
    return (per * j + which + 0.5) / (per * count)


def _light_power_texels(g, count, per=light.TEXELS):
    """(power, from level) of every light: its power texel (RGB power, alpha = from level), read
    once per light and used both by the gates and by _lights."""
    return [
        g.image(
            "env:lights",
            g.combine_xyz(_light_texel_u(j, count, 1, per), 0.5),
            label=f"light {j} power",
        )
        for j in range(count)
    ]


def _lights(g, n, v, nv, rough, r_c, g_c, powers, gates, per=light.TEXELS):
    """Sum of gates[j] x light j through .IW Light ("env:lights": `per` texels per light,
    node_images.lights_image; powers[j] = light j's power from _light_power_texels). A layout
    of LIGHT_TEXELS_BEFORE texels has no shape texel: its lights are round (Aspect 1)."""
    count = len(powers)
    sub = light.build()
    alpha = g.math("MULTIPLY", rough, rough)
    a = g.math("MAXIMUM", alpha, light.ALPHA_MIN)
    lam_o = light.smith_lambda(g, nv, g.math("MULTIPLY", a, a))
    ior, nk2 = light.ior_terms(g, g.separate_color(r_c), g.separate_color(g_c))
    nv_c = g.math("MAXIMUM", nv, light.MU_MIN)
    total = None
    for j, (power, gate) in enumerate(zip(powers, gates, strict=True)):
        ldir, spread = g.image(
            "env:lights",
            g.combine_xyz(_light_texel_u(j, count, 0, per), 0.5),
            label=f"light {j} dir",
        )
        shape = {"Axis": (0.0, 0.0, 0.0), "Aspect": 1.0}
        if per > 2:
            axis, aspect = g.image(
                "env:lights",
                g.combine_xyz(_light_texel_u(j, count, 2, per), 0.5),
                label=f"light {j} shape",
            )
            shape = {"Axis": axis, "Aspect": aspect}
        out = g.group(
            sub,
            label=f"light {j}",
            Normal=n,
            View=v,
            Alpha=alpha,
            **{"Lambda O": lam_o, "NV": nv_c, "N": ior, "NK2": nk2},
            Direction=ldir,
            Spread=spread,
            Power=g.vmath("SCALE", power, scale=gate, label=f"light {j} gated power"),
            **shape,
        )["Color"]
        total = out if total is None else g.vmath("ADD", total, out)
    return total


def build(layout=None, variant="improved", terms=TERMS, lookup=None):
    """The group for a bake layout; `terms` keeps a subset of the three lobes, and the nodes
    (and images) of the others are left out: a bake without the diffuse term (an all-metal
    scene, issue 5) needs no Q branch and no layout["diffuse"]; `lookup` is one of LOOKUPS, or
    None for the default rung (resolve_lookup)."""
    lookup = resolve_lookup(lookup, layout)
    if lookup not in LOOKUPS:
        raise ValueError(f"unknown specular lookup {lookup!r}: use one of {LOOKUPS}")
    if variant not in ("improved", "conventional"):
        raise ValueError(f"unknown diffuse variant {variant!r}: use 'improved' or 'conventional'")
    if not terms or any(t not in TERMS for t in terms):
        raise ValueError(f"terms must be a non-empty subset of {TERMS}, got {terms!r}")
    lay = layout or default_layout()
    shapes = lay["lut"]
    g = Graph(NAME, VERSION, "Imageworks material lit by the baked environment (split integral)")
    base = g.add_input(
        "Base Color",
        "color",
        "Diffuse albedo rho (linear), clamped to [0, 1]",
        default=(0.8, 0.8, 0.8, 1.0),
        min=0.0,
        max=1.0,
        subtype="NONE",
    )
    refl = g.add_input(
        "Reflectivity",
        "color",
        "Gulbrandsen reflectivity r: Fresnel reflectance at normal incidence, clamped to [0, 1]",
        default=(0.944, 0.776, 0.373, 1.0),
        min=0.0,
        max=1.0,
    )
    tint = g.add_input(
        "Edge Tint",
        "color",
        "Gulbrandsen edge tint g: 0 = dielectric-like edge, 1 = brightest metal edge; [0, 1]",
        default=(0.998, 0.981, 0.751, 1.0),
        min=0.0,
        max=1.0,
    )
    rough_in = g.add_input(
        "Roughness",
        "float",
        "Perceptual roughness (GGX alpha = roughness^2), clamped to [0, 1]",
        default=0.3,
        min=0.0,
        max=1.0,
        subtype="FACTOR",
    )
    normal_in = g.add_input(
        "Normal",
        "vector",
        "World-space shading normal; unlinked (zero): the geometry's normal",
        default=(0.0, 0.0, 0.0),
        min=-1.0,
        max=1.0,
        subtype="NONE",
        hide_value=True,
    )
    g.add_output("Shader", "shader", "Emission of the computed radiance (no Eevee lighting)")
    g.add_output("Color", "color", "The computed radiance (linear, scene-referred)")

    def clamp01(c):
        return g.vmath("MAXIMUM", g.vmath("MINIMUM", c, (1.0, 1.0, 1.0)), (0.0, 0.0, 0.0))

    rho, r_c, g_c = clamp01(base), clamp01(refl), clamp01(tint)
    rough = g.math("ADD", rough_in, 0.0, clamp=True, label="roughness")

    geo = g.geometry()
    use_in = g.math("GREATER_THAN", g.vmath("LENGTH", normal_in), 0.5)
    n = g.vmath(
        "NORMALIZE",
        g.vmath(
            "ADD",
            geo["Normal"],
            g.vmath("SCALE", g.vmath("SUBTRACT", normal_in, geo["Normal"]), scale=use_in),
        ),
        label="normal",
    )
    v = geo["Incoming"]
    nv = g.vmath("DOT_PRODUCT", n, v)
    mu = g.math("ADD", nv, 0.0, clamp=True, label="mu_o")
    refl_dir = g.vmath("SUBTRACT", g.vmath("SCALE", n, scale=g.math("MULTIPLY", nv, 2.0)), v)
    if lookup == "dominant":
        alpha = g.math("MULTIPLY", rough, rough)
        s_ = g.math("SUBTRACT", 1.0, alpha)
        lean = g.math("MULTIPLY", s_, g.math("ADD", g.math("SQRT", s_), alpha))
        # Gate: measured worse than R below rough ~0.45 (docs/beyond_split_sum.md), so the lean
        # fades in between rough GATE_LO and GATE_HI: lean' = 1 + w (lean - 1).
        w = g.math(
            "ADD",
            g.math("MULTIPLY_ADD", rough, 1.0 / GATE_SPAN, -GATE_LO / GATE_SPAN),
            0.0,
            clamp=True,
        )
        lean = g.math("MULTIPLY_ADD", w, g.math("SUBTRACT", lean, 1.0), 1.0)
        refl_dir = g.vmath(
            "NORMALIZE",
            g.vmath("ADD", n, g.vmath("SCALE", g.vmath("SUBTRACT", refl_dir, n), scale=lean)),
            label="dominant direction",
        )

    # Directional tables at (mu_o, rough): E and the E_F basis share the taps.
    taps = channel.table_taps(g, mu, rough, shapes["ggx_E"])
    e = g.separate_color(channel.bilinear(g, "lut:ggx_E", taps, "E")[0])[0]
    basis, basis_a = channel.bilinear(g, "lut:EF_basis", taps, "U")
    taps_avg = channel.table_taps(g, rough, 0.0, shapes["ggx_E_avg"])
    avg_col = g.mix(
        taps_avg["Fx"],
        g.image("lut:ggx_E_avg", g.combine_xyz(taps_avg["U0"], taps_avg["V0"]))[0],
        g.image("lut:ggx_E_avg", g.combine_xyz(taps_avg["U1"], taps_avg["V0"]))[0],
    )
    e_avg = g.separate_color(avg_col)[0]

    d0_shape = shapes["D0"]
    d0_taps = channel.table_taps(
        g, mu, rough, (d0_shape[0], shapes["D0_n_mu"]), count_x=shapes["D0_n_mu"], width=d0_shape[1]
    )
    d0_in = {f"D0 {k}": v for k, v in d0_taps.items()}
    rs, gs = g.separate_color(r_c), g.separate_color(g_c)
    per = []
    sub = channel.build(shapes)
    for i, label in enumerate("RGB"):
        per.append(
            g.group(
                sub,
                label=f"channel {label}",
                R=rs[i],
                G=gs[i],
                **{"E Avg": e_avg, "Basis": basis, "Basis A": basis_a},
                **d0_in,
            )
        )
    # Energy guards (tests/test_node_group_furnace.py). The interpolated tables and the rank-4
    # E_F basis overshoot near grazing and rough -> 0 (up to 3.6% on E_F, and D0 disagreeing with
    # E_F at r -> 1 by up to 0.19 of the albedo); the physics bounds them: E_F <= E (F <= 1),
    # F_ms <= 1, and the diffuse weight <= 1 - D' so that the directional albedo is <= 1.
    e_f = g.vmath("MINIMUM", g.combine_color(*(p["EF"] for p in per)), g.combine_color(e, e, e))
    f_ms = g.vmath("MINIMUM", g.combine_color(*(p["Fms"] for p in per)), (1.0, 1.0, 1.0))
    d0 = g.combine_color(*(p["D0"] for p in per))
    d_prime = g.vmath("ADD", e_f, g.vmath("SCALE", f_ms, scale=g.math("SUBTRACT", 1.0, e)))
    headroom = g.vmath("MAXIMUM", g.vmath("SUBTRACT", (1.0, 1.0, 1.0), d_prime), (0.0, 0.0, 0.0))

    # Single scatter: prefiltered levels along R, linear in roughness between the two nearest.
    texels = []
    if lookup == "lobe":
        if "lobe" not in lay:
            raise ValueError("lookup 'lobe' needs a bake with lobe levels (EnvConfig.lobe_rough)")
        prefiltered, grazing, gates = _lobe_levels(g, n, refl_dir, mu, rough, lay)
        count = int(lay.get("lights", 0))
        per = int(lay.get("light_texels", LIGHT_TEXELS_BEFORE))
        texels = _light_power_texels(g, count, per) if count else []
    elif lookup in ("fitted", "lights"):
        if lay.get("specular_sampling", "atlas") != "atlas":
            raise ValueError(f"lookup {lookup!r} needs the atlas sampling")
        table = "mix_full" if lookup == "fitted" else "mix_residual"
        if lookup == "lights":
            count = int(lay.get("lights", 0))
            if count < 1:
                raise ValueError(
                    "lookup 'lights' needs a bake with extracted lights (layout 'lights')"
                )
            per = int(lay.get("light_texels", LIGHT_TEXELS_BEFORE))
            texels = _light_power_texels(g, count, per)
        from_levels = [m for _, m in texels]
        prefiltered, grazing, gates = _fitted_pair(
            g, table, mu, rough, n, refl_dir, lay, from_levels
        )
    elif lay.get("specular_sampling", "atlas") == "atlas":
        prefiltered = _specular_atlas(g, rough, refl_dir, lay)
    else:
        prefiltered = None
        for lev, w in enumerate(_hat_weights(g, rough, list(lay["specular_rough"]))):
            col = g.environment(f"env:spec:{lev}", refl_dir, label=f"specular {lev}")
            term = g.vmath("SCALE", col, scale=w)
            prefiltered = term if prefiltered is None else g.vmath("ADD", prefiltered, term)
    if lookup in ("fitted", "lights", "lobe"):
        # Fresnel split F = r + (F - r) (lookup_mix, the grazing lobe): r E M_1 + (E_F - r E) M_G.
        r_e = g.vmath("MINIMUM", g.vmath("SCALE", r_c, scale=e), e_f)
        single = g.vmath(
            "ADD",
            g.vmath("MULTIPLY", prefiltered, r_e),
            g.vmath("MULTIPLY", grazing, g.vmath("SUBTRACT", e_f, r_e)),
            label="single scatter",
        )
    else:
        single = g.vmath("MULTIPLY", prefiltered, e_f)
    if lookup in ("lights", "lobe") and texels:
        powers = [p for p, _ in texels]
        single = g.vmath("ADD", single, _lights(g, n, v, nv, rough, r_c, g_c, powers, gates, per))

    uv = g.group(equirect_taps.build_uv(), Direction=n) if set(terms) - {"single"} else None
    multiple = diffuse = None
    if "multiple" in terms:
        # Multiple scattering: M(n; rough), levels stacked in y.
        m = dict(lay["multiple"])
        m.update(atlas_width=m["width"], atlas_height=m["height"] * m["levels"])
        m_base = _atlas_taps(g, uv, m)
        l0, fm = _level(g, rough, m["rough0"], m["rough_step"], m["levels"])
        m_cols = []
        for dl in (0.0, 1.0):
            lev = g.math("MINIMUM", g.math("ADD", l0, dl), float(m["levels"] - 1))
            off_y = g.math("MULTIPLY", lev, float(m["height"]))
            m_cols.append(_atlas(g, "env:M", m_base, m, 0.0, off_y))
        m_val = g.mix(fm, m_cols[0], m_cols[1])
        multiple = g.vmath(
            "SCALE", g.vmath("MULTIPLY", f_ms, m_val), scale=g.math("SUBTRACT", 1.0, e)
        )

    if "diffuse" in terms:  # the Q branch: only when the bake has a diffuse term
        # Diffuse: Q(n; rough, r). The atlas holds, per colour channel c, all (<= 4) reflectivity
        # slices in one RGBA texel (node_images.q_atlas): one lookup per channel and roughness
        # level, weighted by that channel's hat weights in r (its own reflectivity).
        q = dict(lay["diffuse"])
        q.update(atlas_width=q["width"] * 3, atlas_height=q["height"] * q["n_rough"])
        q_base = _atlas_taps(g, uv, q)
        q0, fq = _level(g, rough, q["rough0"], q["rough_step"], q["n_rough"])
        offsets = []
        for dl in (0.0, 1.0):
            lev = g.math("MINIMUM", g.math("ADD", q0, dl), float(q["n_rough"] - 1))
            offsets.append(g.math("MULTIPLY", lev, float(q["height"])))
        s, o, top = 1.0 / q["r_step"], -q["r0"] / q["r_step"], float(q["n_r"] - 1)
        q_chan = []
        for c in range(3):
            t = g.math("MULTIPLY_ADD", rs[c], s, o)
            t = g.math("MINIMUM", g.math("MAXIMUM", t, 0.0), top)
            tv = g.combine_xyz(t, t, t)
            dist = g.vmath("ABSOLUTE", g.vmath("SUBTRACT", tv, (0.0, 1.0, 2.0)))
            hat = g.vmath("MAXIMUM", g.vmath("SUBTRACT", (1.0, 1.0, 1.0), dist), (0.0,) * 3)
            hat_a = g.math(
                "MAXIMUM",
                g.math("SUBTRACT", 1.0, g.math("ABSOLUTE", g.math("SUBTRACT", t, 3.0))),
                0.0,
            )
            vals = []
            for off in offsets:
                col, alpha = _atlas(g, "env:Q", q_base, q, float(c * q["width"]), off, alpha=True)
                vals.append(g.math("MULTIPLY_ADD", alpha, hat_a, g.vmath("DOT_PRODUCT", col, hat)))
            q_chan.append(g.math("MULTIPLY_ADD", fq, g.math("SUBTRACT", vals[1], vals[0]), vals[0]))
        q_val = g.combine_color(*q_chan)
        if variant == "improved":
            one_minus_g = g.vmath("SUBTRACT", (1.0, 1.0, 1.0), g_c)
            weight = g.vmath("MULTIPLY", one_minus_g, g.vmath("SUBTRACT", (1.0, 1.0, 1.0), d0))
            weight = g.vmath("MINIMUM", weight, headroom)
        else:
            weight = headroom
        diffuse = g.vmath("MULTIPLY", g.vmath("MULTIPLY", rho, weight), q_val)

    parts = [p for t, p in zip(TERMS, (single, multiple, diffuse), strict=True) if t in terms]
    total = parts[0]
    for part in parts[1:]:
        total = g.vmath("ADD", total, part)
    g.set_output("Color", total)
    g.set_output("Shader", g.emission(total))
    return g
