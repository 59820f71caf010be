"""Lobe levels (addon/core/env/lobe_levels.py) in place of rung 5's residual lookups, measured.

    nice .venv/bin/python tools/lobe_levels.py --hdris forest,courtyard --rough 0.2 \
        --residual 64:16:8,128:16:8 --whole 128:16:8

--residual H:J:M,...  the residual's single scatter (F = 1) on the 32 px probe read from lobe
    levels of height H, J orientations and M mu nodes (core.env.lobe_levels.bake of the
    residual of the HDRI's default light extraction, summed at probe_reference.residual_height),
    against the residual's exact single scatter (tools/row_capacity.residual_case), beside the
    shipped residual table (rung 5's fitted lookups) and the lobe average at each pixel's own
    lobe (lobe_levels.direct: the figures' floor, 0 but for E's table).
--whole H:J:M  the whole material (docs/accuracy.md's four materials) against
    probe_reference.render_exact: the node group at its default rung (rung 5) evaluated in
    numpy (tools/term_errors.term_images), and the same with its single scatter replaced by
    lobe levels of the residual times E_F plus every light shaded by its model, ungated (no
    light in any level), and with the Fresnel split as rungs 4-5 split it (r E A_1 + (E_F -
    r E) A_G, A_G read from lobe levels of the grazing lobe, lookup_mix.grazing_excess): what a
    rung reading lobe levels would give, before texture precision.
Prints bake time and the levels' size as RGB half floats.
"""

from __future__ import annotations

import argparse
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
#: --split: the lobe rung's error split into its single scatter's parts.
SPLIT = {"on": False}
#: --full: lobe levels of the whole environment, no light shaded.
FULL = {"on": False}


def baked(case, rough, config, cache, grazing=False, full=False):
    """Lobe levels of case.residual (full: of the whole environment, lights included; cached
    per config), with F = 1 or (grazing) the grazing lobe's Fresnel lookup_mix.grazing_excess:
    (levels, bake seconds)."""
    key = config + (grazing, full)
    if key not in cache:
        height, orients, count = config
        alpha = max(float(ggx.alpha_from_rough(rough)), ggx.ALPHA_EVAL_MIN)
        source = max(SOURCE["height"] or pr.residual_height(alpha), height)
        t0 = time.time()
        levels = ll.bake(
            case.env if full else case.residual,
            rough,
            height,
            orients,
            ll.mu_nodes(count),
            source,
            lookup_mix.grazing_excess if grazing else None,
        )
        cache[key] = (levels, time.time() - t0)
    return cache[key]


def label(config, levels, seconds):
    h, j, m = config
    return f"H {h}, J {j}, M {m} ({levels.nbytes_half / 1e6:.1f} MB half, bake {seconds:.0f} s)"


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


def whole_section(name, rough, case, config, cache, mats):
    full = FULL["on"]
    levels, seconds = baked(case, rough, config, cache, full=full)
    levels_g, seconds_g = baked(case, rough, config, cache, grazing=True, full=full)
    env = case.env
    config_env = env_bake.EnvConfig(lights_max=env_bake.DEFAULT_LIGHTS)
    bake = env_bake.bake_terms(env, config_env)
    normals, rows, cols = case.normals, case.rows, case.cols
    view = np.broadcast_to(pr.VIEW, normals.shape)
    a_1 = ll.sample(levels, normals, view)
    a_g = ll.sample(levels_g, normals, view)
    mu = case.mu
    for mat, (r, g, rho) in mats.items():
        ref, ref_parts = pr.render_exact(env, case.size, rough, r, g, rho)
        term_errors.MATERIALS[mat] = (r, g, rho)
        got = term_errors.term_images(bake, case.size, rough, mat)
        total = sum(got.values())
        rr = np.broadcast_to(np.asarray(r, np.float64), normals.shape)
        gg = np.broadcast_to(np.asarray(g, np.float64), normals.shape)
        _, parts = model.total_albedo(
            mu, np.full(len(mu), rough), rr, gg, 0 * rr, variant="improved"
        )
        lights = light_shading.shade(
            light_shading.as_array(bake.lights), normals, view, rough, rr, gg
        ) * (0.0 if full else 1.0)
        plain = pr._image(a_1 * parts["E_F"] + lights, rows, cols, case.size)
        split = split_model.fresnel_split(a_1, a_g, rr, parts["E"][:, None], parts["E_F"])
        split = pr._image(split + lights, rows, cols, case.size)
        lobe = total - got["single"] + split
        cells = []
        for what, image in (
            ("rung 5", total),
            ("lobe levels, F at the mean", total - got["single"] + plain),
            ("lobe levels + grazing lobe levels", total - got["single"] + split),
        ):
            rel, mre = (100 * x for x in pr.metrics(image, ref))
            cells.append(f"{what} {rel:.2f} / {mre:.2f}%")
        print(f"{name} {mat} rough {rough:g}: " + "; ".join(cells), flush=True)
        if SPLIT["on"]:
            excess = env_bake.extract_lights(env, config_env).excess
            exact_lights = sum(pr.single_scatter(x, normals, rough, r, g) for x in excess)
            exact_res = pr.single_scatter(case.residual, normals, rough, r, g)
            lobe_res = split - pr._image(lights, rows, cols, case.size)
            cells = []
            for what, image, against in (
                ("single", split, ref_parts["single"]),
                ("residual", lobe_res, pr._image(exact_res, rows, cols, case.size)),
                (
                    "lights' model",
                    pr._image(lights, rows, cols, case.size),
                    pr._image(exact_lights, rows, cols, case.size),
                ),
                (
                    "whole, lights exact",
                    lobe
                    - pr._image(lights, rows, cols, case.size)
                    + pr._image(exact_lights, rows, cols, case.size),
                    ref,
                ),
                ("whole, single exact", lobe - split + ref_parts["single"], ref),
            ):
                rel, mre = (100 * x for x in pr.metrics(image, against))
                cells.append(f"{what} {rel:.2f} / {mre:.2f}%")
            print("  split: " + "; ".join(cells), flush=True)
    print(
        f"{name} rough {rough:g}: lobe levels {label(config, levels, seconds)}, grazing lobe "
        f"levels bake {seconds_g:.0f} s",
        flush=True,
    )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rough", default="0.2")
    ap.add_argument("--hdris", default="forest,courtyard")
    ap.add_argument("--residual", default="", help="H:J:M,... (docstring)")
    ap.add_argument("--whole", default="", help="H:J:M (docstring)")
    ap.add_argument("--materials", default="gold,copper,plastic,semiconductor")
    ap.add_argument("--source", type=int, default=0, help="the sums' height (0: the reference's)")
    ap.add_argument("--split", action="store_true", help="--whole: split the single scatter")
    ap.add_argument("--full", action="store_true", help="--whole: levels of the whole HDRI")
    args = ap.parse_args()
    SOURCE["height"] = args.source
    SPLIT["on"] = args.split
    FULL["on"] = args.full
    mats = {k: v for k, v in materials().items() if k in args.materials.split(",")}
    for name in args.hdris.split(","):
        for rough in (float(x) for x in args.rough.split(",")):
            case = residual_case(rough, name)
            cache = {}
            if args.residual:
                residual_section(name, rough, case, parse_configs(args.residual), cache)
            if args.whole:
                whole_section(name, rough, case, parse_configs(args.whole)[0], cache, mats)


if __name__ == "__main__":
    main()
