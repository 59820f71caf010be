"""Measure the split sum's floor and the lookup rungs beyond it (single scattering only).

    nice .venv/bin/python tools/beyond_split_sum.py --rough 0.3 0.7 --size 24

For each roughness: the probe under each of Blender's 8 bundled HDRIs (copper-like material of
../shared/docs/BEYOND_SPLIT_SUM.md), exact single scattering (probe_reference) against
E_F(mu_o) x exact prefiltered lookups: (1) along R, (2) along the dominant direction,
(3-4) K = 1, 2, 3 fitted lookups (addon/core/lobe_fit.py), each fitted on the other seven
HDRIs. Prints a Markdown table (relL2 / MRE per HDRI and the median); about 4 min per
roughness on an idle 2-core machine.
"""

from __future__ import annotations

import argparse
import glob
import os
import sys
import warnings

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import lobe_fit  # noqa: E402
from addon.core.env import hdri  # noqa: E402

COPPER = {"r": (0.955, 0.638, 0.538), "g": (0.999, 0.740, 0.738)}
RUNGS = ("plain", "dominant", "fit1", "fit2", "fit3")


def bundled_hdris():
    pattern = os.path.join(
        ROOT, ".venv/lib/python3*/site-packages/bpy/*/datafiles/studiolights/world/*.exr"
    )
    return sorted(glob.glob(pattern))


def prepared_hdri(name, turn_deg=0.0):
    """A bundled HDRI by name (or an .exr file by path, e.g. build/sun_case.exr), as
    env/hdri.prepare gives it (its warnings on the bundled files' negative texels silenced),
    turned about +Z by turn_deg rounded to whole texel columns: the same environment seen by
    other pixels of the probe."""
    if not (name.endswith(".exr") and os.path.exists(name)):
        name = next(p for p in bundled_hdris() if os.path.basename(p) == f"{name}.exr")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = hdri.prepare(name)[0]
    if turn_deg:
        env = np.roll(env, round(turn_deg / 360 * env.shape[1]), axis=1)
    return env


def run(rough, size):
    paths = bundled_hdris()
    names = [os.path.basename(p)[:-4] for p in paths]
    cases = []
    for p in paths:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env, _ = hdri.prepare(p)
        cases.append(lobe_fit.ProbeCase(env, size, rough, COPPER["r"], COPPER["g"]))
        print(f"  {os.path.basename(p)} ready", file=sys.stderr, flush=True)
    return lobe_fit.leave_one_out(cases, names)


def table(rough, rows):
    head = "| HDRI | " + " | ".join(RUNGS) + " |"
    lines = [f"### rough {rough}", "", head, "|" + "---|" * (len(RUNGS) + 1)]
    for row in rows:
        cells = [f"{100 * row[k][0]:.1f} / {100 * row[k][1]:.1f}" for k in RUNGS]
        lines.append(f"| {row['hdri']} | " + " | ".join(cells) + " |")
    med = [
        f"**{100 * np.median([r[k][0] for r in rows]):.1f} / "
        f"{100 * np.median([r[k][1] for r in rows]):.1f}**"
        for k in RUNGS
    ]
    lines.append("| median | " + " | ".join(med) + " |")
    lines += [
        "",
        "Lookups (t on the n..R arc, width / rough) per mu_o bin, fitted without the first HDRI:",
        "",
    ]
    lines += ["| mu_o bin | K = 1 | K = 2 | K = 3 |", "|---|---|---|---|"]
    edges = lobe_fit.MU_EDGES
    for b in range(edges.size - 1):
        cells = [", ".join(f"({t:g}, {s:g})" for t, s in rows[0][f"keys{k}"][b]) for k in (1, 2, 3)]
        lines.append(
            f"| [{edges[b]:.2f}, {min(edges[b + 1], 1.0):.2f}] | " + " | ".join(cells) + " |"
        )
    lines.append("")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rough", type=float, nargs="+", default=[0.3, 0.7])
    ap.add_argument("--size", type=int, default=24)
    args = ap.parse_args()
    print("relL2 / MRE in %, single scatter, held-out HDRI; columns: " + ", ".join(RUNGS) + "\n")
    for rough in args.rough:
        print(table(rough, run(rough, args.size)), flush=True)


if __name__ == "__main__":
    main()
