"""Blender tier, no renders: the builder realises specs faithfully (get-or-create, stamps)."""

import numpy as np
import pytest

pytestmark = pytest.mark.blender


@pytest.fixture()
def fresh():
    from addon.blender import scene

    scene.reset()
    yield


def _images():
    from test_node_groups import make_bake

    from addon.blender import images as bl_images
    from addon.core import node_images

    arrays, layout = node_images.node_images(make_bake())
    return bl_images.images_from_arrays(arrays), arrays, layout


def test_kinds_table_matches_live_sockets(fresh):
    import bpy

    from node_groups import _spec

    nt = bpy.data.node_groups.new("kinds", "ShaderNodeTree")
    for kind, (idname, ins, outs, fixed) in _spec.KINDS.items():
        if kind == "group":
            continue
        node = nt.nodes.new(idname)
        for k, v in fixed.items():
            setattr(node, k, v)
        idents_in = {s.identifier for s in node.inputs}
        idents_out = {s.identifier for s in node.outputs}
        assert set(ins) <= idents_in, (kind, set(ins) - idents_in)
        assert set(outs) <= idents_out, (kind, set(outs) - idents_out)


def test_get_or_create_and_rebuild_when_stale(fresh):
    import bpy

    from addon.blender import nodes
    from node_groups import imageworks_ibl

    images, _, layout = _images()
    graph = imageworks_ibl.build(layout)
    ng = nodes.build(graph, images)
    assert ng[nodes.STAMP_KEY] == nodes.stamp_of(graph)
    marker = ng.nodes.new("NodeFrame")
    marker.name = "user frame"
    again = nodes.build(graph, images)
    assert again == ng and "user frame" in again.nodes  # fresh: reused as is
    n_groups = len(bpy.data.node_groups)
    stale = imageworks_ibl.build(layout, variant="conventional")
    rebuilt = nodes.build(stale, images)
    assert rebuilt == ng and "user frame" not in rebuilt.nodes  # stale: rebuilt in place
    assert rebuilt[nodes.STAMP_KEY] == nodes.stamp_of(stale)
    assert len(bpy.data.node_groups) == n_groups


def test_constants_are_compiled_in_and_older_builds_are_rebuilt(fresh):
    """Every unlinked input inside a realised group is hide_value, which Eevee compiles as a
    constant rather than a uniform of its 64 KiB block (nodes._constant_inputs; docs/node_group.md
    "Eevee's uniform block"); a group stamped by the builder before (the spec's stamp alone) is
    rebuilt, its sub-groups too."""
    from addon.blender import nodes
    from node_groups import imageworks_ibl

    images, _, layout = _images()
    graph = imageworks_ibl.build(layout)
    ng = nodes.build(graph, images)
    groups = [ng] + [n.node_tree for n in nodes.all_nodes(ng) if n.type == "GROUP"]
    loose = [
        (g.name, n.name, s.identifier)
        for g in groups
        for n in g.nodes
        if n.type not in ("GROUP_INPUT", "GROUP_OUTPUT", "GROUP")
        for s in n.inputs
        if not s.is_linked and not s.hide_value
    ]
    # A group node's inputs follow its sub-group's interface (hide_value is not kept per
    # instance), so those few stay uniforms.
    assert not loose, loose[:5]
    sub = next(g for g in groups if g.name.startswith(".IW Channel"))
    sub[nodes.STAMP_KEY] = imageworks_ibl.build(layout).all_groups()[sub.name].stamp()
    sub.nodes.new("NodeFrame").name = "user frame"
    nodes.build(graph, images)
    assert "user frame" not in sub.nodes  # rebuilt
    assert sub[nodes.STAMP_KEY].endswith(f"+b{nodes.BUILDER_VERSION}")


def test_realised_interface(fresh):
    from addon.blender import nodes
    from node_groups import imageworks_ibl

    images, _, layout = _images()
    graph = imageworks_ibl.build(layout)
    ng = nodes.build(graph, images)
    items = {i.name: i for i in ng.interface.items_tree if i.item_type == "SOCKET"}
    for s in graph.inputs + graph.outputs:
        assert items[s.name].description == s.description
    rough = items["Roughness"]
    assert rough.subtype == "FACTOR" and rough.min_value == 0.0 and rough.max_value == 1.0
    assert tuple(items["Reflectivity"].default_value)[:3] == pytest.approx((0.944, 0.776, 0.373))
    assert items["Normal"].hide_value
    assert items["Shader"].socket_type == "NodeSocketShader"


def test_images_are_float_non_color_full_precision(fresh):
    images, arrays, _ = _images()
    from addon.blender.images import read_pixels

    for key, im in images.items():
        assert im.colorspace_settings.name == "Non-Color", key
        assert not im.use_half_precision, key
        assert im.packed_file is not None, key
        np.testing.assert_array_equal(read_pixels(im), arrays[key].astype(np.float32))


def test_missing_image_is_a_clear_error(fresh):
    from addon.blender import nodes
    from node_groups import imageworks_ibl

    with pytest.raises(KeyError, match="no image for key"):
        nodes.build(imageworks_ibl.build(), {})
