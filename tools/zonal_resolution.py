"""How the reference's zonal sums (multiple scattering, diffuse) converge with their height.

    nice .venv/bin/python tools/zonal_resolution.py [--hdris sunrise,night,courtyard,studio,forest]

For each bundled HDRI, plastic at rough 0.5 and gold at rough 1.0 (docs/accuracy.md's
materials), probe 32 px: relL2 / MRE (%) of probe_reference.render_exact with the plain
area-downsampled sums at height 64 (plain_sources: what the pages used before
probe_reference.zonal_sources), and with the hot texels' excess at full resolution at heights
64 and 128, each against the plain sums at height 256. docs/beyond_split_sum.md "The
reference's zonal sums near a horizon sun". About 40 s per case.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import equirect, hdri  # noqa: E402
from tools.beyond_split_sum import bundled_hdris  # noqa: E402
from tools.term_errors import MATERIALS  # noqa: E402

CASES = (("plastic", 0.5), ("gold", 1.0))


def plain_sources(env, zonal_height):
    """zonal_sources without the split: the whole environment area-downsampled (before)."""
    small = pr._downsample(np.asarray(env[..., :3], np.float64), zonal_height)
    h, w = small.shape[:2]
    dirs = equirect.directions(h, w).reshape(-1, 3)
    return dirs, equirect.solid_angles(h, w).reshape(-1), small.reshape(-1, 3)


def exact(env, rough, material, height, plain):
    """render_exact with the zonal sums plain or split (the single scatter is the same)."""
    r, g, rho = MATERIALS[material]
    shipped = pr.zonal_sources
    try:
        if plain:
            pr.zonal_sources = plain_sources
        return pr.render_exact(env, 32, rough, r, g, rho, zonal_height=height)[0]
    finally:
        pr.zonal_sources = shipped


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdris", default="sunrise,night,courtyard,studio,forest")
    args = ap.parse_args()
    print("| HDRI | case | plain, height 64 | hot texels at full resolution, 64 | the same, 128 |")
    print("|---|---|---:|---:|---:|")
    for name in args.hdris.split(","):
        path = next(p for p in bundled_hdris() if os.path.basename(p) == f"{name}.exr")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = hdri.prepare(path)[0]
        for material, rough in CASES:
            ref = exact(env, rough, material, 256, plain=True)
            cells = [
                exact(env, rough, material, 64, plain=True),
                exact(env, rough, material, 64, plain=False),
                exact(env, rough, material, 128, plain=False),
            ]
            figs = [" / ".join(f"{100 * x:.2f}" for x in pr.metrics(c, ref)) for c in cells]
            row = f"| {name} | {material}, rough {rough:g} | " + " | ".join(figs) + " |"
            print(row, flush=True)


if __name__ == "__main__":
    main()
