"""bench build: time to realise the Imageworks IBL node group in Blender, per rung.

An artist waits for this on every bake whose layout changes (another light count, table shape
or level set): nodes.build clears and refills the stale groups. Blender updates a node tree on
every node, link and value set, at a cost that grows with the tree, so the time goes as the
sum over the trees of (nodes)^2: the rungs' repeated lookups live in sub-groups.

For each rung (default layout, 3 lights, placeholder 4 x 4 images): nodes per tree; the first
build in an empty file; a rebuild after the layout changed (2 lights for rung 5, one more
specular level otherwise), which rebuilds the groups whose content changed. Best of REPEATS.
"""

from __future__ import annotations

import time

REPEATS = 2


def _images(graph, bpy):
    """A 4 x 4 placeholder image for every image key of the graph and its sub-groups."""
    from ._bench_nodegroup import _images as image_keys

    return {k: bpy.data.images.new(k, 4, 4, float_buffer=True) for k in image_keys(graph)}


def _changed(layout, lookup):
    lay = dict(layout)
    if lookup in ("lights", "lobe"):
        lay["lights"] = 2
        if lookup == "lobe":
            lay["lobe"] = dict(
                lay["lobe"], rows=[dict(r, gates=[1.0] * 2) for r in lay["lobe"]["rows"]]
            )
    else:
        rough = list(lay["specular_rough"])
        lay["specular_rough"] = sorted(rough + [0.35])
    return lay


def run(args, progress):
    import bpy

    from ..blender import nodes
    from ..blender.specs import package

    ibl = package().imageworks_ibl
    rows = []
    for lookup in ibl.LOOKUPS:
        layout = ibl.default_layout()
        layout["lights"] = 3
        if lookup == "lobe":
            layout["lobe"] = ibl.default_lobe_layout(3)
        graph = ibl.build(layout, lookup=lookup)
        changed = ibl.build(_changed(layout, lookup), lookup=lookup)
        first, again = [], []
        for _ in range(1 if args.quick else REPEATS):
            bpy.ops.wm.read_homefile(use_empty=True)
            images = _images(changed, bpy)
            progress(f"{lookup}: building")
            t0 = time.perf_counter()
            nodes.build(graph, images)
            first.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            nodes.build(changed, images)
            again.append(time.perf_counter() - t0)
        sizes = {name: len(g.nodes) for name, g in graph.all_groups().items()}
        rows.append((lookup, sizes, min(first), min(again)))
    print("node group build (nodes.build), default layout with 3 lights, best of", REPEATS)
    head = ("trees", 5), ("nodes", 6), ("largest", 8), ("first s", 8), ("rebuild s", 9)
    print(f"{'lookup':12s} " + " ".join(f"{h:>{w}s}" for h, w in head))
    for lookup, sizes, first, again in rows:
        print(
            f"{lookup:12s} {len(sizes):5d} {sum(sizes.values()):6d} {max(sizes.values()):8d} "
            f"{first:8.2f} {again:9.2f}"
        )
    print("nodes: in all trees, each sub-group once; largest: the biggest tree's nodes")
    print("rebuild: after the layout changed (rung 5: 2 lights; others: one more level)")
    return 0
