"""Blender tier: every row of compat.TABLE holds on the running Blender (4.2 LTS or 5.0).

Run on both wheels (.venv with bpy 5.0.1, .venv-bpy42 with bpy 4.2.23; docs/blender_versions.md).
No renders: each check creates a datablock and reads back what this Blender did. The Cycles SVM
row needs a render of the full group and is covered by tests/test_probe_blender.py instead.
"""

import pytest

pytestmark = pytest.mark.blender


@pytest.fixture
def bl():
    import bpy

    from addon.blender import compat

    bpy.ops.wm.read_homefile(use_empty=True)
    return bpy, compat


def test_eevee_engine_id_is_accepted(bl):
    bpy, compat = bl
    scene = bpy.context.scene
    compat.set_engine(scene, "eevee")
    assert scene.render.engine == compat.eevee_engine()
    # The other version's id does not exist here (4.2: BLENDER_EEVEE_NEXT only, 5.0: renamed).
    other = compat.TABLE["eevee_engine"][0 if compat.V5 else 1]
    with pytest.raises(TypeError):
        scene.render.engine = other
    with pytest.raises(ValueError, match="unknown engine"):
        compat.set_engine(scene, "workbench")


def test_new_materials_and_worlds_have_a_tree_only_on_5(bl):
    bpy, compat = bl
    mat = bpy.data.materials.new("m")
    world = bpy.data.worlds.new("w")
    want = compat.value("new_id_has_tree")
    assert (mat.node_tree is not None) == want
    assert (world.node_tree is not None) == want
    # ensure_tree gives a usable tree on both versions.
    for idblock in (mat, world):
        tree = compat.ensure_tree(idblock)
        assert tree is not None and tree is idblock.node_tree


def test_nested_interface_panels_only_on_5(bl):
    bpy, compat = bl
    group = bpy.data.node_groups.new("panels", "ShaderNodeTree")
    outer = group.interface.new_panel("Outer")
    inner = group.interface.new_panel("Inner")
    # 4.2 prints "Parent panel does not allow child panels" and keeps Inner at the top level.
    group.interface.move_to_parent(inner, outer, 0)
    nested = inner.parent is not None and inner.parent.name == "Outer"
    assert nested == compat.value("nested_panels")


def test_cycles_shading_system_value_is_a_valid_setting(bl):
    bpy, compat = bl
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    # rungs 1-2 fit SVM on 5.0 only; rungs 4 and 5 (the default) need OSL on both versions
    for lookup in ("reflection", "dominant"):
        assert compat.cycles_shading_system_for_group(lookup) is (not compat.V5)
    assert compat.cycles_shading_system_for_group("fitted") is True
    osl = compat.cycles_shading_system_for_group()
    assert osl is True
    scene.cycles.shading_system = osl
    assert scene.cycles.shading_system == osl
