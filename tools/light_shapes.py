"""The extracted lights' shapes, and what each light model leaves of the light's own single scatter.

    .venv/bin/python tools/light_shapes.py --hdri studio,forest,courtyard --rough 0.2,0.3

For each HDRI, the lights of rung 5's extraction (env/bake.extract_lights with EnvConfig's
defaults and bake.DEFAULT_LIGHTS lights): share of the image's luminance energy, spread (RMS
angle), RMS angles along and across the major axis (env/lights.py step 4b), and at each
roughness the relL2 (%) over the probe's sphere (docs/accuracy.md's pixels, gold) of
light_shading.shade for that light alone against the exact single scatter of its excess
radiance (probe_reference.single_scatter of LightExtraction.excess): "round" with the aspect
set to 1 (the model before the lights' shape), "shaped" with its axis and aspect (shipped).
No gates: each light is measured as if it were out of every level. Each line also gives the
roughness of the first level the bake takes the light out of (env/bake.light_from_levels of its
schedule_size: the area spread of a wider light) and, where it differs, the level its spread
alone would give (the schedule before docs/beyond_split_sum.md "Scheduling lights by their
area").

    .venv/bin/python tools/light_shapes.py --strip

prints instead the model against a synthetic light: a uniform ellipse of 4 x 0.6 degrees
(semi-axes) at the mirror direction (probe_reference.disc_light_case with aspect and angle),
relL2 (%) shaped and round at rough 0.1 / 0.2 / 0.3, mu_o 0.25 / 0.5 / 0.95, its axis at 0 / 45
/ 90 degrees to the plane of incidence, the shaped model with 4 (shipped), 8 and 16 nodes.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import light_shading  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import bake as env_bake  # noqa: E402
from addon.core.env import equirect, halos  # noqa: E402
from addon.core.env.luma import LUMA  # noqa: E402
from tools.beyond_split_sum import prepared_hdri  # noqa: E402
from tools.term_errors import MATERIALS  # noqa: E402


def model_error(lights, excess, size, rough, r=(1.0, 1.0, 1.0), g=(1.0, 1.0, 1.0)):
    """relL2 over the size px probe of the light model (light_shading.shade, no gates) of
    ``lights`` (a lights array) against the exact single scatter of the excess radiance (H, W,
    3) it models; r, g: Gulbrandsen's reflectivity and edge tint (default F = 1)."""
    normals, rows, cols, _ = pr.probe_pixels(size)
    view = np.broadcast_to(pr.VIEW, normals.shape)
    exact = pr._image(pr.single_scatter(excess, normals, rough, r, g), rows, cols, size)
    got = light_shading.shade(lights, normals, view, rough, r, g)
    return pr.metrics(pr._image(got, rows, cols, size), exact)[0]


def shape_errors(light_row, excess, size, rough, material="gold"):
    """(round, shaped) relL2 of one light's model (a lights-array row) against the exact single
    scatter of its excess radiance (H, W, 3)."""
    r, g, _ = MATERIALS[material]
    normals, rows, cols, _ = pr.probe_pixels(size)
    view = np.broadcast_to(pr.VIEW, normals.shape)
    exact = pr._image(pr.single_scatter(excess, normals, rough, r, g), rows, cols, size)
    shaped_row = light_shading.as_array(light_row)
    round_row = shaped_row.copy()
    round_row[0, light_shading.ASPECT] = 1.0
    out = []
    for row in (round_row, shaped_row):
        got = light_shading.shade(row, normals, view, rough, r, g)
        out.append(pr.metrics(pr._image(got, rows, cols, size), exact)[0])
    return out


def first_rough(spreads, sizes, level_rough, config):
    """The roughness of each light's first level out (light_from_levels; "never": none)."""
    m = env_bake.light_from_levels(spreads, level_rough, config, sizes=sizes)
    return [f"{level_rough[i]:g}" if i < len(level_rough) else "never" for i in m]


def strip_errors(mu_o, rough, angle_deg, nodes=light_shading.ELLIPSE_NODES):
    """(shaped, round) relL2 of shade against the exact single scatter of the 4 x 0.6 degree
    uniform ellipse (F = 1)."""
    n, v, ref, row = pr.disc_light_case(mu_o, rough, rho_deg=4.0, aspect=0.15, angle_deg=angle_deg)
    round_row = row.copy()
    round_row[0, light_shading.ASPECT] = 1.0
    out = []
    for r in (row, round_row):
        got = light_shading.shade(r, n, v, rough, np.ones(3), np.ones(3), ellipse_nodes=nodes)
        out.append(np.linalg.norm(got[:, 0] - ref) / np.linalg.norm(ref))
    return out


def print_strip():
    for rough in (0.1, 0.2, 0.3):
        for mu_o in (0.25, 0.5, 0.95):
            for angle in (0.0, 45.0, 90.0):
                cells = []
                for nodes in (light_shading.ELLIPSE_NODES, 8, 16):
                    shaped, rnd = strip_errors(mu_o, rough, angle, nodes)
                    cells.append(f"shaped ({nodes} nodes) {100 * shaped:.2f}")
                print(
                    f"rough {rough:g}, mu_o {mu_o:g}, axis {angle:g} deg: "
                    + ", ".join(cells)
                    + f", round {100 * rnd:.2f}",
                    flush=True,
                )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdri", default="studio,forest,courtyard")
    ap.add_argument("--rough", default="0.2,0.3")
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--strip", action="store_true", help="the synthetic strip (docstring)")
    ap.add_argument("--turn", type=float, default=0.0, help="turn the HDRIs about +Z (degrees)")
    ap.add_argument(
        "--halo-kurtosis",
        type=float,
        default=None,
        help="EnvConfig.lights_halo_kurtosis (0: whole lights; env/halos.py)",
    )
    args = ap.parse_args()
    if args.strip:
        print_strip()
        return
    roughs = [float(x) for x in args.rough.split(",")]
    config = env_bake.EnvConfig(lights_max=env_bake.DEFAULT_LIGHTS)
    if args.halo_kurtosis is not None:
        config = dataclasses.replace(config, lights_halo_kurtosis=args.halo_kurtosis)
    for name in args.hdri.split(","):
        env = prepared_hdri(name, args.turn)
        ext = env_bake.extract_lights(env, config)
        om, dirs = equirect.solid_angles(*env.shape[:2]), equirect.directions(*env.shape[:2])
        arr = light_shading.lights_array(ext.lights, len(ext.lights))
        level_rough = [lv[0] for lv in env_bake.levels_of(env, config)]
        spreads = [env_bake.scheduled_light(li).spread for li in ext.lights]
        sizes = [env_bake.schedule_size(li, config) for li in ext.lights]
        scheduled = first_rough(spreads, sizes, level_rough, config)
        by_spread = first_rough(spreads, spreads, level_rough, config)
        for j, light in enumerate(ext.lights):
            along = light.spread / np.sqrt(1.0 + light.aspect**2)
            cells = []
            for rough in roughs:
                rnd, shaped = shape_errors(arr[j], ext.excess[j], args.size, rough)
                cells.append(f"rough {rough:g}: round {100 * rnd:.1f}, shaped {100 * shaped:.1f}")
            moved = "" if scheduled[j] == by_spread[j] else f" (by its spread: {by_spread[j]})"
            kurt = halos.whitened_profile(light, ext.excess[j], om, dirs)[0]
            w = (np.asarray(ext.excess[j], np.float64) @ LUMA) * om
            angle = np.degrees(np.arccos(np.clip(dirs @ light.direction, -1.0, 1.0)))[w > 0]
            order = np.argsort(angle)
            cum = np.cumsum(w[w > 0][order]) / w.sum()
            quant = [angle[order][np.searchsorted(cum, q)] for q in (0.25, 0.5, 0.75, 0.9)]
            print(
                f"{name} light {j}: energy {light.luminance_power / ext.total_energy:.3f}, "
                f"spread {np.degrees(light.spread):.2f} deg, RMS {np.degrees(along):.2f} x "
                f"{np.degrees(light.aspect * along):.2f} deg, area spread "
                f"{np.degrees(light.area_spread):.2f} deg, out of the levels from rough "
                f"{scheduled[j]}{moved}; whitened kurtosis {kurt:.2f}, power within "
                + " / ".join(f"{q:.2f}" for q in quant)
                + " deg at 25 / 50 / 75 / 90%; "
                + "; ".join(cells),
                flush=True,
            )


if __name__ == "__main__":
    main()
