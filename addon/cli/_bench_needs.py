"""bench needs: what baking only what the scene needs saves (addon.core.scene_needs).

For a few typical scenes (lists of material inputs) on forest.exr: the plan, the bake seconds
(best of 5 runs, --quick: 1; CPU and wall seconds) and the bytes of the baked terms as float32
RGB arrays (EnvBake) and as stored: the float32 RGBA Blender images the world bake creates
(scene_needs.node_arrays: specular atlas + directory, M atlas, Q atlas when Q is baked),
against the full bake.

Then the node group those bakes connect (issue 5: "a material's node tree leaves out branches
it does not need"): for the all-metal scene (no diffuse term), the group with the Q branch (as
before: full group + a zero one-tile Q stand-in) and without it (specs.imageworks_graph on the
layout without Q): nodes (the group's own, and inlined with its sub-groups), texture taps,
images and stored bytes. Unless --quick (needs bpy): the probe sphere (scene.py) with a
gold-like metal (albedo 0) rendered by each group, Eevee and Cycles, same process: the first
render (Eevee: includes the shader compile; after a warm-up render with a plain material, so
the engine's one-time start is charged to neither), the median of the next renders, and the
largest pixel difference between the two groups (IWIBL_BENCH_REVERSE=1 measures them in the
other order).
"""

from __future__ import annotations

import glob
import os
import statistics
import time

from ..core import scene_needs as sn
from ..core.env import bake, hdri

M = sn.MaterialParams
#: scene name -> material inputs (gold/iron-like metals: albedo 0; a plastic: r 0.04, g 0).
SCENES = {
    "full (no Imageworks material)": [],
    "plastic + gold, rough 0.2-0.6": [
        M("plastic", (0.5, 0.1, 0.1), (0.04,) * 3, (0.0,) * 3, 0.2),
        M("gold", (0, 0, 0), (1.0, 0.78, 0.34), (0.98, 0.86, 0.58), 0.6),
    ],
    "all metal, rough 0-1": [
        M("gold", (0, 0, 0), (1.0, 0.78, 0.34), (0.98, 0.86, 0.58), 0.0),
        M("iron", (0, 0, 0), (0.53, 0.51, 0.50), (0.70, 0.70, 0.70), 1.0),
    ],
    "all metal, rough 0.5-0.7": [
        M("gold", (0, 0, 0), (1.0, 0.78, 0.34), (0.98, 0.86, 0.58), 0.5),
        M("iron", (0, 0, 0), (0.53, 0.51, 0.50), (0.70, 0.70, 0.70), 0.7),
    ],
    "one plastic, rough 0.3": [M("plastic", (0.8,) * 3, (0.04,) * 3, (0.0,) * 3, 0.3)],
}


def _forest():
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    pat = os.path.join(root, ".venv/lib/python3*/site-packages/bpy/*/datafiles/studiolights/world")
    hits = sorted(glob.glob(os.path.join(pat, "forest.exr")))
    if not hits:
        raise FileNotFoundError("forest.exr not found (bpy's studio lights); install bpy in .venv")
    return hits[0]


def _blender_bytes(result):
    """Bytes of the float32 RGBA Blender images the world bake stores (node_arrays)."""
    arrays, _, _ = sn.node_arrays(result)
    return sum(a.nbytes for a in arrays.values())


#: The all-metal scene measured for the node group, and the material rendered with it.
GROUP_SCENE = "all metal, rough 0.5-0.7"
PROBE = {
    "Base Color": (0.0, 0.0, 0.0),
    "Reflectivity": (1.0, 0.78, 0.34),
    "Edge Tint": (0.98, 0.86, 0.58),
    "Roughness": 0.6,
}
PROBE_SIZE = 128
RENDERS = 5


def _groups(result):
    """{label: (graph, env arrays)} of the group with and without the Q branch for a bake."""
    from ..blender import specs
    from ..core import node_images

    _, shapes = node_images.lut_images()
    out = {}
    for label, stand_in in (("with Q branch", True), ("without", False)):
        arrays, layout, _ = sn.node_arrays(result, q_stand_in=stand_in)
        out[label] = (specs.imageworks_graph({**layout, "lut": shapes}), arrays)
    return out


def _sizes(graph):
    """(own nodes, nodes with the sub-groups inlined, texture taps, image keys) of a graph."""
    from ._bench_nodegroup import _counts, _images

    own, inlined, taps = _counts(graph)[graph.name]
    return own, inlined, taps, _images(graph)


def _group_sizes(groups):
    print(f"\nnode group for {GROUP_SCENE!r} (no diffuse term):")
    print(
        f"{'group':14s} {'own nodes':>9s} {'inlined':>8s} {'tex taps':>8s} {'images':>6s} "
        f"{'env bytes':>10s}  env images"
    )
    sizes = {}
    for label, (graph, arrays) in groups.items():
        own, inlined, taps, keys = _sizes(graph)
        nbytes = sum(a.nbytes for a in arrays.values())
        sizes[label] = (own, inlined, taps, len(keys), nbytes)
        env = ", ".join(k for k in keys if k.startswith("env:"))
        print(f"{label:14s} {own:9d} {inlined:8d} {taps:8d} {len(keys):6d} {nbytes:10d}  {env}")
    (o0, i0, t0, k0, b0), (o1, i1, t1, k1, b1) = sizes.values()
    print(
        f"{'saved':14s} {o0 - o1:9d} {i0 - i1:8d} {t0 - t1:8d} {k0 - k1:6d} {b0 - b1:10d}  "
        f"({1 - i1 / i0:.1%} of the inlined nodes, {b0 - b1} bytes = {(b0 - b1) / 2**10:.0f} KiB)"
    )


def _renders(groups, hdri, progress):
    """Eevee and Cycles: (engine, label, first s, median s, pixels) per group."""
    import os
    import tempfile

    os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")  # time the compile every run
    import bpy

    from ..blender import images as bl_images
    from ..blender import nodes, probe, scene
    from ..core import exr, node_images

    luts, _ = node_images.lut_images()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "frame.exr")
        for engine in ("eevee", "cycles"):
            _warm_up(engine, hdri, path, progress)
            order = list(groups.items())
            if os.environ.get("IWIBL_BENCH_REVERSE"):  # to check the order does not matter
                order.reverse()
            for label, (graph, arrays) in order:
                sc = scene.reset()
                imgs = bl_images.images_from_arrays({**luts, **arrays})
                mat = probe.material_with_group(nodes.build(graph, imgs), PROBE)
                scene.add_sphere(sc, mat)
                scene.add_camera(sc)
                scene.set_world(sc, bpy.data.images.load(hdri))
                scene.configure_render(sc, PROBE_SIZE, engine, 1)
                progress(f"{engine}, group {label}: first render")
                times = []
                for _ in range(1 + RENDERS):
                    t0 = time.perf_counter()
                    scene.render(sc, path)
                    times.append(time.perf_counter() - t0)
                pixels = exr.read_exr(path)
                rows.append((engine, label, times[0], statistics.median(times[1:]), pixels))
    return rows


def _warm_up(engine, hdri, path, progress):
    """One render of the probe with a plain Principled material: the engine's one-time start
    (Eevee's own shaders, the world) is then not charged to the first group measured."""
    import bpy

    from ..blender import scene

    sc = scene.reset()
    scene.add_sphere(sc, bpy.data.materials.new("IW warm-up"))
    scene.add_camera(sc)
    scene.set_world(sc, bpy.data.images.load(hdri))
    scene.configure_render(sc, PROBE_SIZE, engine, 1)
    progress(f"{engine}: warm-up render")
    scene.render(sc, path)


def _print_renders(rows):
    print(
        f"\nprobe sphere {PROBE_SIZE} px, 1 sample, gold-like metal (albedo 0) rough "
        f"{PROBE['Roughness']}; first render (Eevee: with the shader compile), median of the next "
        f"{RENDERS}; wall seconds on a shared machine"
    )
    print(f"{'engine':7s} {'group':14s} {'first s':>8s} {'median s':>8s}")
    by_engine = {}
    for engine, label, first, mean, px in rows:
        print(f"{engine:7s} {label:14s} {first:8.2f} {mean:8.3f}")
        by_engine.setdefault(engine, {})[label] = (first, mean, px)
    for engine, got in by_engine.items():
        (f0, m0, p0), (f1, m1, p1) = got["with Q branch"], got["without"]
        diff = float(abs(p0.astype("float64") - p1).max())
        top = float(abs(p0).max())
        print(
            f"{engine:7s} saved: first {f0 - f1:+.2f} s ({1 - f1 / f0:.0%}), next {m0 - m1:+.3f} s "
            f"({1 - m1 / m0:.0%}); max |pixel difference| {diff:.2e} (pixels up to {top:.3g})"
        )


def run(args, progress):
    path = _forest()
    image, _ = hdri.prepare(path, bake.EnvConfig().max_width)
    repeat = 1 if args.quick else 5
    rows, full, results = [], None, {}
    for name, mats in SCENES.items():
        plan = sn.plan_bake(mats)
        cfg = plan.config()
        progress(f"{name}: {plan.summary()}")
        best = wall = float("inf")
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            result = bake.bake_terms(image, cfg)
            best = min(best, time.process_time() - c0)
            wall = min(wall, time.perf_counter() - t0)
        row = (
            name,
            best,
            wall,
            result.nbytes(),
            _blender_bytes(result),
            len(result.images()),
            plan,
        )
        rows.append(row)
        results[name] = result
        full = full or row
    print(
        f"forest.exr ({image.shape[1]}x{image.shape[0]} working), best of {repeat} runs; "
        "CPU seconds of this process (steadier than wall time on a shared machine) and wall"
    )
    print(
        f"{'scene':34s} {'images':>6s} {'CPU s':>8s} {'saved s':>8s} {'wall s':>7s} "
        f"{'RGB MiB':>8s} {'stored MiB':>10s} {'saved':>6s}  plan"
    )
    for name, t, wall, nb, rgba, n, plan in rows:
        saved_t = full[1] - t
        saved_b = 1.0 - rgba / full[4]
        print(
            f"{name:34s} {n:6d} {t:8.3f} {saved_t:8.3f} {wall:7.3f} {nb / 2**20:8.2f} "
            f"{rgba / 2**20:10.2f} {saved_b:6.1%}  {plan.summary()}"
        )
    groups = _groups(results[GROUP_SCENE])
    _group_sizes(groups)
    if not args.quick:
        _print_renders(_renders(groups, path, progress))
    return 0
