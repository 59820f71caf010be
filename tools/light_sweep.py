"""Which regions become lights, and how much a light's lobe is widened (issue 4, rung 5).

    nice .venv/bin/python tools/light_sweep.py

On the 5 training HDRIs of tools/fit_lookup_mix.py, the probe (24 px), F = 1: the exact single
scatter against the extracted lights (light_shading.shade) plus the exact single scatter of the
residual, so only the lights' own approximation is measured. Prints relL2 % median / max over
the HDRIs (1) per spread limit and roughness at the shipped widening (anisotropic, WIDEN),
(2) per spread limit and widening over rough 0.1-0.3: isotropic ("iso", alpha'^2 = alpha^2 +
WIDEN sigma^2, shipped before with 0.5) and anisotropic ("aniso", light_shading's module
docstring). Then (3) a uniform 1-degree disc (probe_reference.disc_light_case: the exact single
scatter of the disc over its highlight) per mu_o and roughness, relL2 % of each widening
(`--disc-only`: this table alone, seconds). docs/beyond_split_sum.md and
EnvConfig.lights_max_spread_deg quote it. About 5 min.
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
from addon.core.env import bake, hdri, lights  # noqa: E402
from tools.beyond_split_sum import bundled_hdris  # noqa: E402
from tools.fit_lookup_mix import LIGHTS_K, TRAIN  # noqa: E402

CAPS_DEG = (0.5, 1.0, 2.0, 4.0, None)
ROUGH = (0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
#: (label, widen, across): the widenings of table (2).
WIDENS = (
    ("iso 0", 0.0, False),
    ("iso 0.5", 0.5, False),
    ("iso 1", 1.0, False),
    ("iso 2", 2.0, False),
    ("aniso 0.25", 0.25, True),
    ("aniso 0.375", 0.375, True),
    ("aniso 0.5", 0.5, True),
)
SHIPPED = ("aniso", light_shading.WIDEN, True)
F1 = (1.0, 1.0, 1.0)


def disc_table():
    """Table (3): relL2 % of each widening against the exact single scatter of a disc."""
    print("\nA uniform 1-degree disc over its highlight, relL2 %:")
    print("| mu_o | rough | " + " | ".join(w[0] for w in WIDENS) + " |")
    print("|---:|---:|" + "---:|" * len(WIDENS))
    for mu_o in (0.35, 0.7, 0.95):
        for rough in (0.1, 0.15, 0.2, 0.3):
            n, v, ref, row = pr.disc_light_case(mu_o, rough)
            cells = []
            for _, widen, across in WIDENS:
                got = light_shading.shade(
                    row, n, v, rough, F1, F1, widen=widen, widen_across=across
                )[:, 0]
                cells.append(f"{100 * np.linalg.norm(got - ref) / np.linalg.norm(ref):.1f}")
            print(f"| {mu_o:g} | {rough:g} | " + " | ".join(cells) + " |", flush=True)


def main():
    if "--disc-only" in sys.argv[1:]:
        disc_table()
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
                for label, widen, across in WIDENS + (SHIPPED,):
                    lit = light_shading.shade(
                        arr, normals, view, rough, F1, F1, widen=widen, widen_across=across
                    )
                    err = 100 * np.linalg.norm(lit[inter] + res - ref) / np.linalg.norm(ref)
                    if label == SHIPPED[0]:
                        per_rough.setdefault((cap, rough), []).append(err)
                    elif rough <= 0.3:
                        per_widen.setdefault((cap, label), []).append(err)
        print(f"{name} done", file=sys.stderr, flush=True)

    def cell(v):
        return f"{np.median(v):.2f} / {np.max(v):.1f}"

    label = {c: "no limit" if c is None else f"{c:g} deg" for c in CAPS_DEG}
    print(
        f"Per spread limit and roughness (anisotropic, WIDEN {light_shading.WIDEN:g}), "
        "relL2 median / max:"
    )
    print("| lights from | " + " | ".join(f"rough {r:g}" for r in ROUGH) + " |")
    print("|---|" + "---:|" * len(ROUGH))
    for cap in CAPS_DEG:
        print(f"| {label[cap]} | " + " | ".join(cell(per_rough[(cap, r)]) for r in ROUGH) + " |")
    print("\nPer spread limit and widening, rough 0.1-0.3, relL2 median / max:")
    print("| lights from | " + " | ".join(w[0] for w in WIDENS) + " |")
    print("|---|" + "---:|" * len(WIDENS))
    for cap in CAPS_DEG:
        cells = " | ".join(cell(per_widen[(cap, w[0])]) for w in WIDENS)
        print(f"| {label[cap]} | {cells} |")
    disc_table()


if __name__ == "__main__":
    main()
