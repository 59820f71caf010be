"""The default rung's error with the bundled HDRIs turned about +Z (numpy, whole material).

    nice .venv/bin/python tools/turn_sweep.py --turns 0,90,137.5,225 --rough 0.2,0.3,0.5 \
        --material gold --jobs 2

The accuracy pages see each HDRI in one orientation (Blender's default mapping), and the
lights' schedule and the sub-lights were chosen on those figures; the tables are fitted with
the training HDRIs also turned 60, 180 and 300 degrees (luts/lookup_mix.json's
train_turns_deg), none of this sweep's turns but 0. Turning an HDRI
about the vertical axis is the same environment seen by other pixels of the probe (a sun that
was near the probe's centre lands near its rim). Per HDRI, turn and roughness this prints the
node group's relL2 / MRE (%) against the exact model, as tools/term_errors.py computes them
(node_groups._eval of the default rung on the default bake of the turned HDRI, against
probe_reference.render_exact), and the largest figure over the turns.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import os
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import bake as env_bake  # noqa: E402
from tools import term_errors  # noqa: E402
from tools.beyond_split_sum import prepared_hdri  # noqa: E402

SIZE = 32


def measure(job):
    """[(name, turn, rough, rel_l2, mre)] of one (HDRI, turn)."""
    name, turn, roughs, material, halo, halo_min = job
    env = prepared_hdri(name, turn)
    config = env_bake.EnvConfig(lights_max=env_bake.DEFAULT_LIGHTS)
    if halo is not None:
        config = dataclasses.replace(config, lights_halo_kurtosis=halo)
    if halo_min is not None:
        config = dataclasses.replace(config, lights_halo_min_deg=halo_min)
    bake = env_bake.bake_terms(env, config)
    r, g, rho = term_errors.MATERIALS[material]
    out = []
    for rough in roughs:
        ref, _ = pr.render_exact(env, SIZE, rough, r, g, rho)
        got = sum(term_errors.term_images(bake, SIZE, rough, material).values())
        out.append((name, turn, rough, *pr.metrics(got, ref)))
    print(f"{name} turned {turn:g}: done", file=sys.stderr, flush=True)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdris", default="forest,city,sunset,courtyard,interior,night,studio,sunrise")
    ap.add_argument("--turns", default="0,90,137.5,225")
    ap.add_argument("--rough", default="0.2,0.3,0.5")
    ap.add_argument("--material", default="gold", choices=sorted(term_errors.MATERIALS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument(
        "--halo-kurtosis",
        type=float,
        default=None,
        help="EnvConfig.lights_halo_kurtosis (0: no core and halo; env/halos.py)",
    )
    ap.add_argument(
        "--halo-min-deg",
        type=float,
        default=None,
        help="EnvConfig.lights_halo_min_deg (0: compact lights split too)",
    )
    args = ap.parse_args()
    turns = [float(t) for t in args.turns.split(",")]
    roughs = [float(x) for x in args.rough.split(",")]
    names = args.hdris.split(",")
    halo = (args.halo_kurtosis, args.halo_min_deg)
    jobs = [(n, t, roughs, args.material, *halo) for n in names for t in turns]
    with multiprocessing.Pool(args.jobs) as pool:
        rows = [row for part in pool.map(measure, jobs, chunksize=1) for row in part]
    print(f"{args.material}, default rung, numpy, {SIZE} px: relL2 / MRE (%) per turn (degrees)\n")
    heads = " | ".join(f"{t:g}" for t in turns)
    print(f"| HDRI | rough | {heads} | largest |")
    print("|---|---:|" + "---:|" * (len(turns) + 1))
    for name in names:
        for rough in roughs:
            cells = [r for r in rows if r[0] == name and r[2] == rough]
            text = " | ".join(f"{100 * r[3]:.2f} / {100 * r[4]:.2f}" for r in cells)
            worst = 100 * max(max(r[3], r[4]) for r in cells)
            print(f"| {name} | {rough:g} | {text} | {worst:.2f} |")


if __name__ == "__main__":
    main()
