"""Import the bpy-free node-group specs (node_groups/ beside addon/), in Blender and outside it.

Inside Blender the extension is the package bl_ext.<repo>.imageworks_ibl, so the specs are its
sub-package `node_groups` (three dots up from here). From the command line and in tests,
`addon` is the top-level package and the repository root holds node_groups/.
"""

from __future__ import annotations

import os
import sys


def package():
    """The node_groups package."""
    try:
        from ... import node_groups  # type: ignore[attr-defined]
    except ImportError:  # "attempted relative import beyond top-level package"
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        if root not in sys.path:
            sys.path.insert(0, root)
        import node_groups
    return node_groups


#: Terms of the Imageworks IBL group (node_groups/imageworks_ibl.py TERMS), in its order.
ALL_TERMS = ("single", "multiple", "diffuse")
#: Diffuse layout handed to the builder when a bake has no Q: the builder always lays out a Q
#: branch, which prune() then removes (none of these numbers reaches the realised group).
_NO_Q = {
    "width": 1,
    "height": 1,
    "n_rough": 1,
    "n_r": 1,
    "rough0": 0.0,
    "rough_step": 1.0,
    "r0": 0.0,
    "r_step": 1.0,
}


def layout_terms(layout):
    """The terms a bake layout provides images for (issue 5).

    layout["terms"] when present (written by scene_needs.node_arrays); else an older layout's
    "diffuse_baked" flag (False: its env:Q was a zero stand-in, so the diffuse term is absent).
    """
    terms = layout.get("terms")
    if terms is None:
        has_q = layout.get("diffuse_baked", True) and layout.get("diffuse") is not None
        terms = ALL_TERMS if has_q else ALL_TERMS[:2]
    terms = tuple(t for t in ALL_TERMS if t in terms)
    if "diffuse" in terms and not layout.get("diffuse"):
        raise ValueError("layout lists the diffuse term but has no 'diffuse' grid")
    if not terms:
        raise ValueError(f"layout has no known term: {layout.get('terms')!r}")
    return terms


def prune(graph):
    """A copy of `graph` without the nodes no output depends on (dead code), sub-groups kept
    only where an instance remains. The builder's `terms` drops a lobe from the sum but still
    lays out its nodes (imageworks_ibl.build); this leaves them out of the realised group.
    A graph without dead nodes comes back equal (same nodes, same stamp)."""
    import copy

    Ref = package()._spec.Ref
    by_id = {n.id: n for n in graph.nodes}
    live = set()
    stack = [v.node for v in graph.links_out.values() if isinstance(v, Ref)]
    while stack:
        nid = stack.pop()
        if nid in live or nid not in by_id:
            continue
        live.add(nid)
        stack.extend(v.node for v in by_id[nid].inputs.values() if isinstance(v, Ref))
    if len(live) == len(graph.nodes):
        return graph
    out = copy.copy(graph)
    out.nodes = [n for n in graph.nodes if n.id in live]
    used = {n.group for n in out.nodes if n.kind == "group"}
    out.subgroups = {k: g for k, g in graph.subgroups.items() if k in used}
    return out


def imageworks_graph(layout, variant="improved"):
    """The `Imageworks IBL` spec for a world bake's layout (with "lut" shapes): only the terms
    the layout has images for (layout_terms), the others' branches pruned. A bake without the
    diffuse term gives a group with no Q lookup and no env:Q image node. The quality rung is
    layout["lookup"] (bake_world stores the world's choice; older layouts: the default)."""
    terms = layout_terms(layout)
    lay = dict(layout)
    if "diffuse" not in terms:
        lay["diffuse"] = dict(_NO_Q)
    ibl = package().imageworks_ibl
    return prune(ibl.build(lay, variant=variant, terms=terms, lookup=group_lookup(lay)))


def group_lookup(layout):
    """The quality rung a world's group is built with: layout["lookup"] (the world's Quality;
    older layouts: the default), except that rung 5 on a bake without lights has nothing to
    shade and falls back to the default rung the layout supports (imageworks_ibl.resolve_lookup),
    and rung 6 on a bake without lobe levels (no Imageworks material when it was baked) falls
    back the same way."""
    lookup = layout.get("lookup")
    if lookup == "lights" and not layout.get("lights"):
        lookup = None
    if lookup == "lobe" and not layout.get("lobe"):
        lookup = None
    return package().imageworks_ibl.resolve_lookup(lookup, layout)
