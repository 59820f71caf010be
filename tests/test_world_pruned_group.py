"""Issue 5 in Blender: an all-metal scene's bake connects a node group without the diffuse (Q)
branch, which Cycles and Eevee render like the full group; a later diffuse albedo is flagged
("rebake the world") and a rebake brings the branch back with every material's values kept.

Blender tier, small on purpose: a 64x32 environment written with numpy, 16x16 renders.
"""

import json

import numpy as np
import pytest

from tests.test_world import sphere_and_camera

pytestmark = pytest.mark.blender

W, H = 64, 32
GOLD = {
    "Base Color": (0.0, 0.0, 0.0),
    "Reflectivity": (1.0, 0.78, 0.34),
    "Edge Tint": (0.98, 0.86, 0.58),
    "Roughness": 0.4,
}


@pytest.fixture(scope="module")
def bl():
    bpy = pytest.importorskip("bpy")
    import addon.blender as ab

    ab.register()
    from addon.blender import bake_world, datablocks

    yield bpy, bake_world, datablocks
    bpy.ops.wm.read_homefile(use_empty=True)
    ab.unregister()


@pytest.fixture(autouse=True)
def empty_file(bl):
    bl[0].ops.wm.read_homefile(use_empty=True)
    yield


def _env_array(seed=4):
    rng = np.random.default_rng(seed)
    return (rng.random((H, W, 3)) * np.linspace(0.5, 3.0, W)[None, :, None] + 0.05).astype(
        np.float32
    )


def _image_world(bpy, path, quality="DOMINANT"):
    from addon.blender import compat

    world = bpy.data.worlds.new("W")
    tree = compat.ensure_tree(world)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputWorld")
    bg = tree.nodes.new("ShaderNodeBackground")
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(path, check_existing=False)
    env.interpolation = "Closest"
    tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    tree.links.new(bg.outputs["Background"], out.inputs["Surface"])
    bpy.context.scene.world = world
    # The diffuse branch's pruning does not depend on the specular rung; rung 2's group builds
    # in about a quarter of the default rung's time (CI). The SVM warning test asks for rung 5.
    world.imageworks_ibl.quality = quality
    return world


def _scene_with_group_material(bpy, bake_world, tmp_path, quality="DOMINANT"):
    """World + a first (full) bake that builds the real group, then a gold sphere using it
    (the Shader output linked, values set by hand), a camera: the all-metal scene."""
    from addon.core import exr

    path = str(tmp_path / "env.exr")
    exr.write_exr(path, _env_array())
    world = _image_world(bpy, path, quality)
    first = bake_world.bake_world(bpy.context.scene)  # no material yet: the full bake
    group = bpy.data.node_groups[first["node_group"]]
    mat, gn, mo = _gold(bpy, group, "gold")
    sphere_and_camera(bpy, mat)
    return world, first, group, mat, gn, mo


def _gold(bpy, group, name):
    """A material whose surface is `group`'s Shader with the GOLD inputs."""
    from addon.blender import compat

    mat = bpy.data.materials.new(name)
    tree = compat.ensure_tree(mat)
    gn = tree.nodes.new("ShaderNodeGroup")
    gn.node_tree = group
    for key, value in GOLD.items():
        sock = gn.inputs[key]
        sock.default_value = (*value, 1.0) if isinstance(value, tuple) else value
    mo = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    tree.links.new(gn.outputs["Shader"], mo.inputs["Surface"])
    return mat, gn, mo


def _q_nodes(group):
    from addon.blender import nodes

    return [
        n
        for n in nodes.all_nodes(group)
        if n.bl_idname == "ShaderNodeTexImage" and _role(n) == "env:Q"
    ]


def _role(node):
    from addon.blender import datablocks

    im = node.image
    return None if im is None else (datablocks.tag_of(im) or {}).get("role")


def _unpruned_group(bpy, world, bake_world):
    """The full group (diffuse branch included) on the same bake, as the add-on built it before
    issue 5: a zero one-tile Q stand-in the size of one M level, under another name."""
    import copy

    from addon.blender import images as bl_images
    from addon.blender import nodes, specs, world_nodes

    layout = json.loads(world.imageworks_ibl.layout_json)
    m = layout["multiple"]
    stand_in = {"width": m["width"], "height": m["height"], "n_rough": 1, "n_r": 1}
    stand_in.update(rough0=0.0, rough_step=1.0, r0=0.0, r_step=1.0)
    luts, shapes = world_nodes.table_images()
    lay = {**layout, "diffuse": stand_in, "lut": shapes}
    graph = copy.copy(specs.package().imageworks_ibl.build(lay, lookup=specs.group_lookup(lay)))
    graph.name = "Imageworks IBL unpruned"
    zero_q = bl_images.float_image("IW test zero Q", np.zeros((m["height"], 3 * m["width"], 4)))
    images = {**luts, **bake_world.baked_images(world), "env:Q": zero_q}
    return nodes.build(graph, images)


def _render(bpy, engine, path):
    from addon.blender import scene
    from addon.core import exr

    sc = bpy.context.scene
    scene.configure_render(sc, 16, engine, 1, lookup="dominant")
    scene.render(sc, path)
    return exr.read_exr(path)


def test_all_metal_bake_connects_a_group_without_the_diffuse_branch(bl, tmp_path):
    from addon.blender import nodes

    bpy, bake_world, datablocks = bl
    world, first, group, mat, gn, mo = _scene_with_group_material(bpy, bake_world, tmp_path)
    assert first["layout"]["terms"] == ["single", "multiple", "diffuse"]
    n_full = len(group.nodes)
    assert len(_q_nodes(group)) > 0  # the full bake's group reads env:Q
    out = bake_world.bake_world(bpy.context.scene)
    # the plan: all metal -> no Q baked, none stored, and the layout says the term is absent
    assert out["plan"]["diffuse_rough_keep"] == [] and "env:Q" not in out["images"]
    assert out["layout"]["diffuse"] is None and out["layout"]["terms"] == ["single", "multiple"]
    stored = json.loads(world.imageworks_ibl.layout_json)
    assert stored["terms"] == ["single", "multiple"] and not stored["diffuse_baked"]
    assert "no diffuse term" in world.imageworks_ibl.status
    roles = [(datablocks.tag_of(im) or {}).get("role") for im in bpy.data.images]
    assert "env:Q" not in roles
    # the same group datablock, rebuilt in place without the Q branch
    assert bpy.data.node_groups[out["node_group"]] == group
    assert _q_nodes(group) == []
    assert not [
        n for n in nodes.all_nodes(group) if n.bl_idname == "ShaderNodeTexImage" and n.image is None
    ]
    assert len(group.nodes) < n_full - 100
    # the material's instance kept its values and its Shader link
    assert gn.inputs["Roughness"].default_value == pytest.approx(GOLD["Roughness"])
    assert tuple(gn.inputs["Reflectivity"].default_value)[:3] == pytest.approx(GOLD["Reflectivity"])
    assert mo.inputs["Surface"].links[0].from_node == gn
    assert bake_world.bake_coverage(bpy.context.scene) == []  # the bake covers the scene


@pytest.mark.parametrize("engine", ["cycles", "eevee"])
def test_pruned_group_renders_like_the_full_group_for_a_metal(bl, tmp_path, engine):
    """Albedo 0 weights the diffuse term by 0: the pruned group must render the full group's
    image to film precision (Cycles float32 film: 1e-5; Eevee half-float film: 2e-3)."""
    bpy, bake_world, datablocks = bl
    world, _, group, mat, gn, _ = _scene_with_group_material(bpy, bake_world, tmp_path)
    bake_world.bake_world(bpy.context.scene)
    assert _q_nodes(group) == []
    bpy.context.scene.world = None  # only the bake lights the sphere (film transparent)
    pruned = _render(bpy, engine, str(tmp_path / "pruned.exr"))
    full_mat, *_ = _gold(bpy, _unpruned_group(bpy, world, bake_world), "gold, full group")
    sphere_obj = next(o for o in bpy.context.scene.objects if o.type == "MESH")
    sphere_obj.material_slots[0].material = full_mat
    full = _render(bpy, engine, str(tmp_path / "full.exr"))
    assert np.all(np.isfinite(pruned))
    sphere = pruned[..., 3] > 0.5
    assert sphere.sum() > 50 and pruned[..., :3][sphere].min() > 0.0
    rtol = 1e-5 if engine == "cycles" else 2e-3
    np.testing.assert_allclose(pruned, full, rtol=rtol, atol=1e-6)


def test_diffuse_albedo_after_an_all_metal_bake_is_flagged_until_a_rebake(bl, tmp_path):
    bpy, bake_world, datablocks = bl
    world, _, group, mat, gn, mo = _scene_with_group_material(bpy, bake_world, tmp_path)
    bake_world.bake_world(bpy.context.scene)
    assert _q_nodes(group) == []
    # the artist turns the gold into a plastic without rebaking
    gn.inputs["Base Color"].default_value = (0.8, 0.2, 0.2, 1.0)
    gn.inputs["Edge Tint"].default_value = (0.0, 0.0, 0.0, 1.0)
    msgs = bake_world.bake_coverage(bpy.context.scene)
    assert len(msgs) == 1 and "no diffuse term" in msgs[0] and "gold" in msgs[0]
    assert "rebake" in msgs[0]
    # the material's own check (material panel) says the same
    own = bake_world.bake_coverage(bpy.context.scene, materials=bake_world.material_params(mat))
    assert own == msgs
    # both panels draw the message as an error line
    for panel, ctx in (
        (bake_world.IMAGEWORKS_IBL_PT_world, {"world": world}),
        (_material_panel(), {"material": mat}),
    ):
        drawn = _draw(panel, scene=bpy.context.scene, **ctx)
        assert ("ERROR", msgs[0][:200]) in drawn, (panel.__name__, drawn)
    # reconnecting without a rebake keeps the pruned group (no image to look up) and no crash
    bake_world.connect_node_group(world)
    assert _q_nodes(group) == []
    # a rebake brings the Q branch back, in the same group, with the material's values kept
    out = bake_world.bake_world(bpy.context.scene)
    assert out["layout"]["terms"] == ["single", "multiple", "diffuse"] and "env:Q" in out["images"]
    assert bpy.data.node_groups[out["node_group"]] == group and len(_q_nodes(group)) > 0
    assert tuple(gn.inputs["Base Color"].default_value)[:3] == pytest.approx((0.8, 0.2, 0.2))
    assert gn.inputs["Roughness"].default_value == pytest.approx(GOLD["Roughness"])
    assert mo.inputs["Surface"].links[0].from_node == gn
    assert bake_world.bake_coverage(bpy.context.scene) == []


def test_an_older_all_metal_bake_with_a_q_stand_in_connects_without_the_branch(bl, tmp_path):
    from addon.blender import nodes

    """Files baked before issue 5 stored a zero env:Q and layout diffuse_baked False: the
    group connected to them leaves the branch out too (the stand-in is not read)."""
    bpy, bake_world, datablocks = bl
    world, _, group, *_ = _scene_with_group_material(bpy, bake_world, tmp_path)
    bake_world.bake_world(bpy.context.scene)
    layout = json.loads(world.imageworks_ibl.layout_json)
    m = layout.pop("multiple")
    old = {**layout, "multiple": m, "diffuse_baked": False}
    old.pop("terms")
    old["diffuse"] = {"width": m["width"], "height": m["height"], "n_rough": 1, "n_r": 1}
    old["diffuse"].update(rough0=0.0, rough_step=1.0, r0=0.0, r_step=1.0)
    world.imageworks_ibl.layout_json = json.dumps(old)
    bake_world.connect_node_group(world)
    assert _q_nodes(group) == []
    assert not [
        n for n in nodes.all_nodes(group) if n.bl_idname == "ShaderNodeTexImage" and n.image is None
    ]


def _material_panel():
    from addon.blender import panels

    return panels.IMAGEWORKS_IBL_PT_material


class _Recorder:
    """A stand-in UILayout that records (icon, text) of every label."""

    def __init__(self, log):
        self.log = log
        self.use_property_split = self.use_property_decorate = self.enabled = False

    def label(self, text="", icon="NONE"):
        self.log.append((icon, text))

    def column(self, **kw):
        return _Recorder(self.log)

    row = column

    def prop(self, *a, **kw):
        pass

    def operator(self, *a, **kw):
        class _Op:
            remove_active = False

        return _Op()

    def menu(self, *a, **kw):
        pass


def _draw(panel, **context):
    from types import SimpleNamespace

    log = []
    panel.draw(SimpleNamespace(layout=_Recorder(log)), SimpleNamespace(**context))
    return log


def test_linked_or_old_world_without_plan_json_reads_the_layout(bl, tmp_path):
    """No stored plan (a world from before plan_json, or linked): the images' layout still says
    whether the diffuse term is there, so a diffuse albedo is flagged all the same."""
    bpy, bake_world, datablocks = bl
    world, _, group, mat, gn, _ = _scene_with_group_material(bpy, bake_world, tmp_path)
    bake_world.bake_world(bpy.context.scene)
    world.imageworks_ibl.plan_json = ""
    assert bake_world.bake_coverage(bpy.context.scene) == []  # gold: covered
    gn.inputs["Base Color"].default_value = (0.5, 0.5, 0.5, 1.0)
    gn.inputs["Edge Tint"].default_value = (0.0, 0.0, 0.0, 1.0)
    msgs = bake_world.bake_coverage(bpy.context.scene)
    assert msgs and "no diffuse term" in msgs[0]


def test_cycles_with_svm_is_warned_about_for_the_lights_rung(bl, tmp_path):
    """Rung 5's group overflows Cycles' SVM stack (renders black): the panels say so while the
    scene renders with Cycles and SVM, and stop once OSL is on or the engine is Eevee."""
    bpy, bake_world, datablocks = bl
    world, first, *_ = _scene_with_group_material(bpy, bake_world, tmp_path, "LIGHTS")
    assert first["layout"]["lookup"] == "lights"
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.shading_system = False
    msgs = bake_world.bake_coverage(scene)
    assert len(msgs) == 1 and "Open Shading Language" in msgs[0]
    drawn = _draw(bake_world.IMAGEWORKS_IBL_PT_world, scene=scene, world=world)
    assert ("ERROR", msgs[0][:200]) in drawn
    scene.cycles.shading_system = True
    assert bake_world.bake_coverage(scene) == []
    scene.cycles.shading_system = False
    from addon.blender import compat

    compat.set_engine(scene, "eevee")
    assert bake_world.bake_coverage(scene) == []


def test_lobe_quality_bakes_the_materials_rows_and_builds_rung_6(bl, tmp_path):
    """Quality "Lobe Levels" (rung 6): a bake with no Imageworks material has no rows and its
    group falls back to the rung the layout supports; with the gold material the bake holds
    lobe levels at its roughness (env:lobe) and the group reads them (.IW Lobe Row 0), Eevee
    renders it, and a roughness moved off the row asks for a rebake."""
    bpy, bake_world, datablocks = bl
    world, first, group, mat, gn, _ = _scene_with_group_material(bpy, bake_world, tmp_path, "LOBE")
    assert first["layout"]["lookup"] == "lobe" and "lobe" not in first["layout"]
    assert ".IW Lobe Row 0" not in bpy.data.node_groups
    out = bake_world.bake_world(bpy.context.scene)
    assert "env:lobe" in out["images"] and out["plan"]["lobe_rough"] == [0.4]
    (row,) = out["layout"]["lobe"]["rows"]
    assert row["rough"] == pytest.approx(0.4) and row["height"] == H  # clamped to the world's
    assert ".IW Lobe Row 0" in bpy.data.node_groups
    assert bake_world.bake_coverage(bpy.context.scene) == []
    bpy.context.scene.world = None  # only the bake lights the sphere (film transparent)
    img = _render(bpy, "eevee", str(tmp_path / "lobe.exr"))
    sphere = img[..., 3] > 0.5
    assert np.all(np.isfinite(img)) and sphere.sum() > 50 and img[..., :3][sphere].min() > 0.0
    bpy.context.scene.world = world
    gn.inputs["Roughness"].default_value = 0.7
    msgs = bake_world.bake_coverage(bpy.context.scene)
    assert any("lobe levels are baked at rough 0.4" in m for m in msgs), msgs
