"""Bake an equirect HDRI into the environment terms of the split integral: GGX-prefiltered
specular levels, the multiple-scattering term M and the diffuse term Q (docs/environment.md).
Writes one float32 EXR per image and manifest.json; deterministic (byte-identical reruns)."""

from __future__ import annotations

import json
import time

from ..core.env import bake
from . import progress

NAME = "bake-env"
HELP = "bake an HDRI's prefiltered specular levels, M and Q maps into EXR files and a manifest"


def add_arguments(p):
    p.add_argument("--hdri", required=True, help="equirect environment (.exr; .hdr inside Blender)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--max-width",
        type=int,
        default=bake.EnvConfig.max_width,
        help="cap on the level-0 width, a power of two (default %(default)s)",
    )
    p.add_argument(
        "--lights",
        type=int,
        default=0,
        help="extract up to N lights (rung 5's bake; default 0: none)",
    )
    p.add_argument(
        "--lights-free-rough",
        default=str(bake.EnvConfig.lights_free_rough),
        help="table rows from this roughness read light-free copies of the levels (with "
        "--lights; 'off': no copies; default %(default)s)",
    )
    p.add_argument("--json", action="store_true", help="print the manifest as JSON")


def run(args):
    if args.max_width < 16:
        raise ValueError("--max-width must be at least 16")
    if args.lights < 0:
        raise ValueError("--lights must be >= 0")
    free = None if args.lights_free_rough == "off" else float(args.lights_free_rough)
    if free is not None and not 0.0 <= free <= 1.0:
        raise ValueError("--lights-free-rough must be in [0, 1] or 'off'")
    cfg = bake.EnvConfig(max_width=args.max_width, lights_max=args.lights, lights_free_rough=free)
    progress(f"loading {args.hdri}")
    t0 = time.perf_counter()
    result = bake.bake_environment(args.hdri, cfg, progress=progress)
    t_bake = time.perf_counter() - t0
    progress(f"writing {args.out}")
    manifest = result.write(args.out)
    if args.json:
        print(json.dumps(manifest, indent=2, sort_keys=True))
        return 0
    src = manifest["source"]
    print(
        f"baked {len(manifest['images'])} images from {src['input_shape'][1]}x"
        f"{src['input_shape'][0]} into {args.out} in {t_bake:.2f} s "
        f"({result.nbytes() / 2**20:.1f} MiB float32)"
    )
    for e in manifest["images"]:
        h, w = e["shape"][:2]
        params = ", ".join(f"{k} {e[k]:.3g}" for k in ("rough", "r") if k in e)
        print(f"  {e['name']:14s} {w}x{h:<5d} {e['kind']:9s} {params}")
    return 0
