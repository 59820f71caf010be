"""Each term's error of the node group, evaluated in numpy, against the exact model's terms.

    .venv/bin/python tools/term_errors.py --hdri courtyard --material plastic --rough 0.2,0.5,0.8

The node group (node_groups/imageworks_ibl.build at its default rung, one term at a time) is
interpreted by node_groups._eval on the probe's pixels with the default bake of the HDRI (rung
5's lights); the reference is probe_reference.render_exact, whose terms are the exact single
scatter, multiple scattering and diffuse. Prints relL2 / MRE (%) of the whole material and of
each term, and of the whole material with one term replaced by its exact value (which term the
error comes from). The interpreter is what tests/test_probe_blender.py checks Eevee against, so
these figures follow docs/accuracy.md's Eevee columns closely (courtyard plastic at rough 0.5,
before the grazing lobe: 4.34 / 2.21% here, 4.3 / 2.2% in Eevee), in seconds per case.

--lights splits the single scatter (split_model's numpy form of the same terms): the node
group's, then with every light's model replaced by the exact single scatter of that light's
excess radiance (probe_reference.single_scatter of lights.LightExtraction.excess, times the
light's gate), one light at a time and all at once: what the lights' model leaves and what the
residual's lookups leave; then that error split in two: the exact residual plus the lookups'
share of the lights the schedule keeps in the sharp levels plus the gated exact lights (what the
schedule leaves), and the lookups of a bake of the residual alone plus every light exact and
ungated (what the residual's lookups leave when no light stays in any level; the table is
still the one fitted with the schedule). --far-height bakes with
EnvConfig.specular_far_height (0: the sharp levels' cut tails dropped, as before prefilter's far
tails). --free-rough, --diffuse-rough, --diffuse-r and --split bake with those EnvConfig
fields, --lights-k and --wide-ratio with EnvConfig.lights_k and lights_wide_ratio; --turn
turns the HDRI about +Z (the same environment seen by other pixels of the probe).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from fractions import Fraction

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import light_shading, lookup_mix, model, node_images, split_model  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.env import bake as env_bake  # noqa: E402
from node_groups import _eval, imageworks_ibl  # noqa: E402
from tools.beyond_split_sum import prepared_hdri  # noqa: E402

#: (reflectivity, edge tint, albedo) of docs/accuracy.md's materials.
MATERIALS = {
    "gold": ((0.944, 0.776, 0.373), (0.998, 0.981, 0.751), (0.0,) * 3),
    "plastic": ((0.04,) * 3, (0.0,) * 3, (0.8, 0.3, 0.2)),
    "semiconductor": ((0.5,) * 3, (1.0,) * 3, (1.0,) * 3),
}


def term_images(bake, size, rough, material, lookup=None):
    """{term: (size, size, 3) image} of the node group evaluated in numpy, one term at a time
    (lookup: a rung of imageworks_ibl.LOOKUPS; None: the default)."""
    images, layout = node_images.node_images(bake)
    normals, rows, cols, _ = pr.probe_pixels(size)
    view = np.broadcast_to(pr.VIEW, normals.shape)
    r, g, rho = MATERIALS[material]
    inputs = {
        "Base Color": np.broadcast_to(rho, normals.shape),
        "Reflectivity": np.broadcast_to(r, normals.shape),
        "Edge Tint": np.broadcast_to(g, normals.shape),
        "Roughness": np.full(len(normals), rough),
    }
    geometry = {"Normal": normals, "Incoming": view, "Position": normals}
    out = {}
    for term in imageworks_ibl.TERMS:
        graph = imageworks_ibl.build(layout, terms=(term,), lookup=lookup)
        color = _eval.evaluate(graph, inputs, geometry, images)["Color"][:, :3]
        out[term] = pr._image(color, rows, cols, size)
    return out


def lights_split(env, bake, config, size, rough, material, single, fig):
    """Lines of the --lights split of the single scatter (module docstring); single: the exact
    single-scatter image (render_exact's part)."""
    normals, rows, cols, _ = pr.probe_pixels(size)
    view = np.broadcast_to(pr.VIEW, normals.shape)
    r, g, _ = (
        np.broadcast_to(np.asarray(c, np.float64), normals.shape) for c in MATERIALS[material]
    )
    nv = np.sum(normals * view, -1)
    mu = np.clip(nv, 0.0, 1.0)
    rr = np.full(len(mu), rough)
    table = lookup_mix.load()["residual"]
    free = split_model.free_rough_of(bake)
    arr = light_shading.as_array(bake.lights)
    gates = lookup_mix.light_gates(
        table, mu, rr, bake.specular_rough, arr[:, light_shading.FROM_LEVEL], free
    )
    _, parts = model.total_albedo(mu, rr, r, g, np.zeros_like(r), variant="improved")
    m_1, m_g = split_model.fitted_mixtures(
        bake, normals, 2 * nv[:, None] * normals - view, mu, rr, table, free
    )
    lookups = split_model.fresnel_split(m_1, m_g, r, parts["E"][:, None], parts["E_F"])
    modelled = light_shading.shade(arr, normals, view, rough, r, g, each=True)
    ext = env_bake.extract_lights(env, config)
    excess = ext.excess
    exact = [pr.single_scatter(e, normals, rough, r[0], g[0]) for e in excess]

    def image(x):
        return pr._image(x, rows, cols, size)

    node = lookups + np.einsum("pl,lpc->pc", gates, modelled)
    lines = [f"  single, as the node group: {fig(image(node), single)}"]
    for j in range(len(exact)):
        swap = node + gates[:, j, None] * (exact[j] - modelled[j])
        gate = f"gate mean {gates[:, j].mean():.2f}"
        lines.append(f"  light {j} exact ({gate}): {fig(image(swap), single)}")
    every = lookups + sum(gates[:, j, None] * exact[j] for j in range(len(exact)))
    lines.append(f"  every light exact (the lookups' error): {fig(image(every), single)}")
    # the residual's own lookups: a bake of the residual alone (no light in any level)
    alone = env_bake.bake_terms(ext.residual, dataclasses.replace(config, lights_max=0))
    a_1, a_g = split_model.fitted_mixtures(
        alone, normals, 2 * nv[:, None] * normals - view, mu, rr, table, None
    )
    residual_lookups = split_model.fresnel_split(a_1, a_g, r, parts["E"][:, None], parts["E_F"])
    exact_residual = pr.single_scatter(ext.residual, normals, rough, r[0], g[0])
    kept = lookups - residual_lookups  # the lookups' share of the lights the schedule kept
    gated = sum(gates[:, j, None] * exact[j] for j in range(len(exact)))
    lines.append(
        "  the residual exact, every light exact, the kept lights through the lookups "
        f"(the schedule's error): {fig(image(exact_residual + kept + gated), single)}"
    )
    lines.append(
        "  no light in any level, every light exact (the residual's lookups' error): "
        f"{fig(image(residual_lookups + sum(exact)), single)}"
    )
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdri", default="courtyard")
    ap.add_argument("--material", default="plastic", choices=sorted(MATERIALS))
    ap.add_argument("--rough", default="0.2,0.5,0.8")
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--lights", action="store_true", help="split the single scatter (docstring)")
    ap.add_argument("--far-height", type=int, help="EnvConfig.specular_far_height")
    ap.add_argument("--free-rough", help="EnvConfig.lights_free_rough ('off': none)")
    ap.add_argument("--diffuse-rough", help="EnvConfig.diffuse_rough, e.g. 0,1/6,1/3,1/2,2/3,5/6,1")
    ap.add_argument("--diffuse-r", help="EnvConfig.diffuse_r")
    ap.add_argument("--split", help="EnvConfig.lights_split_deg,lights_split_slots, e.g. 3,4")
    ap.add_argument("--max-lights", type=int, default=None, help="EnvConfig.lights_max")
    ap.add_argument("--lights-k", type=float, help="EnvConfig.lights_k (the lights' threshold)")
    ap.add_argument("--wide-ratio", type=float, help="EnvConfig.lights_wide_ratio")
    ap.add_argument(
        "--turn", type=float, default=0.0, help="turn the HDRI about +Z by this many degrees"
    )
    args = ap.parse_args()
    env = prepared_hdri(args.hdri, args.turn)
    extra = {} if args.far_height is None else {"specular_far_height": args.far_height}
    if args.free_rough is not None:
        extra["lights_free_rough"] = None if args.free_rough == "off" else float(args.free_rough)
    for key in ("diffuse_rough", "diffuse_r"):
        if getattr(args, key) is not None:
            extra[key] = tuple(float(Fraction(x)) for x in getattr(args, key).split(","))
    if args.lights_k is not None:
        extra["lights_k"] = args.lights_k
    if args.wide_ratio is not None:
        extra["lights_wide_ratio"] = args.wide_ratio
    if args.split is not None:
        deg, slots = args.split.split(",")
        extra["lights_split_deg"], extra["lights_split_slots"] = float(deg), int(slots)
    config = env_bake.EnvConfig(lights_max=args.max_lights or env_bake.DEFAULT_LIGHTS, **extra)
    bake = env_bake.bake_terms(env, config)
    r, g, rho = MATERIALS[args.material]

    def fig(a, b):
        with np.errstate(invalid="ignore"):
            rel, mre = 100 * np.array(pr.metrics(a, b))
        return f"{rel:.2f} / {mre:.2f}"

    for rough in (float(x) for x in args.rough.split(",")):
        ref, parts = pr.render_exact(env, args.size, rough, r, g, rho)
        got = term_images(bake, args.size, rough, args.material)
        total = sum(got.values())
        cells = [f"whole {fig(total, ref)}"]
        cells += [f"{t} {fig(got[t], parts[t])}" for t in got]
        cells += [f"exact {t}: {fig(total - got[t] + parts[t], ref)}" for t in got]
        turn = f" turned {args.turn:g} deg" if args.turn else ""
        print(f"{args.hdri}{turn} {args.material} rough {rough:g}: " + "; ".join(cells), flush=True)
        if args.lights:
            for line in lights_split(
                env, bake, config, args.size, rough, args.material, parts["single"], fig
            ):
                print(line, flush=True)


if __name__ == "__main__":
    main()
