"""bench nodegroup: size of the node group, and Eevee frame time against Eevee's Metallic BSDF.

Always (bpy-free), for every lookup of the quality ladder: nodes per group (sub-groups counted
once and per instance), texture taps and images per material. Unless --quick (needs bpy): the
standard probe (scene.py) rendered in Eevee with the node group (every rung) and with Eevee's
own Metallic BSDF (Physical Conductor, the same gold-like (n, k) from Gulbrandsen's mapping),
same resolution and samples, same process and HDRI (--hdri: a bundled one, default forest.exr);
first-render time (includes the shader compile) and the mean of the next renders.
"""

from __future__ import annotations

import time

import numpy as np

HDRI = "forest.exr"
SIZE = 64
RENDERS = 3
GOLD = {"Reflectivity": (0.944, 0.776, 0.373), "Edge Tint": (0.998, 0.981, 0.751)}


def _counts(graph):
    groups = graph.all_groups()

    def expand(g):
        nodes = taps = 0
        for node in g.nodes:
            if node.kind == "group":
                n, t = expand(groups[node.group])
                nodes, taps = nodes + n, taps + t
            else:
                nodes += 1
                taps += node.kind in ("teximage", "texenv")
        return nodes, taps

    return {name: (len(g.nodes), *expand(g)) for name, g in groups.items()}


def _images(graph):
    keys = set()
    for g in graph.all_groups().values():
        keys |= {n.props["image"] for n in g.nodes if "image" in n.props}
    return sorted(keys)


def _timed_renders(sc, path, n):
    from ..blender import scene

    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        scene.render(sc, path)
        out.append(time.perf_counter() - t0)
    return out


#: A rung's render whose interior pixels are off the group's numpy evaluation by more than this
#: (max relative error) is flagged: a material that failed to compile in Eevee renders no
#: sphere, and its frame time is not the group's (Eevee reports it only in the log; 6 and 8
#: lights overflowed its uniform block before blender/nodes._constant_inputs).
MATCH_RTOL = 0.02


def _render_error(path, graph, arrays, params):
    """Max relative error of the rendered probe at path against the group's numpy evaluation
    (scene.rim_free_mask's pixels, as tests/test_probe_blender.py compares)."""
    from ..blender import probe, scene
    from ..core import exr

    pixels = exr.read_exr(path)
    core = scene.rim_free_mask(SIZE)
    want = probe.numpy_color(graph, arrays, params, scene.pixel_geometry(SIZE)[0][core])[:, :3]
    return float(np.max(np.abs(pixels[core][:, :3] - want) / np.maximum(np.abs(want), 1e-6)))


def _metallic_material(params):
    import bpy

    from ..blender import compat
    from ..core.fresnel import rg_to_nk

    n, k = rg_to_nk(np.asarray(params["Reflectivity"]), np.asarray(params["Edge Tint"]))
    mat = bpy.data.materials.new("IW metallic")
    tree = compat.ensure_tree(mat)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    bsdf = tree.nodes.new("ShaderNodeBsdfMetallic")
    bsdf.fresnel_type = "PHYSICAL_CONDUCTOR"
    bsdf.inputs["IOR"].default_value = tuple(float(x) for x in n)
    bsdf.inputs["Extinction"].default_value = tuple(float(x) for x in k)
    bsdf.inputs["Roughness"].default_value = params["Roughness"]
    tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


def run(args, progress):
    import importlib

    from ..blender.specs import package

    ibl = package().imageworks_ibl
    for lookup in ibl.LOOKUPS:
        layout = ibl.default_layout()
        layout["lights"] = 3
        if lookup == "lobe":
            layout["lobe"] = ibl.default_lobe_layout(3)
        graph = ibl.build(layout, lookup=lookup)
        print(
            f"node group size (default layout, lookup {lookup}): group, own nodes, "
            "nodes when inlined, texture taps"
        )
        for name, (own, total, taps) in _counts(graph).items():
            print(f"  {name:20s} {own:5d} {total:6d} {taps:4d}")
        print(f"images per material: {len(_images(graph))}")
    if args.quick:
        return 0
    import os
    import tempfile

    import bpy

    from ..blender import probe, scene

    name = getattr(args, "hdri", None) or HDRI
    hdri = [os.path.join(scene.bundled_hdri_dir(), name)]
    env_bake = importlib.import_module("..core.env.bake", __package__)
    progress(f"baking {hdri[0]}")
    bake = env_bake.bake_environment(hdri[0])
    lit = env_bake.bake_environment(hdri[0], env_bake.EnvConfig(lights_max=probe.LIGHTS_MAX))
    progress(f"baking {hdri[0]} with rung 6's lobe levels at rough 0.3")
    lobe = env_bake.bake_environment(
        hdri[0], env_bake.EnvConfig(lights_max=probe.LIGHTS_MAX, lobe_rough=(0.3,))
    )
    params = dict(GOLD, Roughness=0.3, **{"Base Color": (0.0, 0.0, 0.0)})
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "frame.exr")
        for label in ("Metallic BSDF",) + tuple(f"IW {lk}" for lk in ibl.LOOKUPS):
            sc = scene.reset()
            if label == "Metallic BSDF":
                mat = _metallic_material(params)
            else:
                lookup = label[3:]
                src = {"lights": lit, "lobe": lobe}.get(lookup, bake)
                group, arrays, _, graph = probe.group_for_bake(src, lookup=lookup)
                mat = probe.material_with_group(group, params)
            scene.add_sphere(sc, mat)
            scene.add_camera(sc)
            scene.set_world(sc, bpy.data.images.load(hdri[0]))
            scene.configure_render(sc, SIZE, "eevee", 1)
            progress(f"{label}: first render (compiles shaders)")
            first = _timed_renders(sc, path, 1)[0]
            rest = _timed_renders(sc, path, RENDERS)
            err = None if label == "Metallic BSDF" else _render_error(path, graph, arrays, params)
            rows.append((label, first, float(np.mean(rest)), float(np.min(rest)), err))
    n_lights = int(np.count_nonzero(np.any(lit.lights[:, 4:7] > 0, axis=1)))
    print(
        f"Eevee probe {SIZE} px, 1 sample, {name} (rung 5: {lit.lights.shape[0]} light rows, "
        f"{n_lights} lit), gold-like rough 0.3 ({RENDERS} renders)"
    )
    print(f"{'material':16s} {'first s':>8s} {'mean s':>8s} {'min s':>8s} {'ratio':>6s}  render")
    for label, first, mean, best, err in rows:
        check = "" if err is None else f"  max rel {err:.1e} vs numpy"
        if err is not None and not err <= MATCH_RTOL:
            check += " NOT THE GROUP (failed to compile?): its time is not the group's"
        print(f"{label:16s} {first:8.2f} {mean:8.3f} {best:8.3f} {mean / rows[0][2]:6.2f}{check}")
    print("ratio: mean frame time / the Metallic BSDF's; first - mean ~ the shader compile")
    if any(err is not None and not err <= MATCH_RTOL for *_, err in rows):
        return 1
    return 0
