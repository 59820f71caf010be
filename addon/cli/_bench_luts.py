"""bench luts: bake time and maximum table error against independent estimates."""

from __future__ import annotations

import tempfile
import time

import numpy as np

from ..core import albedo, luts, reference
from ..core import kulla_conty as kc
from .bench import max_abs, timed


def independent_d0(mu, rough, r, e_avg_of_rough, n_u=384):
    """D0 at points from NDF-space quadrature (E_F, E) and an independent F_avg rule."""
    e = reference.albedo_ndf_quadrature(mu, rough, n_u=n_u, n_phi=n_u // 2)
    e_f = reference.albedo_ndf_quadrature(mu, rough, r, np.zeros_like(r), n_u=n_u, n_phi=n_u // 2)
    f_avg = reference.f_avg_simpson(r, np.zeros_like(r))
    return kc.specular_albedo(e_f, e, kc.fms_factor(f_avg, e_avg_of_rough))


def run(args, progress):
    cfg = luts.LutConfig()
    t0 = time.perf_counter()
    baker = luts.Baker(cfg)
    t_init = time.perf_counter() - t0
    timings = {"quadrature histograms (shared)": t_init}
    tables = {}
    for name, method in [
        ("ggx_E", baker.ggx_e),
        ("ggx_E_avg", baker.ggx_e_avg),
        ("F_avg", baker.f_avg),
        ("D0+D0_avg", baker.d0),
        ("edgetint_factor", baker.edgetint_factor),
    ]:
        tables[name], timings[name] = timed(method)
    with tempfile.TemporaryDirectory() as tmp:
        _, timings["write EXR + manifest"] = timed(
            luts.write_luts,
            tmp,
            {
                "ggx_E": tables["ggx_E"],
                "ggx_E_avg": tables["ggx_E_avg"],
                "F_avg": tables["F_avg"],
                "D0": tables["D0+D0_avg"][0],
                "D0_avg": tables["D0+D0_avg"][1],
                "edgetint_factor": tables["edgetint_factor"],
            },
            baker,
        )
    total = sum(timings.values())
    print("bench luts: bake time (2-core machine figures are noisy; compare ratios)")
    for k, v in timings.items():
        print(f"  {k:32s} {v:7.3f} s")
    print(f"  {'total':32s} {total:7.3f} s   (goal: <= 10 s)")

    progress("independent estimates (NDF-space quadrature)")
    rng = np.random.default_rng(7)
    n_pick = 24 if args.quick else 96
    mu_i = rng.integers(0, cfg.n_mu, n_pick)
    ro_i = rng.integers(0, cfg.n_rough, n_pick)
    r_i = rng.integers(0, cfg.n_r, n_pick)
    edges = np.array([[i, j] for i in (0, cfg.n_mu - 1) for j in range(0, cfg.n_rough, 3)])
    mu_i = np.concatenate([mu_i, edges[:, 0], np.arange(0, cfg.n_mu, 3), np.arange(0, cfg.n_mu, 3)])
    ro_i = np.concatenate(
        [
            ro_i,
            edges[:, 1],
            np.zeros(len(range(0, cfg.n_mu, 3)), int),
            np.full(len(range(0, cfg.n_mu, 3)), cfg.n_rough - 1),
        ]
    )
    r_i = np.resize(r_i, mu_i.size)
    mu, rough, r = baker.mu[mu_i], baker.rough[ro_i], baker.r[r_i]
    n_u = np.where(mu_i == 0, 1536, 384)
    rows = []
    e_tab = tables["ggx_E"][0][ro_i, mu_i, 0]
    e_ref = np.concatenate(
        [
            reference.albedo_ndf_quadrature(
                mu[k : k + 1], rough[k : k + 1], n_u=int(n_u[k]), n_phi=int(n_u[k]) // 2
            )
            for k in range(mu.size)
        ]
    )
    rows.append(("ggx_E (E)", max_abs(e_tab, e_ref), mu.size))
    e_avg_ref = np.array(
        [
            np.sum(2 * w * m * reference.albedo_ndf_quadrature(m, np.full_like(m, ro)))
            for ro in baker.rough[:: 4 if not args.quick else 8]
            for m, w in [albedo.gauss_legendre(64)]
        ]
    )
    e_avg_tab = tables["ggx_E_avg"][0][0, :: 4 if not args.quick else 8, 0]
    rows.append(("ggx_E_avg", max_abs(e_avg_tab, e_avg_ref), e_avg_ref.size))
    rg = rng.random((64, 2))
    ri = (rg[:, 0] * (cfg.n_r - 1)).astype(int)
    gi = (rg[:, 1] * (cfg.n_g - 1)).astype(int)
    node_r, node_g = baker.f_avg_nodes()  # rows at the edge-tint coordinate (luts.py)
    fa_ref = reference.f_avg_simpson(node_r[ri, gi], node_g[ri, gi])
    fa_tab = tables["F_avg"][0][gi, ri, 0]
    rows.append(("F_avg", max_abs(fa_tab, fa_ref), 64))
    d0_tab = tables["D0+D0_avg"][0][0][ro_i, r_i * cfg.n_mu + mu_i, 0]
    d0_ref = np.concatenate(
        [
            independent_d0(
                mu[k : k + 1], rough[k : k + 1], r[k : k + 1], baker.E_avg[ro_i[k]], n_u=int(n_u[k])
            )
            for k in range(mu.size)
        ]
    )
    rows.append(("D0", max_abs(d0_tab, d0_ref), mu.size))
    print("\nbench luts: maximum |table - independent estimate| (goal: <= 1e-3)")
    for name, err, count in rows:
        print(f"  {name:16s} {err:9.2e}   over {count} cells incl. mu = 0, mu = 1, rough = 0, 1")
    return 0
