"""bench fresnel: how Fresnel enters the single-scatter split sum, measured against exact E_F.

Candidates (each gives E_F(mu, rough; r, g) from tables the node group can read):
  F(mu_o) E      Fresnel at the view angle times the F = 1 albedo (the common shortcut)
  F82            F0 (E - S5) + S5 - b S6 from luts/ggx_E (F0 = F(1), b from F(1/7), F90 = 1)
  basis4         sum_k U_k(mu, rough) V_k(r, g), luts/EF_basis + luts/EF_coeff (ef_basis.py)
Reference: albedo.albedo_ss(mu, rough, r, g), the exact quadrature. Test points are seeded
uniform random (mu, rough, r, g), off the table nodes, so table interpolation error is included.
"""

from __future__ import annotations

import numpy as np

from ..core import albedo, ef_basis, luts
from ..core.fresnel import fresnel_artistic
from ..core.quadrature import seeded_rng

MU_BAR = 1.0 / 7.0


def f82_from_moments(e, s5, s6, r, g):
    """The F82-style split-sum reconstruction (luts.py docstring) for F90 = 1."""
    f0 = fresnel_artistic(1.0, r, g)
    f7 = fresnel_artistic(MU_BAR, r, g)
    schlick = f0 + (1.0 - f0) * (1.0 - MU_BAR) ** 5
    b = (schlick - f7) / (MU_BAR * (1.0 - MU_BAR) ** 6)
    return f0 * (e - s5) + s5 - b * s6


def candidates(mu, rough, r, g, lut_dir=None):
    lut_dir = lut_dir or luts.default_lut_dir()
    arrays, _ = luts.load_luts(lut_dir)
    m = ef_basis.bilinear_nodes(arrays["ggx_E"], mu, rough)
    e, s5, s6 = m[..., 0], m[..., 1], m[..., 2]
    return {
        "F(mu_o) E": fresnel_artistic(mu, r, g) * e,
        "F82": f82_from_moments(e, s5, s6, r, g),
        "basis4": ef_basis.evaluate(ef_basis.load(lut_dir), mu, rough, r, g),
    }


def sample_points(n, seed=7):
    rng = seeded_rng(seed)
    mu = rng.uniform(0.05, 1.0, n)
    rough = rng.uniform(0.05, 1.0, n)
    r = rng.uniform(0.02, 0.95, n)
    g = rng.uniform(0.0, 1.0, n)
    return mu, rough, r, g


def metal_points(n, seed=8):
    """Points where measured metals' channels sit: r in [0.5, 0.999], 1 - g log-uniform in
    [1e-5, 1e-1] (gold's preset red: r 0.967, g 0.9992), where F jumps along g."""
    rng = seeded_rng(seed)
    mu = rng.uniform(0.05, 1.0, n)
    rough = rng.uniform(0.05, 1.0, n)
    r = rng.uniform(0.5, 0.999, n)
    g = 1.0 - 10.0 ** rng.uniform(-5.0, -1.0, n)
    return mu, rough, r, g


def _table(mu, rough, r, g, progress):
    progress(f"exact E_F at {mu.size} points")
    exact = albedo.albedo_ss(mu, rough, r, g)
    print(f"{'method':12s} {'max abs':>9s} {'rms abs':>9s} {'max rel':>9s} {'mean rel':>9s}")
    for name, est in candidates(mu, rough, r, g).items():
        err = np.abs(est - exact)
        rel = err / np.maximum(exact, 1e-6)
        print(
            f"{name:12s} {err.max():9.2e} {np.sqrt(np.mean(err**2)):9.2e} "
            f"{rel.max():9.2e} {rel.mean():9.2e}"
        )


def run(args, progress):
    n = 300 if args.quick else 2000
    print(f"E_F error against exact quadrature, {n} seeded points, mu, rough in [0.05, 1],")
    print("r in [0.02, 0.95], g in [0, 1]; relative error = |a - b| / b")
    _table(*sample_points(n), progress)
    print(f"\nthe same at {n} metal-like points: r in [0.5, 0.999], 1 - g in [1e-5, 1e-1]")
    _table(*metal_points(n), progress)
    return 0
