"""What limits rung 5's residual lookups at one roughness row, and four measured alternatives.

    nice .venv/bin/python tools/row_capacity.py --rough 0.2 --k 6,10 --kernel karis,g1 \
        --per-env forest,city --fis 32,64 --fis-hdri forest --bins forest

docs/accuracy.md's 1% misses at rough 0.2 are the residual's fitted lookups
(tools/term_errors.py --lights: with every light exact and no light in any level the residual's
lookups still leave forest 1.00 / 2.30%). `bins` prints where on the probe they err; each other
section prints what one change would give:

  bins      the shipped residual table's (--table: another one's) per-pixel relative error
            (MRE's terms) and its signed mean per mu_o bin, against the residual's exact single
            scatter.

  capacity  the residual row refitted (lookup_mix.fit_row, then refine_row) on the training
            HDRIs with K lookups (--k) into levels prefiltered with --kernel: "karis" the bake's
            D(h) (n.l)+ (env/kernels.ggx), "g1" D(h) G1(l), the exact lobe at normal incidence
            (n = v = R). Prints the leave-one-HDRI-out relative RMS (fit_row's score: what the
            fit predicts on an HDRI it did not see) before and after refine_row. --mu-nodes:
            the table's mu nodes (counts uniform in mu_o, thetaN uniform in theta_o, sqrtN
            uniform in sqrt(mu_o));
            --candidate-s: the search's widths (lookup_mix.CANDIDATE_S).
  per-env   the shipped row's lookups with weights fitted on one HDRI alone (what a bake-time
            fit per environment could reach), scored on that HDRI turned by 137.5 degrees (the
            same environment seen by other pixels), against the shipped weights.
  fis       filtered importance sampling (Krivanek & Colbert 2007): N visible-normal samples
            (Heitz 2018) of the exact lobe per pixel on a fixed (u1, u2) lattice, each reading
            the level whose GGX footprint 4 pi alpha^2 is c / (N pdf), weights G2 / G1 per
            sample, normalised and times E: single-scatter relL2 / MRE of the residual against
            its exact single scatter, beside the shipped residual table's.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from types import SimpleNamespace

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import lookup_mix as lm  # noqa: E402
from addon.core import model, split_model  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import bake as env_bake  # noqa: E402
from addon.core.env import kernels  # noqa: E402
from tools import fit_lookup_mix as fit  # noqa: E402
from tools.beyond_split_sum import prepared_hdri  # noqa: E402

KARIS = kernels.ggx


def ggx_g1(alpha, x_max=0.5):
    """D(h) G1(l) of the GGX prefilter at n = v = R, up to a constant (x = sin^2(theta / 2),
    n.l = 1 - 2 x); cut beyond x_max as kernels.ggx."""
    a2 = np.float32(float(alpha) ** 2)
    cut = np.float32(x_max)

    def kernel(x):
        d = (x * (np.float32(1.0) - a2) + a2) ** 2
        t = np.maximum(np.float32(1.0) - np.float32(2.0) * x, np.float32(1e-7))
        g1 = 2.0 / (1.0 + np.sqrt(1.0 + a2 * (1.0 - t * t) / (t * t)))
        out = np.where(x < 0.5, g1 / d, 0.0).astype(np.float32)
        if cut < 0.5:
            out[x > cut] = 0.0
        return out

    kernel.x_max = float(x_max)
    return kernel


KERNELS = {"karis": KARIS, "g1": ggx_g1}


def mu_nodes(spec):
    """Table mu nodes from a --mu-nodes entry: "9" uniform in mu_o (9 is lookup_mix.MU_NODES),
    "theta9" uniform in theta_o = acos(mu_o) (in mu_o denser towards normal incidence), "sqrt9"
    uniform in sqrt(mu_o) (denser towards grazing)."""
    if spec.startswith("sqrt"):
        n = int(spec[4:])
        return tuple((j / (n - 1)) ** 2 for j in range(n))
    if spec.startswith("theta"):
        nodes = np.cos(np.linspace(np.pi / 2, 0.0, int(spec[5:])))
        return (0.0, *map(float, nodes[1:-1]), 1.0)
    n = int(spec)
    return tuple(j / (n - 1) for j in range(n))


def capacity(rough, ks, kernel_names, node_specs=("9",), widths=None):
    """widths: lookup_mix.CANDIDATE_S of the search (None: as shipped); S_BOUNDS then reaches
    1.25 x the widest (fit_lookup_mix --candidate-s)."""
    saved = lm.MU_NODES, lm.CANDIDATE_S, lm.S_BOUNDS
    if widths:
        fit.set_candidate_widths(widths)
    try:
        for name in kernel_names:
            kernels.ggx = KERNELS[name]
            t0 = time.time()
            train = [fit.TurnedScenes(n, fit.SIZE) for n in fit.TRAIN]
            cases = [s.case("residual", rough) for s in train]
            for spec in node_specs:
                lm.MU_NODES = mu_nodes(spec)
                for k in ks:
                    keys, _, rss, yy = lm.fit_row(cases, rough, k, lm.BEAM)
                    _, _, rss2, yy2 = lm.refine_row(cases, rough, keys)
                    print(
                        f"capacity: kernel {name}, K = {k}, mu nodes {spec}, widths "
                        f"{','.join(f'{w:g}' for w in lm.CANDIDATE_S)}: held-out relative RMS "
                        f"{np.sqrt(rss / yy):.4f}, refined {np.sqrt(rss2 / yy2):.4f} "
                        f"({time.time() - t0:.0f} s)",
                        flush=True,
                    )
    finally:
        kernels.ggx = KARIS
        lm.MU_NODES, lm.CANDIDATE_S, lm.S_BOUNDS = saved


def per_env(rough, names):
    i = lm.ROUGH_NODES.index(rough)
    table = lm.load()["residual"]
    keys = np.asarray(table["keys"][i], np.float64)
    shipped = np.asarray(table["weights"][i], np.float64).T.ravel()

    def system(case):
        hm = lm.hat(case.mu, lm.MU_NODES)
        cols = np.hstack([lm._lookup_block(case, hm, keys[k], rough) for k in range(len(keys))])
        return lm._system([case], lambda _, a=cols: a)

    for name in names:
        train = system(fit.Scene(name, 32).case("residual", rough))
        test = system(fit.Scene(name, 32, turn_deg=137.5).case("residual", rough))
        own = lm._solve_sum_to_one(train[0], train[1], len(keys))
        for label, x in (("shipped weights", shipped), (f"fitted on {name}", own)):
            rms = [np.sqrt(lm._residual(x, *sy) / sy[2]) for sy in (train, test)]
            print(
                f"per-env: {name} rough {rough:g}, {label}: relative RMS {rms[0]:.4f} on "
                f"{name}, {rms[1]:.4f} on {name} turned 137.5 deg",
                flush=True,
            )


def vndf(v, alpha, u1, u2):
    """Heitz 2018 visible-normal samples in the local frame (z = n): v (P, 3), u (P,)."""
    vh = v * [alpha, alpha, 1.0]
    vh /= np.linalg.norm(vh, axis=1, keepdims=True)
    lensq = vh[:, 0] ** 2 + vh[:, 1] ** 2
    inv = 1.0 / np.sqrt(np.maximum(lensq, 1e-30))
    t1 = np.where(
        (lensq > 0)[:, None], np.stack([-vh[:, 1] * inv, vh[:, 0] * inv, 0 * lensq], 1), [1, 0, 0]
    )
    t2 = np.cross(vh, t1)
    r, phi = np.sqrt(u1), 2.0 * np.pi * u2
    p1, p2 = r * np.cos(phi), r * np.sin(phi)
    s = 0.5 * (1.0 + vh[:, 2])
    p2 = (1.0 - s) * np.sqrt(np.maximum(0.0, 1.0 - p1 * p1)) + s * p2
    p3 = np.sqrt(np.maximum(0.0, 1.0 - p1 * p1 - p2 * p2))
    nh = p1[:, None] * t1 + p2[:, None] * t2 + p3[:, None] * vh
    ne = nh * [alpha, alpha, 1.0]
    ne[:, 2] = np.maximum(1e-6, ne[:, 2])
    return ne / np.linalg.norm(ne, axis=1, keepdims=True)


def residual_case(rough, name, size=32, table_path=None):
    """The residual of `name`'s default light extraction on the probe: a namespace with its
    lights-free bake (alone), the probe's pixels and frames, the exact single scatter (F = 1)
    of the residual (exact), E and the shipped residual table's mixture times E (table)."""
    env = prepared_hdri(name)
    config = env_bake.EnvConfig(lights_max=env_bake.DEFAULT_LIGHTS)
    residual = env_bake.extract_lights(env, config).residual
    alone = env_bake.bake_terms(residual, dataclasses.replace(config, lights_max=0))
    normals, rows, cols, interior = pr.probe_pixels(size)
    t, b, mu = pr.local_frames(normals)
    mu = np.maximum(mu, 1e-4)
    refl = 2.0 * mu[:, None] * normals - pr.VIEW
    ones = np.ones((len(normals), 3))
    exact = pr.single_scatter(residual, normals, rough, ones[0], ones[0])
    rr = np.full(len(normals), rough)
    _, parts = model.total_albedo(mu, rr, ones, ones, 0 * ones, variant="improved")
    e = parts["E_F"]
    table = lm.load(path=table_path)["residual"]
    m_1, _ = split_model.fitted_mixtures(alone, normals, refl, mu, rr, table, None)
    return SimpleNamespace(
        env=env,
        residual=residual,
        alone=alone,
        normals=normals,
        rows=rows,
        cols=cols,
        interior=interior,
        t=t,
        b=b,
        mu=mu,
        exact=exact,
        e=e,
        table=m_1 * e,
        size=size,
    )


def figures(case, approx):
    image = pr._image
    rel, mre = pr.metrics(
        image(approx, case.rows, case.cols, case.size),
        image(case.exact, case.rows, case.cols, case.size),
    )
    return f"{100 * rel:.2f} / {100 * mre:.2f}%"


#: mu_o bins of the --bins table.
BINS = (0.0, 0.25, 0.5, 0.75, 0.9, 0.97, 1.0001)


def bins(rough, name, table_path=None):
    """The shipped residual table's (or table_path's) per-pixel relative error (MRE's terms) and
    its signed mean, per mu_o bin: where on the probe the residual's lookups err."""
    c = residual_case(rough, name, table_path=table_path)
    a, y, mu = c.table[c.interior], c.exact[c.interior], c.mu[c.interior]
    denominator = np.abs(y) + 1e-3 * y.mean()
    per, signed = (np.abs(a - y) / denominator).mean(-1), ((a - y) / denominator).mean(-1)
    which = (
        "the shipped residual table"
        if table_path is None
        else f"the residual table of {table_path}"
    )
    print(f"bins: {name} rough {rough:g}, {which}: {figures(c, c.table)}")
    for lo, hi in zip(BINS[:-1], BINS[1:], strict=True):
        sel = (mu >= lo) & (mu < hi)
        if sel.any():
            print(
                f"bins: mu_o {lo:.2f}-{min(hi, 1.0):.2f}: {int(sel.sum())} pixels, MRE "
                f"{100 * per[sel].mean():.2f}%, signed {100 * signed[sel].mean():+.2f}%",
                flush=True,
            )


def fis(rough, name, counts, spreads):
    case = residual_case(rough, name)
    normals, t, b, mu, e = case.normals, case.t, case.b, case.mu, case.e
    n_px = len(normals)
    alone = case.alone
    print(f"fis: {name} rough {rough:g}, the shipped residual table: {figures(case, case.table)}")
    alpha = rough * rough
    a2 = alpha * alpha

    def lam(cos):
        cos = np.clip(cos, 1e-6, 1.0)
        return (-1.0 + np.sqrt(1.0 + a2 * (1.0 - cos * cos) / (cos * cos))) / 2.0

    v_loc = np.stack([pr.VIEW @ t.T, pr.VIEW @ b.T, mu], 1)
    golden = (np.sqrt(5.0) - 1.0) / 2.0
    for count in counts:
        for spread in spreads:
            acc, wsum = 0.0, 0.0
            for i in range(count):
                h = vndf(
                    v_loc, alpha, np.full(n_px, (i + 0.5) / count), np.full(n_px, i * golden % 1)
                )
                vh = np.sum(v_loc * h, 1)
                l_loc = 2.0 * vh[:, None] * h - v_loc
                w = np.where(l_loc[:, 2] > 0, (1 + lam(mu)) / (1 + lam(mu) + lam(l_loc[:, 2])), 0)
                d_h = a2 / (np.pi * (h[:, 2] ** 2 * (a2 - 1.0) + 1.0) ** 2)
                pdf = d_h / (4.0 * mu * (1.0 + lam(mu)))
                a_level = np.sqrt(spread / (count * np.maximum(pdf, 1e-12)) / (4.0 * np.pi))
                level = np.clip(np.sqrt(a_level), 0.0, 1.0)
                d = l_loc[:, :1] * t + l_loc[:, 1:2] * b + l_loc[:, 2:] * normals
                acc = acc + w[:, None] * split_model.level_mix(
                    alone.specular, alone.specular_rough, level, d
                )
                wsum = wsum + w
            est = acc / np.maximum(wsum, 1e-12)[:, None] * e
            figs = figures(case, est)
            print(f"fis: {name} rough {rough:g}, N = {count}, c = {spread:g}: {figs}", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rough", type=float, default=0.2, help="a row of lookup_mix.ROUGH_NODES")
    ap.add_argument("--k", default="", help="capacity: lookups per row, e.g. 6,10")
    ap.add_argument("--kernel", default="karis", help="capacity: karis,g1")
    ap.add_argument("--per-env", default="", help="per-env: HDRIs, e.g. forest,city")
    ap.add_argument("--fis", default="", help="fis: sample counts, e.g. 32,64")
    ap.add_argument("--fis-spread", default="0.3,1", help="fis: footprint factors c")
    ap.add_argument("--fis-hdri", default="forest")
    ap.add_argument("--mu-nodes", default="9", help="capacity: mu nodes, e.g. 5,9,17,theta9,sqrt9")
    ap.add_argument("--candidate-s", default="", help="capacity: the search's widths (x rough)")
    ap.add_argument("--bins", default="", help="bins: HDRIs, e.g. forest")
    ap.add_argument("--table", default=None, help="bins: a lookup_mix.json other than the shipped")
    args = ap.parse_args()
    if args.rough not in lm.ROUGH_NODES:
        ap.error(f"--rough must be a table row: {lm.ROUGH_NODES}")
    if args.k:
        ks = [int(x) for x in args.k.split(",")]
        widths = [float(x) for x in args.candidate_s.split(",")] if args.candidate_s else None
        capacity(args.rough, ks, args.kernel.split(","), args.mu_nodes.split(","), widths)
    if args.per_env:
        per_env(args.rough, args.per_env.split(","))
    for name in filter(None, args.bins.split(",")):
        bins(args.rough, name, args.table)
    if args.fis:
        counts = [int(x) for x in args.fis.split(",")]
        spreads = [float(x) for x in args.fis_spread.split(",")]
        fis(args.rough, args.fis_hdri, counts, spreads)


if __name__ == "__main__":
    main()
