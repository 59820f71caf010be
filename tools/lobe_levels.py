"""Lobe levels (rung 6, addon/core/env/lobe_levels.py) against rung 5, measured in numpy.

    nice .venv/bin/python tools/lobe_levels.py --hdris forest --rough 0.2 --source 128 \
        --residual 64:16:8,128:8:8,128:16:4,128:16:8,128:32:8
    nice .venv/bin/python tools/lobe_levels.py --hdris forest,courtyard --rough 0.5 \
        --whole 64:16:8 --modes schedule,full --group

--residual H:J:M,...  the residual of the HDRI's default light extraction, its single scatter
    (F = 1) on the 32 px probe read from lobe levels of height H, J orientations and M theta_o
    nodes (lobe_levels.bake, summed at --source rows, default probe_reference.residual_height)
    against its exact single scatter (tools/row_capacity.residual_case; --near H:degrees: sums
    at height H within that many degrees of each texel's latitude, lobe_levels.bake's near),
    beside rung 5's fitted lookups of it (the shipped residual table) and the lobe average at
    each pixel's own lobe (lobe_levels.direct: 0 but for E's table, the check of the tool).
--whole H:J:M  the whole material (docs/accuracy.md's four materials) against
    probe_reference.render_exact: rung 5 (the node group evaluated in numpy,
    tools/term_errors.term_images), and rung 6 in numpy: rung 5's multiple and diffuse terms,
    r E A_1 + (E_F - r E) A_G of lobe levels of height H, J, M (exact E and E_F) plus the lights
    shaded by their model, for each --modes choice of which lights go into the levels
    (schedule: the bake's rule, env/bake.lobe_gates: those rung 5's schedule keeps in its
    levels at that roughness and those at least env/bake.LOBE_SPREAD_DEG wide;
    rung5: rung 5's schedule alone, the bake's rule before generator version 4; full: all;
    ungated: none; spread:k: rung 5's schedule, and in the levels every light whose angular
    spread is at least k texels of height H, pi k / H). Prints each light's spread,
    solid angle, power, aspect and gate per mode. --group adds rung 6 as shipped: the bake with
    EnvConfig(lobe_rough=(rough,)) (env/bake.bake_lobe_rows: schedule, sums at the row's
    height, env/bake.lobe_height) and the node group built with lookup "lobe", evaluated in
    numpy (its tables included): what Eevee renders (tests/test_probe_blender.py: within 1.1e-3).
    --group-rows: the bake's rows instead (a roughness between rows reads their linear blend).
Prints bake times and the levels' size as RGB half floats.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.cli._bench_accuracy import materials  # noqa: E402
from addon.core import ggx, light_shading, lookup_mix, model, split_model  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import bake as env_bake  # noqa: E402
from addon.core.env import lobe_levels as ll  # noqa: E402
from tools import term_errors  # noqa: E402
from tools.row_capacity import figures, residual_case  # noqa: E402


def parse_configs(text):
    """ "128:16:8,64:16:8" -> [(height, orients, mu count), ...]."""
    out = []
    for item in filter(None, text.split(",")):
        h, j, m = (int(x) for x in item.split(":"))
        out.append((h, j, m))
    return out


#: --source: the height the lobe levels' sums run at (0: probe_reference.residual_height).
SOURCE = {"height": 0}
#: --near H:degrees: sums at height H within that many degrees of each texel's latitude.
NEAR = {"near": None}
#: --group-rows: the rows rung 6's bake gets (default: the case's roughness alone).
GROUP_ROWS = {"rows": ()}


def baked(case, rough, config, cache):
    """Lobe levels (F = 1) of case.residual, cached per config: (levels, bake seconds)."""
    key = config
    if key not in cache:
        height, orients, count = config
        alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
        source = max(SOURCE["height"] or pr.residual_height(alpha), height)
        t0 = time.time()
        levels = ll.bake(
            case.residual, rough, height, orients, ll.mu_nodes(count), source, None, NEAR["near"]
        )
        cache[key] = (levels, time.time() - t0)
    return cache[key]


def label(config, levels, seconds):
    h, j, m = config
    near = (
        ""
        if levels.near is None
        else f", near {levels.near[0]} within {np.degrees(levels.near[1]):g} deg"
    )
    return (
        f"H {h}, J {j}, M {m}{near} ({levels.nbytes_half / 1e6:.1f} MB half, bake {seconds:.0f} s)"
    )


def residual_section(name, rough, case, configs, cache):
    view = np.broadcast_to(pr.VIEW, case.normals.shape)
    print(
        f"{name} rough {rough:g}, residual: shipped table {figures(case, case.table)}", flush=True
    )
    psi, u = ll.orientation(2.0 * case.mu[:, None] * case.normals - pr.VIEW, case.normals)
    alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
    own = ll.direct(
        case.residual,
        rough,
        2.0 * case.mu[:, None] * case.normals - pr.VIEW,
        u,
        case.mu,
        pr.residual_height(alpha),
    )
    print(f"{name}: each pixel's own lobe {figures(case, own * case.e)}", flush=True)
    for config in configs:
        levels, seconds = baked(case, rough, config, cache)
        est = ll.sample(levels, case.normals, view) * case.e
        print(f"{name}: lobe levels {label(config, levels, seconds)}: {figures(case, est)}")


#: --modes: which lights go into the lobe levels (the others are shaded by their model).
MODES = {
    "schedule": "the bake's rule: rung 5's schedule, and the lights 6 degrees wide in the levels",
    "rung5": "rung 5's schedule alone: the lights it keeps in the levels at this roughness",
    "full": "every light (the whole HDRI in the levels, none shaded)",
    "ungated": "none (the residual in the levels, every light shaded)",
    "spread:k": "rung 5's schedule, plus every light whose spread is at least k texels (pi k / H)",
}


def mode_gates(mode, bake, rough, height=128):
    """Per row of the bake's lights array, 1 = shaded by the light's model, 0 = in the levels:
    the bake's own rule (env/bake.lobe_gates with the lights' spreads) for "schedule"; rung 5's
    schedule alone for "rung5"; "spread:k": rung 5's schedule, and in the levels every light
    whose spread is at least k texels of the levels (pi / height)."""
    count = len(bake.lights)
    arr = light_shading.as_array(bake.lights)
    if mode.startswith("spread:"):
        k = float(mode.split(":")[1])
        gates = mode_gates("rung5", bake, rough)
        return np.where(arr[:, 3] >= k * np.pi / height, 0.0, gates)
    if mode in ("schedule", "rung5"):
        from_level = arr[:, light_shading.FROM_LEVEL]
        if mode == "rung5":
            return env_bake.lobe_gates(rough, bake.specular_rough, from_level)
        return env_bake.lobe_gates(rough, bake.specular_rough, from_level, arr[:, 3])
    return np.zeros(count) if mode == "full" else np.ones(count)


def whole_section(name, rough, case, config, modes, mats, source_height, group=False):
    """Lines of --whole: rung 5 and the lobe rung in each mode (and as shipped: group), per
    material."""
    config_env = env_bake.EnvConfig(lights_max=env_bake.DEFAULT_LIGHTS)
    bake = env_bake.bake_terms(case.env, config_env)
    shipped = shipped_s = None
    if group:
        t0 = time.time()
        rows = GROUP_ROWS["rows"] or (rough,)
        shipped = env_bake.bake_terms(case.env, dataclasses.replace(config_env, lobe_rough=rows))
        shipped_s = time.time() - t0
    excess = env_bake.extract_lights(case.env, config_env).excess
    normals, rows, cols, mu = case.normals, case.rows, case.cols, case.mu
    view = np.broadcast_to(pr.VIEW, normals.shape)
    height, orients, count = config
    reads, seconds = {}, {}
    for mode in modes:
        gates = mode_gates(mode, bake, rough, height)
        source_env = env_bake.lobe_source(case.residual, excess, gates)
        t0 = time.time()
        plain, grazing = ll.bake_sets(
            source_env,
            rough,
            height,
            orients,
            ll.mu_nodes(count),
            max(source_height, height),
            (None, lookup_mix.grazing_excess),
            NEAR["near"],
        )
        seconds[mode] = time.time() - t0
        reads[mode] = (gates, ll.sample(plain, normals, view), ll.sample(grazing, normals, view))
    lights = light_shading.as_array(bake.lights)
    for j, row in enumerate(lights):
        gates = ", ".join(f"{m} {reads[m][0][j]:.2f}" for m in modes)
        print(
            f"{name} light {j}: spread {np.degrees(row[3]):.2f} deg, solid angle {row[7]:.2e} "
            f"sr, power {np.mean(row[4:7]):.3g}, aspect {row[light_shading.ASPECT]:.2f}; "
            f"gates {gates}",
            flush=True,
        )
    for mat, (r, g, rho) in mats.items():
        ref, _ = pr.render_exact(case.env, case.size, rough, r, g, rho)
        term_errors.MATERIALS[mat] = (r, g, rho)
        got = term_errors.term_images(bake, case.size, rough, mat)
        total = sum(got.values())
        rr = np.broadcast_to(np.asarray(r, np.float64), normals.shape)
        gg = np.broadcast_to(np.asarray(g, np.float64), normals.shape)
        rough_p = np.full(len(mu), rough)
        _, parts = model.total_albedo(mu, rough_p, rr, gg, 0 * rr, variant="improved")
        cells = [f"rung 5 {fig(total, ref)}"]
        for mode, (gates, a_1, a_g) in reads.items():
            shaded = light_shading.shade(
                lights,
                normals,
                view,
                rough,
                rr,
                gg,
                gates=np.broadcast_to(gates, (len(mu),) + gates.shape),
            )
            single = split_model.fresnel_split(a_1, a_g, rr, parts["E"][:, None], parts["E_F"])
            image = total - got["single"] + pr._image(single + shaded, rows, cols, case.size)
            cells.append(f"lobe [{mode}] {fig(image, ref)}")
        if shipped is not None:
            six = sum(term_errors.term_images(shipped, case.size, rough, mat, "lobe").values())
            cells.append(f"rung 6 {fig(six, ref)}")
        print(f"{name} {mat} rough {rough:g}: " + "; ".join(cells), flush=True)
    size = height * 2 * height * orients * count * 3 * 2 * 2 / 1e6
    bakes = ", ".join(f"{m} {seconds[m]:.0f} s" for m in modes)
    if shipped is not None:
        bakes += f"; rung 6's whole bake (env/bake.bake_terms) {shipped_s:.0f} s"
    print(
        f"{name} rough {rough:g}: lobe levels H {height}, J {orients}, M {count}, plain and "
        f"grazing {size:.1f} MB as RGB half; bake (both sets) {bakes}",
        flush=True,
    )


def fig(a, b):
    rel, mre = (100 * x for x in pr.metrics(a, b))
    return f"{rel:.2f} / {mre:.2f}%"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rough", default="0.2")
    ap.add_argument("--hdris", default="forest,courtyard")
    ap.add_argument("--residual", default="", help="H:J:M,... (docstring)")
    ap.add_argument("--whole", default="", help="H:J:M (docstring)")
    ap.add_argument("--modes", default="schedule,full", help=f"--whole: of {sorted(MODES)}")
    ap.add_argument("--materials", default="gold,copper,plastic,semiconductor")
    ap.add_argument("--group", action="store_true", help="--whole: rung 6 as shipped too")
    ap.add_argument("--group-rows", default="", help="--group: bake these rows, e.g. 0.3,0.5")
    ap.add_argument("--source", type=int, default=0, help="the sums' height (0: the reference's)")
    ap.add_argument("--near", default="", help="H:degrees: sums at H near each texel's latitude")
    args = ap.parse_args()
    SOURCE["height"] = args.source
    if args.near:
        h, deg = args.near.split(":")
        NEAR["near"] = (int(h), np.radians(float(deg)))
    GROUP_ROWS["rows"] = tuple(float(x) for x in args.group_rows.split(",") if x)
    modes = [m for m in args.modes.split(",") if m]
    if any(m not in MODES and not m.startswith("spread:") for m in modes):
        ap.error(f"--modes: of {sorted(MODES)}")
    mats = {k: v for k, v in materials().items() if k in args.materials.split(",")}
    for name in args.hdris.split(","):
        for rough in (float(x) for x in args.rough.split(",")):
            case = residual_case(rough, name)
            alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
            source = args.source or pr.residual_height(alpha)
            if args.residual:
                residual_section(name, rough, case, parse_configs(args.residual), {})
            if args.whole:
                config = parse_configs(args.whole)[0]
                whole_section(name, rough, case, config, modes, mats, source, args.group)


if __name__ == "__main__":
    main()
