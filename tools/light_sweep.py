"""Which regions become lights, and how a light's lobe is shaded (issue 4, rung 5).

    nice .venv/bin/python tools/light_sweep.py

On the 5 training HDRIs of tools/fit_lookup_mix.py, the probe (24 px), F = 1: the exact single
scatter against the extracted lights (light_shading.shade) plus the exact single scatter of the
residual, so only the lights' own approximation is measured. Prints relL2 % median / max over
the HDRIs (1) per spread limit and roughness with the shipped ellipse model, (2) per spread limit
over rough 0.1-0.3 for the widened models shipped before (model="widened", with its tail cap):
isotropic ("iso", alpha'^2 = alpha^2 + WIDEN sigma^2) and anisotropic ("aniso",
light_shading's module docstring), the disc model ("disc") and the ellipse model with 3 and 4
nodes. Then (3) a uniform 1-degree
disc (probe_reference.disc_light_case: the exact single scatter of the disc over its highlight)
per mu_o and roughness, relL2 % of each (`--disc-only`: this table alone, seconds).
docs/beyond_split_sum.md and EnvConfig.lights_max_spread_deg quote it. About 5 min.

    nice .venv/bin/python tools/light_sweep.py --tail

The widened model's tail cap (light_shading.TAIL_REACH) against the disc and ellipse models:
on all 8 bundled HDRIs, the lights of rung 5's bake that have left the levels at each
roughness (the schedule, bake.light_from_levels) shaded with each reach (and without the cap)
and with the disc and ellipse models, plus the exact single scatter of everything else, so
again only the lights' own approximation is measured: relL2 / MRE % median / max over the
HDRIs; then the disc over its highlight (+-2.5 lobe widths, relL2) and over +-10 widths (its
tail, MRE over the pixels it lights). About 4 min. `--wide-ratio R` schedules the lights with
EnvConfig.lights_wide_ratio = R instead.

    nice .venv/bin/python tools/light_sweep.py --disc-sweep

The ellipse model's constants (light_shading.DISC_RADIUS, ELLIPSE_NODES): the same two tables as
--tail, one column per pair. About 6 min.
"""

from __future__ import annotations

import os
import sys
import warnings

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import light_shading  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import bake, hdri, lights, prefilter  # noqa: E402
from tools.beyond_split_sum import bundled_hdris  # noqa: E402
from tools.fit_lookup_mix import LIGHTS_K, LIGHTS_OVERRIDES, TRAIN, figures, lights_config  # noqa: E402

CAPS_DEG = (0.5, 1.0, 2.0, 4.0, None)
ROUGH = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
#: (label, shade keywords): the light models of tables (2) and (3): the widened model shipped
#: before (with its tail cap) per widening, the disc model shipped after it, and the ellipse
#: model (shipped) with 3 and 4 nodes.
WIDENS = (
    ("iso 0", {"model": "widened", "widen": 0.0, "widen_across": False}),
    ("iso 0.5", {"model": "widened", "widen": 0.5, "widen_across": False}),
    ("iso 1", {"model": "widened", "widen": 1.0, "widen_across": False}),
    ("iso 2", {"model": "widened", "widen": 2.0, "widen_across": False}),
    ("aniso 0.25", {"model": "widened", "widen": 0.25}),
    ("aniso 0.375", {"model": "widened", "widen": 0.375}),
    ("aniso 0.5", {"model": "widened", "widen": 0.5}),
    ("disc", {"model": "disc"}),
    ("ellipse 3", {"ellipse_nodes": 3}),
    ("ellipse", {}),
)
SHIPPED = "ellipse"
F1 = (1.0, 1.0, 1.0)


def disc_table():
    """Table (3): relL2 % of each widening against the exact single scatter of a disc."""
    print("\nA uniform 1-degree disc over its highlight, relL2 %:")
    print("| mu_o | rough | " + " | ".join(w[0] for w in WIDENS) + " |")
    print("|---:|---:|" + "---:|" * len(WIDENS))
    for mu_o in (0.25, 0.35, 0.5, 0.7, 0.95):
        for rough in (0.05, 0.1, 0.15, 0.2, 0.3):
            n, v, ref, row = pr.disc_light_case(mu_o, rough)
            cells = []
            for _, kw in WIDENS:
                got = light_shading.shade(row, n, v, rough, F1, F1, **kw)[:, 0]
                cells.append(f"{100 * np.linalg.norm(got - ref) / np.linalg.norm(ref):.1f}")
            print(f"| {mu_o:g} | {rough:g} | " + " | ".join(cells) + " |", flush=True)


#: (label, shade keywords) of the --tail sweep: the widened model per tail reach (None = the
#: widening alone), then the disc and ellipse models.
REACHES = tuple(
    (label, {"model": "widened", "tail_reach": reach})
    for label, reach in (
        ("no cap", None),
        ("0", 0.0),
        ("0.25", 0.25),
        ("0.35", 0.35),
        ("0.5", 0.5),
        ("1", 1.0),
        ("2", 2.0),
    )
) + (("disc", {"model": "disc"}), ("ellipse", {}))
#: (label, shade keywords) of the --disc-sweep: the disc radius (x spread) of the ellipse model
#: and its quadrature's nodes.
DISC_CONSTANTS = tuple(
    (f"radius {r:.3g}, {k} nodes", {"disc_radius": r, "ellipse_nodes": k})
    for r in (1.0, 1.2, float(np.sqrt(2.0)), 1.6)
    for k in (3, 4)
)
TAIL_ROUGH = (0.1, 0.15, 0.2, 0.3, 0.5)


def scheduled_cases(env, rough_list, size=24):
    """Per roughness: (lights array with only the lights out of the levels there, the exact
    single scatter of the rest, the exact single scatter of env) at the probe's interior."""
    cfg = lights_config()
    normals, _, _, inter = pr.probe_pixels(size)
    ext = bake.extract_lights(env, cfg)
    level_rough = list(prefilter.level_roughness(cfg.specular_levels))
    sizes = [bake.schedule_size(li, cfg) for li in ext.lights]
    spreads = [bake.scheduled_light(li).spread for li in ext.lights]
    from_level = bake.light_from_levels(spreads, level_rough, cfg, sizes=sizes)
    rows = max(cfg.lights_max, len(ext.lights))
    arr = light_shading.lights_array(ext.lights, rows, from_level)
    for rough in rough_list:
        out = [
            j
            for j, m in enumerate(from_level)
            if m < len(level_rough) and level_rough[m] <= rough + 1e-9
        ]
        keep = [j for j in range(len(ext.lights)) if j not in out]
        sub = arr.copy()
        sub[keep, 4:7] = 0.0
        rest = pr.single_scatter(ext.residual_keeping(keep), normals, rough, F1, F1)[inter]
        ref = pr.single_scatter(env, normals, rough, F1, F1)[inter]
        yield rough, sub, rest, ref


def tail_sweep(models=REACHES, title="tail reach"):
    """The --tail tables (module docstring): one column per (label, shade keywords)."""
    normals, _, _, inter = pr.probe_pixels(24)
    view = np.broadcast_to(pr.VIEW, normals.shape)
    got = {}
    for path in bundled_hdris():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env, _ = hdri.prepare(path)
        for rough, sub, rest, ref in scheduled_cases(env, TAIL_ROUGH):
            for label, kw in models:
                lit = light_shading.shade(sub, normals, view, rough, F1, F1, **kw)
                fig = figures(lit[inter] + rest, ref, np.ones(len(ref), bool))
                got.setdefault((rough, label), []).append(fig)
        print(f"{os.path.basename(path)} done", file=sys.stderr, flush=True)
    print("Lights out of the levels (rung 5's schedule) + the exact rest, 8 bundled HDRIs,")
    print(f"relL2 / MRE % median (max) per {title}:")
    print("| rough | " + " | ".join(r[0] for r in models) + " |")
    print("|---:|" + "---:|" * len(models))
    for rough in TAIL_ROUGH:
        cells = []
        for label, _ in models:
            a = np.array(got[(rough, label)])
            med, mx = np.median(a, 0), a.max(0)
            cells.append(f"{med[0]:.2f} / {med[1]:.2f} ({mx[0]:.1f} / {mx[1]:.1f})")
        print(f"| {rough:g} | " + " | ".join(cells) + " |")
    print("\nA uniform 1-degree disc: relL2 % over its highlight (+-2.5 lobe widths) / MRE % over")
    print(f"+-10 widths (the pixels it lights), per {title}:")
    print("| mu_o | rough | " + " | ".join(r[0] for r in models) + " |")
    print("|---:|---:|" + "---:|" * len(models))
    for mu_o in (0.35, 0.7, 0.95):
        for rough in (0.1, 0.15, 0.2, 0.3):
            n, v, ref, row = pr.disc_light_case(mu_o, rough)
            nf, vf, ref_far, row_far = pr.disc_light_case(mu_o, rough, span=10.0)
            lit = ref_far > 1e-6 * ref_far.max()
            cells = []
            for _, kw in models:
                near = light_shading.shade(row, n, v, rough, F1, F1, **kw)[:, 0]
                rel = np.linalg.norm(near - ref) / np.linalg.norm(ref)
                far = light_shading.shade(row_far, nf, vf, rough, F1, F1, **kw)[:, 0]
                err = np.abs(far - ref_far)[lit] / (ref_far[lit] + 1e-3 * ref_far.mean())
                cells.append(f"{100 * rel:.1f} / {100 * np.mean(err):.1f}")
            print(f"| {mu_o:g} | {rough:g} | " + " | ".join(cells) + " |", flush=True)


def main():
    if "--disc-only" in sys.argv[1:]:
        disc_table()
        return
    if "--tail" in sys.argv[1:]:
        if "--wide-ratio" in sys.argv:
            ratio = float(sys.argv[sys.argv.index("--wide-ratio") + 1])
            LIGHTS_OVERRIDES["lights_wide_ratio"] = ratio
        tail_sweep()
        return
    if "--disc-sweep" in sys.argv[1:]:
        tail_sweep(DISC_CONSTANTS, "disc radius (x spread) and quadrature nodes")
        return
    normals, _, _, inter = pr.probe_pixels(24)
    view = np.broadcast_to(pr.VIEW, normals.shape)
    per_rough, per_widen = {}, {}
    for name in TRAIN:
        path = next(p for p in bundled_hdris() if os.path.basename(p) == f"{name}.exr")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env, _ = hdri.prepare(path)
        for cap in CAPS_DEG:
            spread = None if cap is None else np.radians(cap)
            ext = lights.extract_lights(env, LIGHTS_K, bake.DEFAULT_LIGHTS, max_spread=spread)
            arr = light_shading.lights_array(ext.lights, bake.DEFAULT_LIGHTS)
            for rough in ROUGH:
                ref = pr.single_scatter(env, normals, rough, F1, F1)[inter]
                res = pr.single_scatter(ext.residual, normals, rough, F1, F1)[inter]
                for label, kw in WIDENS:
                    if rough > 0.3 and label != SHIPPED:
                        continue
                    lit = light_shading.shade(arr, normals, view, rough, F1, F1, **kw)
                    err = 100 * np.linalg.norm(lit[inter] + res - ref) / np.linalg.norm(ref)
                    if label == SHIPPED:
                        per_rough.setdefault((cap, rough), []).append(err)
                    if rough <= 0.3:
                        per_widen.setdefault((cap, label), []).append(err)
        print(f"{name} done", file=sys.stderr, flush=True)

    def cell(v):
        return f"{np.median(v):.2f} / {np.max(v):.1f}"

    label = {c: "no limit" if c is None else f"{c:g} deg" for c in CAPS_DEG}
    print("Per spread limit and roughness (the ellipse model), relL2 median / max:")
    print("| lights from | " + " | ".join(f"rough {r:g}" for r in ROUGH) + " |")
    print("|---|" + "---:|" * len(ROUGH))
    for cap in CAPS_DEG:
        print(f"| {label[cap]} | " + " | ".join(cell(per_rough[(cap, r)]) for r in ROUGH) + " |")
    print("\nPer spread limit and light model, rough 0.1-0.3, relL2 median / max:")
    print("| lights from | " + " | ".join(w[0] for w in WIDENS) + " |")
    print("|---|" + "---:|" * len(WIDENS))
    for cap in CAPS_DEG:
        cells = " | ".join(cell(per_widen[(cap, w[0])]) for w in WIDENS)
        print(f"| {label[cap]} | {cells} |")
    disc_table()


if __name__ == "__main__":
    main()
