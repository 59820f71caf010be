"""The `Imageworks IBL` node group for a world bake: tables as tagged images, safe rebuilds.

``connect(layout, env_images)`` realises node_groups/imageworks_ibl.py through
addon/blender/nodes.py (get-or-create by name, version stamp) with the bake's images and the
shipped tables (``table_images``: tagged, packed "IWIBL lut ..." images, owner TABLES_OWNER,
reused while their data is unchanged).

Issue 5: the group leaves out the branches the bake has no images for (specs.imageworks_graph:
an all-metal bake has no Q, so the group has no diffuse branch).

Data safety (issue 6): nodes.build clears and refills a stale group in place, recreating its
interface, which resets the input values of every material's Group node and drops their links
(measured: Roughness 0.77 -> 0.0, the Shader link gone). ``connect`` snapshots those instances
first and restores values and links by socket name; and it never touches a group without the
add-on's stamp.
"""

from __future__ import annotations

import bpy

from ..core import exr
from . import datablocks


class NodeGroupError(RuntimeError):
    """The node group could not be built without touching a datablock the add-on does not own."""


#: Owner tag of the shared table images (the LUTs every world's bake uses).
TABLES_OWNER = "imageworks_ibl:tables"


def table_images():
    """{key: image} of the shipped tables (lut:*), created once, tagged, packed; reused while
    their data is unchanged (sha256 in the tag). Returns (images, shapes)."""
    from ..core import node_images

    arrays, shapes = node_images.lut_images()
    have = {
        datablocks.tag_of(im)["role"]: im for im in datablocks.owned(bpy.data.images, TABLES_OWNER)
    }
    out = {}
    for key, arr in arrays.items():
        sha = exr.array_sha256(arr)
        im = have.get(key)
        if im is not None and datablocks.tag_of(im).get("sha256") == sha:
            out[key] = im
            continue
        tag = {"owner": TABLES_OWNER, "role": key, "sha256": sha}
        new = datablocks.new_float_image(f"{datablocks.PREFIX}tmp {key}", arr, tag, pack=True)
        name = datablocks.free_name(
            bpy.data.images, datablocks.PREFIX + key.replace(":", " "), TABLES_OWNER
        )
        if im is not None:
            im.user_remap(new)
            bpy.data.images.remove(im)
        new.name = datablocks.free_name(bpy.data.images, name, TABLES_OWNER)
        out[key] = new
    return out, shapes


def _copy_value(v):
    return float(v) if isinstance(v, (int, float)) else tuple(v)


def _instances(group):
    """Snapshot of every local Group node using `group`: input values and links, by name."""
    trees = [m.node_tree for m in bpy.data.materials if m.library is None]
    trees += [w.node_tree for w in bpy.data.worlds if w.library is None]
    trees += [g for g in bpy.data.node_groups if g.library is None and g != group]
    snap = []
    for tree in trees:
        if tree is None:
            continue
        for node in tree.nodes:
            if node.bl_idname != "ShaderNodeGroup" or node.node_tree != group:
                continue
            values = {
                s.name: _copy_value(s.default_value)
                for s in node.inputs
                if hasattr(s, "default_value")
            }
            links_in = [
                (lk.from_node.name, lk.from_socket.identifier, s.name)
                for s in node.inputs
                for lk in s.links
            ]
            links_out = [
                (s.name, lk.to_node.name, lk.to_socket.identifier)
                for s in node.outputs
                for lk in s.links
            ]
            snap.append((tree, node.name, values, links_in, links_out))
    return snap


def _by_identifier(sockets, ident):
    return next((s for s in sockets if s.identifier == ident), None)


def _restore(snap):
    """Put the snapshot's values and links back (sockets matched by name)."""
    for tree, name, values, links_in, links_out in snap:
        node = tree.nodes.get(name)
        if node is None:
            continue
        for sname, v in values.items():
            sock = node.inputs.get(sname)
            if sock is not None and hasattr(sock, "default_value"):
                try:
                    sock.default_value = v
                except (TypeError, ValueError):
                    pass  # the socket changed type: keep the group's default
        for from_node, from_id, sname in links_in:
            src = tree.nodes.get(from_node)
            dst = node.inputs.get(sname)
            sock = _by_identifier(src.outputs, from_id) if src is not None else None
            if sock is not None and dst is not None and not dst.is_linked:
                tree.links.new(sock, dst)
        for sname, to_node, to_id in links_out:
            dst_node = tree.nodes.get(to_node)
            src = node.outputs.get(sname)
            dst = _by_identifier(dst_node.inputs, to_id) if dst_node is not None else None
            if src is not None and dst is not None and not dst.is_linked:
                tree.links.new(src, dst)


def connect(layout, env_images):
    """Build or re-point the `Imageworks IBL` node group for one bake; returns the group.

    layout: the bake's layout (scene_needs.node_arrays); env_images: {key: image} of the bake.
    The group holds only the terms the layout has images for (specs.imageworks_graph): a bake
    without the diffuse term gives a group without the Q branch (no env:Q image node); its
    interface is the same, so a rebuild with another set of terms keeps every instance's
    values and links like any other rebuild.
    If the layout matches the group's stamp, only its images are re-pointed. If it changed
    (another plan), the builder rebuilds the group in place, which recreates its interface:
    the input values and links of every Group node using it are saved first and put back by
    socket name. A group or sub-group of the same name without this add-on's stamp (a user's
    own, or a linked one) is never touched: NodeGroupError says so.
    """
    from . import nodes, specs

    layout = dict(layout)
    luts, shapes = table_images()
    layout["lut"] = shapes
    graph = specs.imageworks_graph(layout)
    for name in graph.all_groups():
        ng = bpy.data.node_groups.get(name)
        if ng is not None and (ng.library is not None or ng.get(nodes.STAMP_KEY) is None):
            raise NodeGroupError(
                f"node group {name!r} was not built by this add-on; it was left untouched "
                "(rename or delete it to let the bake build its own)"
            )
    main = bpy.data.node_groups.get(graph.name)
    snap = []
    if main is not None and main.get(nodes.STAMP_KEY) != nodes.stamp_of(graph):
        snap = _instances(main)
    group = nodes.build(graph, {**luts, **env_images})
    group.use_fake_user = True  # saved with the .blend even before a material uses it
    if snap:
        _restore(snap)
    return group
