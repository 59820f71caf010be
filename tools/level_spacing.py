"""Measure the default specular levels: blend error between levels, baked vs exact, bake time.

    nice .venv/bin/python tools/level_spacing.py [--hdris city,forest]

For each HDRI, at the reflection directions of the standard probe (24 px): (1) the exact
prefiltered radiance (probe_reference.prefiltered_at) at roughness x against the linear blend
(in rough) of the exact radiance at the two nearest levels, for the talk's 9 uniform levels and
for the default levels (prefilter.DEFAULT_ROUGH); (2) every default level of the bake, sampled
bilinearly, against its exact prefiltered radiance; (3) the bake's wall time and the time of
the two 512-row levels' bright-texel sums (bright.point_sums). relL2 in %. docs/environment.md
"Level spacing" quotes it. About 2 min per HDRI.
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

from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import bake, bright, hdri, kernels, prefilter  # noqa: E402
from addon.core.env.equirect import sample_bilinear  # noqa: E402
from tools.beyond_split_sum import bundled_hdris  # noqa: E402

XS = (0.03, 0.05, 0.075, 0.125, 0.175, 0.2, 0.225, 0.275, 0.34, 0.44, 0.56)


def _rel(a, b):
    return 100.0 * float(np.linalg.norm(a - b) / np.linalg.norm(b))


def run(name):
    path = next(p for p in bundled_hdris() if os.path.basename(p) == f"{name}.exr")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env, _ = hdri.prepare(path)
        t0 = time.perf_counter()
        b = bake.bake_environment(env)
        t_bake = time.perf_counter() - t0
    normals, _, _, _ = pr.probe_pixels(24)
    _, _, mu = pr.local_frames(normals)
    refl = 2.0 * mu[:, None] * normals - pr.VIEW[None]
    cache = {}

    def exact(r):
        if r not in cache:
            cache[r] = pr.prefiltered_at(env, refl, r)
        return cache[r]

    print(f"\n### {name}: blend of the two nearest levels vs exact (relL2 %)\n")
    print("| rough | 9 uniform levels | default levels |")
    print("|---:|---:|---:|")
    for x in XS:
        cells = []
        for nodes in (prefilter.level_roughness(9), prefilter.DEFAULT_ROUGH):
            i = int(np.searchsorted(nodes, x)) - 1
            a, c = nodes[i], nodes[i + 1]
            w = (x - a) / (c - a)
            cells.append(f"{_rel((1 - w) * exact(a) + w * exact(c), exact(x)):.1f}")
        print(f"| {x:g} | " + " | ".join(cells) + " |")
    levels = ", ".join(
        f"{r:g}: {_rel(sample_bilinear(img, refl)[..., :3], exact(r)):.2f}"
        for img, r in zip(b.specular[1:], b.specular_rough[1:], strict=True)
    )
    print(f"\nbaked level vs exact (relL2 %, rough: error): {levels}")
    residual, lights = bright.split(env, bright.TAU, bright.MAX_COUNT)
    ks = [kernels.ggx(r * r, kernels.ggx_support(r * r)) for r in (0.05, 0.1)]
    t0 = time.perf_counter()
    bright.point_sums(lights, 512, 1024, ks)
    t_pts = time.perf_counter() - t0
    print(f"bake {t_bake:.1f} s; bright-texel sums of the two 512-row levels {t_pts:.2f} s")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdris", default="city,forest")
    for name in ap.parse_args().hdris.split(","):
        run(name.strip())


if __name__ == "__main__":
    main()
