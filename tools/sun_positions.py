"""Issue 4's small sun at sharp lobes: how much the figure depends on where the sun is, and
whether shading it as a disc helps (a study; nothing here ships).

    nice .venv/bin/python tools/sun_positions.py            # about 6 min
    nice .venv/bin/python tools/sun_positions.py --disc     # + the mirror disc (about 12 min)

tools/sun_case.py puts the 2-degree sun at one place (elevation 35, azimuth 30 degrees). At
rough <= 0.1 its reflection on the 32 px probe is one or two pixels, which carry most of the
image's squared radiance (the "top pixel" column: the brightest pixel's share of sum b^2), so
the relL2 figure is the error of those pixels, and it depends on where the disc's edge falls
among them. Here the sun is put at that place and at 7 seeded
random ones (elevation 10-60, azimuth -60..60 degrees); per roughness the single scatter (F = 1,
numpy) of rung 5 (split_model's lookups into the rung-5 bake, lights_array shaded with their
gates: what the node group evaluates) and of the split-sum floor (the exact prefilter along R,
probe_reference.prefiltered_at) against the exact model. Prints relL2 % per position, then
median / max.

--disc adds a model that is not shipped (the "mirror disc"; the shipped lights are
light_shading's ellipse model, GGX averaged over the light's half vectors): compact lights out of
every level, shaded below alpha = 2 rho (rho the light's angular radius from its solid angle)
as a uniform disc, its radiance times E times the share of the lobe inside the disc (the lobe
linearised about R: GGX slopes of width alpha map to offsets 2 m_x in the plane of incidence
and 2 mu_o m_y across it; the disc becomes an ellipse in slope space, whose share is integrated
over 16 ray directions with the radial CDF r^2 / (1 + r^2) of GGX slopes), blended into the
widened point light by smoothstep(alpha / rho, 1, 2). It is then measured on the 8 bundled
HDRIs too (24 px, relL2 / MRE %), whose small lamps and suns are a few peaked texels, not
discs.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import sys
import warnings

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import light_shading, lookup_mix  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.albedo import albedo_ss  # noqa: E402
from addon.core.env import bake as env_bake  # noqa: E402
from addon.core.env import hdri  # noqa: E402
from tools.beyond_split_sum import bundled_hdris  # noqa: E402
from tools.fit_lookup_mix import figures, lights_config, residual_predict  # noqa: E402
from tools.sun_case import sun_env  # noqa: E402

F1 = np.ones(3)
ROUGH = (0.05, 0.1, 0.15, 0.2, 0.3)
DISC_BLEND = (1.0, 2.0)  # alpha / rho where the mirror disc hands over to the point light
N_RAYS = 16


def positions(n=8, seed=1):
    rng = np.random.default_rng(seed)
    rest = [(float(rng.uniform(10, 60)), float(rng.uniform(-60, 60))) for _ in range(n - 1)]
    return [(35.0, 30.0)] + rest


def ellipse_share(x, y, a, b, n=N_RAYS):
    """Share of unit GGX slopes (density 1 / (pi (1 + |m|^2)^2)) inside the ellipse of centre
    (x, y) and semi-axes a, b (P,): rays from the origin in n directions, each adding
    F(t_far) - F(t_near), F(t) = t^2 / (1 + t^2)."""
    phi = (np.arange(n) + 0.5) / n * 2.0 * np.pi
    ux, uy = np.cos(phi)[None, :], np.sin(phi)[None, :]
    x, y, a, b = (np.asarray(q, np.float64)[:, None] for q in (x, y, a, b))
    qa = (ux / a) ** 2 + (uy / b) ** 2
    qb = -2.0 * (ux * x / a**2 + uy * y / b**2)
    qc = (x / a) ** 2 + (y / b) ** 2 - 1.0
    disc = qb * qb - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    t0 = np.maximum((-qb - root) / (2.0 * qa), 0.0)
    t1 = np.maximum((-qb + root) / (2.0 * qa), 0.0)
    cdf = lambda t: t * t / (1.0 + t * t)  # noqa: E731
    return np.where(disc > 0.0, cdf(t1) - cdf(t0), 0.0).mean(-1)


def disc_lights(lights, normals, mu, rough):
    """(L, P, 3) each light as a uniform disc: radiance x share of the lobe inside (E = 1)."""
    alpha = max(rough * rough, 1e-4)
    refl = 2.0 * mu[:, None] * normals - pr.VIEW[None, :]
    t_in = normals - mu[:, None] * refl
    t_in /= np.maximum(np.linalg.norm(t_in, axis=-1, keepdims=True), 1e-12)
    t_out = np.cross(refl, t_in)
    m = np.maximum(mu, 1e-3)
    out = np.zeros((lights.shape[0], normals.shape[0], 3))
    for j, light in enumerate(lights):
        omega = light[7]
        if omega <= 0.0:
            continue
        rho = np.arccos(1.0 - omega / (2.0 * np.pi))
        c = light[:3]
        cr = np.maximum(refl @ c, 1e-6)
        a = np.full(mu.shape, np.tan(rho) / (2.0 * alpha))
        share = ellipse_share(
            (t_in @ c) / cr / (2.0 * alpha), (t_out @ c) / cr / (2.0 * alpha * m), a, a / m
        )
        out[j] = np.where(refl @ c > 0.0, share, 0.0)[:, None] * (light[4:7] / omega)[None, :]
    return out


@functools.cache
def _residual_table():
    return lookup_mix.load()["residual"]


def rung5(bake, normals, mu, rough, disc=False, widen=None):
    """Single scatter (F = 1) of rung 5 from a bake with lights, (P, 3); widen: None for the
    shipped light model (light_shading's ellipse), else the widened model's widening (studies)."""
    view = np.broadcast_to(pr.VIEW, normals.shape)
    refl = 2.0 * mu[:, None] * normals - pr.VIEW[None, :]
    lights = light_shading.as_array(bake.lights)
    e = albedo_ss(mu, rough, np.ones((mu.size, 3)), np.ones((mu.size, 3)))[:, 0]
    kw = {} if widen is None else {"model": "widened", "widen": widen}
    each = light_shading.shade(lights, normals, view, rough, F1, F1, each=True, **kw)
    each /= e[None, :, None]
    if disc:
        rho = np.arccos(1.0 - np.maximum(lights[:, 7], 0.0) / (2.0 * np.pi))
        lo, hi = DISC_BLEND
        beta = np.clip((max(rough * rough, 1e-4) / np.maximum(rho, 1e-9) - lo) / (hi - lo), 0, 1)
        beta = (beta * beta * (3.0 - 2.0 * beta))[:, None, None]
        each = beta * each + (1.0 - beta) * disc_lights(lights, normals, mu, rough)
    table = _residual_table()
    return e[:, None] * residual_predict(bake, each, normals, refl, mu, rough, table)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--disc", action="store_true", help="also the mirror-disc model (not shipped)")
    ap.add_argument(
        "--widen",
        type=float,
        help="shade the lights with the widened model (before the disc and ellipse models) at "
        "this widening",
    )
    ap.add_argument(
        "--compact-ratio",
        type=float,
        help="EnvConfig.lights_compact_ratio of rung 5's bake (studies: 0 takes compact lights "
        "out of every level)",
    )
    args = ap.parse_args()
    cfg = lights_config()
    if args.compact_ratio is not None:
        cfg = dataclasses.replace(cfg, lights_compact_ratio=args.compact_ratio)
    cfg_disc = dataclasses.replace(cfg, lights_compact_ratio=0.0)  # compact: out of every level
    normals, _, _, interior = pr.probe_pixels(32)
    _, _, mu = pr.local_frames(normals)
    refl = 2.0 * mu[:, None] * normals - pr.VIEW[None, :]
    cols = ["rung 5", "floor"] + (["mirror disc"] if args.disc else [])
    per = {(c, r): [] for c in cols for r in ROUGH}
    print("| sun (elevation, azimuth) | rough | top pixel | " + " | ".join(cols) + " |")
    print("|---|---:|---:|" + "---:|" * len(cols))
    for el, az in positions():
        env = sun_env(elevation_deg=el, azimuth_deg=az)
        lit = env_bake.bake_environment(env, cfg)
        lit_disc = env_bake.bake_environment(env, cfg_disc) if args.disc else None
        for rough in ROUGH:
            ref = pr.single_scatter(env, normals, rough, F1, F1)
            e = albedo_ss(mu, rough, np.ones((mu.size, 3)), np.ones((mu.size, 3)))[:, 0]
            got = {
                "rung 5": rung5(lit, normals, mu, rough, widen=args.widen),
                "floor": e[:, None] * pr.prefiltered_at(env, refl, rough),
            }
            if args.disc:
                got["mirror disc"] = rung5(lit_disc, normals, mu, rough, disc=True)
            cells = []
            for c in cols:
                rel = figures(got[c], ref, interior)[0]
                per[(c, rough)].append(rel)
                cells.append(f"{rel:.1f}")
            b2 = np.sum(np.square(ref[interior]), axis=-1)
            top = f"{100.0 * b2.max() / b2.sum():.0f}%"
            head = f"| {el:.0f}, {az:.0f} | {rough:.2f} | {top} | "
            print(head + " | ".join(cells) + " |", flush=True)
    print("\n| rough | " + " | ".join(f"{c} median / max" for c in cols) + " |")
    print("|---:|" + "---:|" * len(cols))
    for rough in ROUGH:
        cells = [f"{np.median(per[(c, rough)]):.1f} / {np.max(per[(c, rough)]):.1f}" for c in cols]
        print(f"| {rough:.2f} | " + " | ".join(cells) + " |")
    if not args.disc:
        return 0
    print("\nBundled HDRIs, 24 px, relL2 / MRE %: rung 5 as shipped -> the mirror disc\n")
    print("| HDRI | " + " | ".join(f"rough {r:.2f}" for r in ROUGH[:4]) + " |")
    print("|---|" + "---:|" * 4)
    normals, _, _, interior = pr.probe_pixels(24)
    _, _, mu = pr.local_frames(normals)
    for path in bundled_hdris():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # negative texels of the bundled EXRs
            env, _ = hdri.prepare(path)
        lit = env_bake.bake_environment(env, cfg)
        lit_disc = env_bake.bake_environment(env, cfg_disc)
        cells = []
        for rough in ROUGH[:4]:
            ref = pr.single_scatter(env, normals, rough, F1, F1)
            a = figures(rung5(lit, normals, mu, rough), ref, interior)
            b = figures(rung5(lit_disc, normals, mu, rough, disc=True), ref, interior)
            cells.append(f"{a[0]:.1f} / {a[1]:.1f} -> {b[0]:.1f} / {b[1]:.1f}")
        name = os.path.basename(path)[:-4]
        print(f"| {name} | " + " | ".join(cells) + " |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
