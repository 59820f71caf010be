"""Realise bpy-free node-group specs (node_groups/) as Blender shader node groups.

build(graph, images) is get-or-create by name: a group whose version stamp (custom property
STAMP_KEY, stamp_of: Graph.stamp(), the declared version + hash of the content, and
BUILDER_VERSION, how this module realises it) matches is reused, a
stale one of ours is cleared and rebuilt in place (instances keep pointing at it), and a user's
group of the same name is never touched (ours then takes Blender's next free name). Images are
(re)assigned on every call, so one realised group follows the current environment bake.
Sub-groups are built first, recursively. Nodes are placed by a small layout helper (column =
longest path from the group input), so no coordinates live in the specs.
"""

from __future__ import annotations

import bpy

from .specs import package

_spec = package()._spec
KINDS, SOCKET_TYPES, Ref = _spec.KINDS, _spec.SOCKET_TYPES, _spec.Ref

STAMP_KEY = "imageworks_ibl_stamp"
#: How this module realises a spec; part of every realised group's stamp (stamp_of), so that a
#: change here rebuilds the groups of existing .blend files. 2: unlinked inputs compiled in as
#: constants (_constant_inputs; before it, 8 lights' .IW Light sub-groups reused from an older
#: build would overflow Eevee's uniform block).
BUILDER_VERSION = 2
#: Custom property with the spec name of a group the add-on built (issue 6: a user's group of
#: the same name is never cleared; ours then lives under Blender's next free name).
SPEC_KEY = "imageworks_ibl_spec"


def stamp_of(graph):
    """The stamp a realised group of ``graph`` carries: the spec's stamp and BUILDER_VERSION."""
    return f"{graph.stamp()}+b{BUILDER_VERSION}"


def own_group(name):
    """The shader node group the add-on built for spec `name`, or None."""
    ng = bpy.data.node_groups.get(name)
    if ng is not None and ng.bl_idname == "ShaderNodeTree" and STAMP_KEY in ng:
        return ng
    return next(
        (g for g in bpy.data.node_groups if g.get(SPEC_KEY) == name and STAMP_KEY in g), None
    )


def all_nodes(ng):
    """The nodes of group `ng` and of every group nested in it (each group once): the image
    nodes of a realised group live in its sub-groups too (.IW Specular Lookup)."""
    seen, stack, out = set(), [ng], []
    while stack:
        tree = stack.pop()
        if tree is None or tree.name_full in seen:
            continue
        seen.add(tree.name_full)
        for node in tree.nodes:
            out.append(node)
            if node.type == "GROUP":
                stack.append(node.node_tree)
    return out


def _socket(sockets, ident):
    if isinstance(ident, int):
        return sockets[ident]
    for s in sockets:
        if s.identifier == ident:
            return s
    for s in sockets:
        if s.name == ident:
            return s
    raise KeyError(f"no socket {ident!r} in {[s.identifier for s in sockets]}")


def _interface(ng, graph):
    itf = ng.interface
    for out in graph.outputs:
        itf.new_socket(out.name, in_out="OUTPUT", socket_type=SOCKET_TYPES[out.kind])
        itf.items_tree[-1].description = out.description
    for s in graph.inputs:
        sock = itf.new_socket(s.name, in_out="INPUT", socket_type=SOCKET_TYPES[s.kind])
        sock.description = s.description
        if s.kind == "float" and s.subtype != "NONE":
            sock.subtype = s.subtype
        if s.default is not None:
            d = s.default
            if s.kind == "color" and not isinstance(d, (tuple, list)):
                d = (d, d, d, 1.0)
            elif s.kind == "color" and len(d) == 3:
                d = (*d, 1.0)
            sock.default_value = d
        if s.min is not None and hasattr(sock, "min_value"):
            sock.min_value = s.min
        if s.max is not None and hasattr(sock, "max_value"):
            sock.max_value = s.max
        sock.hide_value = s.hide_value


def _set_const(sock, value):
    """Set an unlinked input's value; an equal value is left alone (every set triggers a tree
    update whose cost grows with the tree: bench build)."""
    cur = sock.default_value
    if isinstance(value, (tuple, list)) or not isinstance(cur, float):
        n = len(cur)
        v = list(value) if isinstance(value, (tuple, list)) else [float(value)] * n
        want = (v + [1.0] * n)[:n]
        if [float(c) for c in cur] != [float(x) for x in want]:
            sock.default_value = want
    elif cur != float(value):
        sock.default_value = float(value)


def _set_prop(bn, key, value):
    """setattr unless the property already has the value (each set updates the tree)."""
    if getattr(bn, key) != value:
        setattr(bn, key, value)


def _depths(graph):
    depth = {}
    for node in graph.nodes:
        d = 0
        for v in node.inputs.values():
            if isinstance(v, Ref) and v.node in depth:
                d = max(d, depth[v.node] + 1)
        depth[node.id] = d
    return depth


def _constant_inputs(bn):
    """Mark every unlinked input of a node hide_value (SOCK_HIDE_VALUE), so that Eevee compiles
    its value into the shader as a constant: an input without that flag, available or not (a
    Math node's unused operands), becomes a uniform of the material's node_tree block, which
    Eevee caps at 64 KiB, and rung 5 with 4 lights was within about 1 KiB of it (5 lights:
    66752 bytes; docs/node_group.md "Eevee's uniform block"). The values are unchanged, so
    every engine renders the same; inside a group of ours nobody edits them."""
    for sock in bn.inputs:
        if not sock.is_linked and not sock.hide_value:
            sock.hide_value = True


def _fill(ng, graph, images, groups):
    nodes, links = ng.nodes, ng.links
    gin = nodes.new("NodeGroupInput")
    gout = nodes.new("NodeGroupOutput")
    depth = _depths(graph)
    cols = {}
    made = {"__in__": gin}
    for node in graph.nodes:
        bl_idname, _, _, fixed = KINDS[node.kind]
        bn = nodes.new(bl_idname)
        bn.name = node.id
        if node.label:
            bn.label = node.label
        for k, v in fixed.items():
            _set_prop(bn, k, v)
        if node.op:
            _set_prop(bn, "operation", node.op)
        for k, v in node.props.items():
            if k == "image":
                if v not in images:
                    raise KeyError(f"{graph.name}: no image for key {v!r}")
                bn.image = images[v]
            else:
                _set_prop(bn, k, v)
        if node.kind == "group":
            bn.node_tree = groups[node.group]
        d = depth[node.id] + 1
        row = cols.get(d, 0)
        cols[d] = row + 1
        bn.location = (220.0 * d, -160.0 * row)
        made[node.id] = bn
        for ident, src in node.inputs.items():
            sock = _socket(bn.inputs, ident)
            if isinstance(src, Ref):
                links.new(_socket(made[src.node].outputs, src.socket), sock)
            else:
                _set_const(sock, src)
        _constant_inputs(bn)
    gin.location = (0.0, 0.0)
    gout.location = (220.0 * (max(depth.values(), default=0) + 2), 0.0)
    for name, src in graph.links_out.items():
        target = _socket(gout.inputs, name)
        if isinstance(src, Ref):
            links.new(_socket(made[src.node].outputs, src.socket), target)
        else:
            _set_const(target, src)


def _assign_images(ng, graph, images):
    for node in graph.nodes:
        key = node.props.get("image")
        if key is not None:
            if key not in images:
                raise KeyError(f"{graph.name}: no image for key {key!r}")
            ng.nodes[node.id].image = images[key]


def build(graph, images=None):
    """Get-or-create the shader node group of `graph` (and its sub-groups); returns it."""
    images = images or {}
    groups = {}
    for name, g in graph.all_groups().items():
        stamp = stamp_of(g)
        ng = own_group(name)
        if ng is not None and ng.get(STAMP_KEY) != stamp:
            ng.nodes.clear()
            ng.interface.clear()
        if ng is None:
            ng = bpy.data.node_groups.new(name, "ShaderNodeTree")
            ng[SPEC_KEY] = name
        if ng.get(STAMP_KEY) != stamp:
            _interface(ng, g)
            _fill(ng, g, images, groups)
            ng.description = g.description
            ng[STAMP_KEY] = stamp
        else:
            _assign_images(ng, g, images)
        groups[name] = ng
    return groups[graph.name]
