"""Issue 4's hard case: a small intense sun (a 2-degree disc about 1e5 times brighter than a
dim sky), every rung of the node group in Eevee against the exact model.

    nice .venv/bin/python tools/sun_case.py            # prints a Markdown table
    nice .venv/bin/python tools/sun_case.py --rungs lights,lobe --rough 0.2,0.5,1.0

The environment (1024x512, written to build/sun_case.exr): a dim sky (zenith 0.03, horizon
0.06, ground 0.01; radiance units) and a disc of angular radius 1 degree at elevation 35
degrees, azimuth 30 degrees, of radiance 1e5 x the sky's mean. Materials gold and plastic
(docs/accuracy.md), rough 0.05, 0.1, 0.2, 0.5, 1.0; probe 32 px; figures relL2 / MRE (%).
Goal (issue 4): at most 5% for rough >= 0.2 and 10% below. --rungs picks the rungs by lookup
(_bench_accuracy.RUNGS, and "lobe": rung 6, rows at each --rough, which must be >= 0.15; it
also prints each extracted light's spread and rung 6's gate for it at each roughness).
"""

from __future__ import annotations

import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

ROUGH = (0.05, 0.1, 0.2, 0.5, 1.0)
SUN_RADIUS_DEG = 1.0
SUN_FACTOR = 1e5


def sun_env(h=512, elevation_deg=35.0, azimuth_deg=30.0):
    """The sky and the sun disc (radius SUN_RADIUS_DEG, SUN_FACTOR x the sky's mean) at the
    given place, (h, 2h, 3) float32 equirect."""
    from addon.core.env import equirect

    d = equirect.directions(h, 2 * h)
    z = d[..., 2]
    sky = np.where(z >= 0, 0.06 - 0.03 * z, 0.01)[..., None] * np.array([0.8, 0.9, 1.2])
    el, az = np.radians(elevation_deg), np.radians(azimuth_deg)
    sun_dir = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    disc = (d @ sun_dir) >= np.cos(np.radians(SUN_RADIUS_DEG))
    om = equirect.solid_angles(h, 2 * h)
    mean = float(np.sum(om[..., None] * sky) / (4 * np.pi)) / 3.0  # over sphere and channels
    env = sky.copy()
    env[disc] = SUN_FACTOR * mean * np.array([1.0, 0.95, 0.85])
    return env.astype(np.float32)


def main(argv=None):
    import argparse

    from addon.cli import _bench_accuracy as acc
    from addon.cli import progress
    from addon.core import exr

    every = acc.RUNGS + (acc.LOBE_RUNG,)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rungs", default=",".join(r[0] for r in acc.RUNGS))
    ap.add_argument("--rough", default=",".join(f"{r:g}" for r in ROUGH))
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.rungs.split(",") if n.strip()]
    unknown = [n for n in names if n not in [r[0] for r in every]]
    if unknown:
        ap.error(f"unknown rungs {unknown}; of {[r[0] for r in every]}")
    rungs = tuple(r for r in every if r[0] in names)
    roughs = tuple(float(x) for x in args.rough.split(","))
    os.chdir(ROOT)
    os.makedirs("build", exist_ok=True)
    path = os.path.abspath(os.path.join("build", "sun_case.exr"))
    exr.write_exr(path, sun_env())
    rows, _, _ = acc.measure(
        [path],
        roughs,
        mat_names=("gold", "plastic"),
        native=False,
        progress=progress,
        rungs=rungs,
    )
    heads = [h for _, _, h in rungs] + ["split-sum floor"]
    print("| material | rough | " + " | ".join(heads) + " |")
    print("|---|---:|" + "---:|" * len(heads))
    for r in rows:
        cells = [acc._pct(r[f]) for f, _, _ in rungs] + [acc._pct(r["floor"])]
        print(f"| {r['material']} | {r['rough']:.2f} | " + " | ".join(cells) + " |")
    for f, _, h in rungs:
        ok = [r for r in rows if max(r[f]) <= (0.05 if r["rough"] >= 0.2 else 0.10)]
        print(f"{h}: within the goal in {len(ok)} of {len(rows)} cases")
    if acc.LOBE_RUNG in rungs:
        print_lobe_gates(path, roughs)
    return 0


def print_lobe_gates(path, roughs):
    """Each extracted light's spread and the gate rung 6's row at each roughness gives it
    (env/bake.lobe_gates: 1 = shaded as a light, 0 = in the lobe levels)."""
    from addon.core import light_shading
    from addon.core.env import bake, hdri

    cfg = bake.EnvConfig(lights_max=bake.DEFAULT_LIGHTS)
    baked = bake.bake_terms(hdri.prepare(path, cfg.max_width)[0], cfg)
    arr = light_shading.as_array(baked.lights)
    lit = arr[np.any(arr[:, 4:7] > 0, axis=1)]
    for j, light in enumerate(lit):
        gates = [
            bake.lobe_gates(
                r, baked.specular_rough, light[None, light_shading.FROM_LEVEL], light[None, 3]
            )[0]
            for r in roughs
        ]
        cells = ", ".join(f"rough {r:g}: {g:.2f}" for r, g in zip(roughs, gates, strict=True))
        print(f"light {j}: spread {np.degrees(light[3]):.2f} deg; rung 6 gates {cells}")


if __name__ == "__main__":
    sys.exit(main())
