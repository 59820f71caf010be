"""Issue 5, the material's side (bpy-free): the node group a world bake connects holds only the
terms the bake has images for. An all-metal scene bakes no Q, so its group has no diffuse
branch and no env:Q image node, and still computes what the full group computes for a metal.
When a material later needs what the bake left out, `scene_needs.uncovered` says so.
"""

import numpy as np
import pytest

from addon.blender import specs
from addon.core import node_images
from addon.core import scene_needs as sn
from addon.core.env import bake
from addon.core.quadrature import seeded_rng
from node_groups import _eval, imageworks_ibl
from tests.test_scene_needs import GOLD, PLASTIC, SMALL, M


def _env():
    rng = np.random.default_rng(11)
    img = rng.uniform(0.05, 2.0, (32, 64, 3)).astype(np.float32)
    img[5, 40] = 30.0
    return img


@pytest.fixture(scope="module")
def bakes():
    """(full bake, all-metal bake of rough 0.3..0.6, lut arrays, lut shapes)."""
    env = _env()
    full = bake.bake_environment(env, SMALL)
    metals = [M("gold", roughness=0.3, **GOLD), M("iron", roughness=0.6, **GOLD)]
    metal = bake.bake_environment(env, sn.plan_bake(metals, SMALL).config(SMALL))
    luts, shapes = node_images.lut_images()
    return full, metal, luts, shapes


def _group(result, shapes, **kw):
    arrays, layout, _ = sn.node_arrays(result, **kw)
    layout = {**layout, "lut": shapes}
    return specs.imageworks_graph(layout), arrays, layout


def _image_keys(graph):
    groups = graph.all_groups().values()
    return {n.props["image"] for g in groups for n in g.nodes if "image" in n.props}


def _points(n=120, seed=21):
    rng = seeded_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:, 1] = -np.abs(d[:, 1])
    d = d[-d[:, 1] >= 0.05]
    return d, np.broadcast_to([0.0, -1.0, 0.0], d.shape).copy()


def _run(graph, images, params, n, v):
    base, refl, tint, rough = params
    inputs = {
        "Base Color": np.broadcast_to(base, n.shape),
        "Reflectivity": np.broadcast_to(refl, n.shape),
        "Edge Tint": np.broadcast_to(tint, n.shape),
        "Roughness": np.full(len(n), float(rough)),
    }
    geo = {"Normal": n, "Incoming": v, "Position": n}
    return _eval.evaluate(graph, inputs, geo, images)["Color"]


def test_all_metal_group_has_no_diffuse_branch_and_needs_no_q_image(bakes):
    full, metal, luts, shapes = bakes
    pruned, arrays, layout = _group(metal, shapes)
    assert specs.layout_terms(layout) == ("single", "multiple")
    assert "env:Q" not in _image_keys(pruned) and "env:Q" not in arrays
    # every image the group reads exists: the bake's and the shipped tables
    assert _image_keys(pruned) <= set(arrays) | set(luts)
    whole, _, _ = _group(full, shapes)
    assert "env:Q" in _image_keys(whole)
    assert len(pruned.nodes) < len(whole.nodes)
    # the interface is the same: a rebuild with other terms keeps the instances' sockets
    assert [(s.name, s.kind) for s in pruned.inputs] == [(s.name, s.kind) for s in whole.inputs]
    assert [s.name for s in pruned.outputs] == [s.name for s in whole.outputs]
    # the builder itself leaves the Q branch out of a terms subset (no layout["diffuse"]
    # needed); prune() then only drops the few shared nodes the diffuse term alone used
    lay = {k: v for k, v in layout.items() if k != "diffuse"}
    direct = imageworks_ibl.build(lay, terms=("single", "multiple"))
    assert "env:Q" not in _image_keys(direct)
    whole_nodes = len(imageworks_ibl.build({**layout, "diffuse": dict(specs._NO_Q)}).nodes)
    assert whole_nodes - len(direct.nodes) > 100
    assert len(direct.nodes) - len(pruned.nodes) < 20


def test_full_bake_group_is_the_builders_group_unchanged(bakes):
    """Pruning removes only dead nodes: the full group keeps its nodes and its stamp, so a file
    built before this change is not rebuilt for nothing."""
    full, _, _, shapes = bakes
    whole, _, layout = _group(full, shapes)
    ref = imageworks_ibl.build(layout)
    assert whole.stamp() == ref.stamp() and len(whole.nodes) == len(ref.nodes)
    assert specs.prune(ref) is ref


@pytest.mark.parametrize("rough", [0.3, 0.45, 0.6])
def test_pruned_group_computes_what_the_full_group_computes_for_a_metal(bakes, rough):
    """Albedo 0 weights the diffuse term by 0: the pruned group on the pruned bake gives the
    full group's radiance on the full bake (the kept texels are the full bake's)."""
    full, metal, luts, shapes = bakes
    n, v = _points()
    params = (GOLD["albedo"], GOLD["reflectivity"], GOLD["edgetint"], rough)
    pruned, arrays, _ = _group(metal, shapes)
    whole, full_arrays, _ = _group(full, shapes)
    got = _run(pruned, {**luts, **arrays}, params, n, v)
    want = _run(whole, {**luts, **full_arrays}, params, n, v)
    assert np.all(np.isfinite(got)) and got.min() > 0.0
    np.testing.assert_allclose(got, want, rtol=1e-6, atol=1e-7)
    # ... and the earlier layout (full group, zero Q stand-in) on the same pruned bake
    before, old_arrays, _ = _group(metal, shapes, q_stand_in=True)
    np.testing.assert_allclose(_run(before, {**luts, **old_arrays}, params, n, v), got, rtol=1e-12)


def test_layout_terms_read_new_and_older_layouts():
    lay = imageworks_ibl.default_layout()
    assert specs.layout_terms(lay) == ("single", "multiple", "diffuse")
    # an older all-metal bake: a stand-in Q grid flagged diffuse_baked False -> no Q branch
    assert specs.layout_terms({**lay, "diffuse_baked": False}) == ("single", "multiple")
    assert specs.layout_terms({**lay, "diffuse": None}) == ("single", "multiple")
    assert specs.layout_terms({**lay, "terms": ["multiple", "single"]}) == ("single", "multiple")
    with pytest.raises(ValueError, match="no 'diffuse' grid"):
        specs.layout_terms({**lay, "diffuse": None, "terms": ["single", "diffuse"]})
    with pytest.raises(ValueError, match="no known term"):
        specs.layout_terms({**lay, "terms": ["sheen"]})


def test_a_diffuse_albedo_after_an_all_metal_bake_asks_for_a_rebake():
    metals = [M("gold", roughness=0.3, **GOLD), M("iron", roughness=0.6, **GOLD)]
    baked = sn.BakePlan.from_json(sn.plan_bake(metals).to_json())  # as stored on the world
    assert baked == sn.plan_bake(metals)
    assert sn.uncovered(baked, metals) == []  # the bake covers the scene it was made for
    assert sn.uncovered(baked, []) == []  # no Imageworks material: nothing needed
    # the artist gives one material a diffuse albedo, without rebaking
    changed = [metals[0], M("iron", roughness=0.6, **PLASTIC)]
    msgs = sn.uncovered(baked, changed)
    assert len(msgs) == 1 and "no diffuse term" in msgs[0] and "iron" in msgs[0]
    assert "rebake" in msgs[0]
    # an unknown (linked, driven) albedo counts as needing diffuse too
    assert "no diffuse term" in sn.uncovered(baked, [M("x", albedo=None, **_no(GOLD, "albedo"))])[0]
    # a roughness below the baked levels is named as well
    low = sn.uncovered(baked, [M("gold", roughness=0.05, **GOLD)])
    assert len(low) == 1 and "roughness" in low[0] and "gold" in low[0]
    # a roughness between the kept levels is covered
    assert sn.uncovered(baked, [M("gold", roughness=0.41, **GOLD)]) == []


def test_a_diffuse_material_outside_the_baked_q_grid_asks_for_a_rebake():
    plastic = [M("p", roughness=0.3, **PLASTIC)]
    baked = sn.plan_bake(plastic)  # Q rows 0 and 1/3, columns 0 and 1/3
    assert sn.uncovered(baked, plastic) == []
    msgs = sn.uncovered(baked, [M("p", roughness=0.3, **{**PLASTIC, "reflectivity": (0.9,) * 3})])
    assert len(msgs) == 1 and "diffuse grid" in msgs[0]


def _no(d, key):
    return {k: v for k, v in d.items() if k != key}
