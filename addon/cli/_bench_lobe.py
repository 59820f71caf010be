"""bench lobe: rung 6's bake (lobe levels, addon/core/env/lobe_levels.py), seconds and size per
roughness row, and the FFT bake's agreement with the direct sum it stands for.

For forest.exr (``--hdri`` another bundled one), prepared as the bake prepares it:

* per row (rough 0.2: H 128 with near sums; rough 0.5: H 64; ``--quick``: 0.5 only), the
  seconds a bake spends on the row (bake_terms with the row minus without, CPU seconds:
  numpy's FFTs are single-threaded, so CPU time is less disturbed by other processes), and its
  size as RGB half floats, both sets;
* at rough 0.2, lobe_levels.bake_sets alone on the working image, with and without near sums
  (env/bake.lobe_near): what the near sums cost;
* the baked row against lobe_levels.direct (the same sum taken texel by texel, no FFT) at 24
  random texels, orientations and view angles of the plain set: max relative difference (the
  tests hold it to 2e-5).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..core import lookup_mix
from ..core.env import bake, equirect, hdri, lobe_levels
from ._bench_env import bundled


def cpu_seconds(fn, *a, **k):
    """(result, CPU seconds of the call)."""
    c0 = time.process_time()
    out = fn(*a, **k)
    return out, time.process_time() - c0


def fft_against_direct(row_levels, src, near, count=24, seed=0):
    """max over `count` random (texel, orientation, mu node) of |baked - direct| / direct."""
    lv = row_levels
    rng = np.random.default_rng(seed)
    m = rng.integers(0, lv.values.shape[0], count)
    j = rng.integers(0, lv.orients, count)
    i = rng.integers(0, lv.height, count)
    k = rng.integers(0, 2 * lv.height, count)
    lat = equirect.row_latitudes(lv.height)[i]
    az = equirect.column_azimuths(2 * lv.height)[k]
    refl = np.stack([np.cos(lat) * np.cos(az), np.cos(lat) * np.sin(az), np.sin(lat)], -1)
    psi = 2.0 * np.pi * j / lv.orients
    east, up = lobe_levels.east_up(refl)
    u = np.cos(psi)[:, None] * up + np.sin(psi)[:, None] * east
    ref = lobe_levels.direct(src, lv.rough, refl, u, lv.mu[m], lv.source_height, near=near)
    got = lv.values[m, j, i, k].astype(np.float64)
    return float(np.max(np.abs(got - ref) / np.maximum(np.abs(ref), 1e-12)))


def run(args, progress):
    name = args.hdri or "forest.exr"
    cfg = bake.EnvConfig(lights_max=bake.DEFAULT_LIGHTS)
    work, _ = hdri.prepare(bundled(name), cfg.max_width)
    rows = (0.5,) if args.quick else (0.2, 0.5)
    progress(f"bench lobe on {name} ({work.shape[1]} x {work.shape[0]}): the bake without rows")
    _, base = cpu_seconds(bake.bake_terms, work, cfg)
    print(f"\nrung 6 rows on {name}, both sets (plain and grazing), CPU seconds")
    heads = ("rough", "height", "near", "row s", "MB half", "fft/direct")
    print(" ".join(f"{h:>{w}s}" for h, w in zip(heads, (5, 6, 10, 7, 8, 10), strict=True)))
    for rough in rows:
        progress(f"the bake with a row at rough {rough}")
        with_row = dataclasses.replace(cfg, lobe_rough=(rough,))
        result, secs = cpu_seconds(bake.bake_terms, work, with_row)
        row = result.lobe[0]
        near = row.plain.near
        progress(f"rough {rough}: FFT bake against the direct sum")
        ext = bake.extract_lights(work, with_row)
        src = bake.lobe_source(ext.residual, ext.excess, row.gates)
        diff = fft_against_direct(row.plain, src, near)
        mb = (row.plain.nbytes_half + row.grazing.nbytes_half) / 1e6
        near_s = "-" if near is None else f"{near[0]}:{np.degrees(near[1]):.0f}deg"
        print(
            f"{rough:5.2f} {row.plain.height:6d} {near_s:>10s} {secs - base:7.1f} {mb:8.1f} "
            f"{diff:10.1e}"
        )
    if not args.quick:
        progress("near sums' cost: bake_sets at rough 0.2 with and without them")
        height = bake.lobe_height(0.2)
        mu = lobe_levels.mu_nodes(cfg.lobe_mu)
        fresnels = (None, lookup_mix.grazing_excess)
        times = {}
        for label, near in (("sums at 128", None), ("near", bake.lobe_near(height, work.shape[0]))):
            args_ = (work, 0.2, height, cfg.lobe_orients, mu, height, fresnels, near)
            _, times[label] = cpu_seconds(lobe_levels.bake_sets, *args_)
        print(
            f"\nbake_sets at rough 0.2, H {height}, CPU s: sums at 128 {times['sums at 128']:.1f}, "
            f"with near sums {times['near']:.1f} (x {times['near'] / times['sums at 128']:.2f})"
        )
    print(f"(the bake without rows: {base:.1f} CPU s)")
