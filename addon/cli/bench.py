"""Benchmarks that print figures (speed goals live here, not in tests).

bench luts   bake time of every table and its maximum error against an independent
             high-sample estimate (NDF-space quadrature, reference.py)
bench lobe   rung 6's bake (lobe levels): CPU seconds and size per roughness row, the near
             sums' cost, the FFT bake against the direct sum (_bench_lobe.py)

The other targets' modules (TARGETS) say what they print.
"""

from __future__ import annotations

import time

import numpy as np

from . import progress

NAME = "bench"
HELP = "print speed and error figures (luts; later: env, eevee)"

TARGETS = {
    "luts": "._bench_luts",
    "env": "._bench_env",
    "fresnel": "._bench_fresnel",
    "nodegroup": "._bench_nodegroup",
    "build": "._bench_build",
    "probe": "._bench_probe",
    "bases": "._bench_bases",
    "needs": "._bench_needs",
    "world-render": "._bench_world_render",
    "accuracy": "._bench_accuracy",
    "lobe": "._bench_lobe",
}


def add_arguments(p):
    p.add_argument("target", choices=sorted(TARGETS), help="what to measure")
    p.add_argument("--quick", action="store_true", help="fewer reference points (smoke run)")
    p.add_argument(
        "--hdri",
        help="bundled HDRI that nodegroup renders (default forest.exr; courtyard.exr: 8 lights)",
    )


def run(args):
    import importlib

    module = importlib.import_module(TARGETS[args.target], __package__)
    return module.run(args, progress)


def timed(fn, *a, **k):
    t0 = time.perf_counter()
    out = fn(*a, **k)
    return out, time.perf_counter() - t0


def max_abs(a, b):
    return float(np.max(np.abs(np.asarray(a, np.float64) - np.asarray(b, np.float64))))
