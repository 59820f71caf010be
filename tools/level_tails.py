"""The sharp levels' cut tails: per-texel error of each level against the uncut kernel; bake time.

    .venv/bin/python tools/level_tails.py --hdri studio,forest

For each HDRI, bakes (env/bake.bake_terms, no lights) with the kernel's tail cut and
renormalised over its core (EnvConfig.specular_far_height = 0, as before prefilter's far
tails), with the far tails on grids of --far rows (prefilter.FAR_HEIGHT is the default), and
with the uncut kernel (specular_tail = 0: the reference, each level an exact texel sum of the
whole kernel). Prints the wall seconds of each bake and, per level of rough <= 0.4, the mean and
largest per-texel relative error of luminance against the reference, |a - b| / (b + 1e-3 x the
mean of b) (the MRE's floor of docs/accuracy.md), in percent.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
import warnings

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core.env import bake as env_bake  # noqa: E402
from addon.core.env import hdri, lights  # noqa: E402
from tools.beyond_split_sum import bundled_hdris  # noqa: E402


def texel_errors(level, reference):
    """(mean, max) per-texel relative error of luminance, floor 1e-3 x the reference's mean."""
    y = reference.astype(np.float64) @ lights.LUMA
    err = np.abs((level.astype(np.float64) - reference) @ lights.LUMA) / (y + 1e-3 * y.mean())
    return float(err.mean()), float(err.max())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdri", default="studio,forest")
    ap.add_argument("--far", default="32,64,128", help="far-tail grid heights to measure")
    args = ap.parse_args()
    configs = [("cut", {"specular_far_height": 0})]
    configs += [(f"far {h}", {"specular_far_height": int(h)}) for h in args.far.split(",")]
    configs += [("uncut", {"specular_tail": 0.0})]
    for name in args.hdri.split(","):
        path = next(p for p in bundled_hdris() if os.path.basename(p) == f"{name}.exr")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            env = hdri.prepare(path)[0]
        bakes = {}
        for label, kw in configs:
            t0 = time.perf_counter()
            bakes[label] = env_bake.bake_terms(env, env_bake.EnvConfig(**kw))
            print(f"{name} bake, {label}: {time.perf_counter() - t0:.1f} s", flush=True)
        ref = bakes["uncut"]
        for label, _ in configs[:-1]:
            cells = []
            for i, rough in enumerate(ref.specular_rough):
                if 0.0 < rough <= 0.4:
                    mean, top = texel_errors(bakes[label].specular[i], ref.specular[i])
                    cells.append(f"{rough:g}: {100 * mean:.2f} / {100 * top:.1f}")
            print(f"  {name}, {label}, mean / max % per level: " + "; ".join(cells), flush=True)


if __name__ == "__main__":
    main()
