"""`python -m addon bake --blend FILE` end to end on a tiny .blend (Blender tier, subprocess)."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

pytestmark = pytest.mark.blender

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _bake(*args):
    return subprocess.run(
        [sys.executable, "-m", "addon", "bake", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )


@pytest.fixture
def bpy_empty():
    bpy = pytest.importorskip("bpy")
    bpy.ops.wm.read_homefile(use_empty=True)
    yield bpy
    bpy.ops.wm.read_homefile(use_empty=True)


def _tiny_blend(bpy, tmp_path, with_world=True):
    from addon.core import exr

    if with_world:
        arr = np.random.default_rng(5).random((32, 64, 3)).astype(np.float32)
        exr.write_exr(str(tmp_path / "env.exr"), arr)
        world = bpy.data.worlds.new("Tiny")
        tree = world.node_tree
        if tree is None:
            world.use_nodes = True
            tree = world.node_tree
        tree.nodes.clear()
        out = tree.nodes.new("ShaderNodeOutputWorld")
        bg = tree.nodes.new("ShaderNodeBackground")
        env = tree.nodes.new("ShaderNodeTexEnvironment")
        env.image = bpy.data.images.load(str(tmp_path / "env.exr"))
        env.image.pack()
        tree.links.new(env.outputs["Color"], bg.inputs["Color"])
        tree.links.new(bg.outputs["Background"], out.inputs["Surface"])
        bpy.context.scene.world = world
    path = str(tmp_path / "tiny.blend")
    bpy.ops.wm.save_as_mainfile(filepath=path)
    bpy.ops.wm.read_homefile(use_empty=True)
    return path


def test_bake_command_bakes_saves_and_reports(bpy_empty, tmp_path):
    bpy = bpy_empty
    src = _tiny_blend(bpy, tmp_path)
    dst = str(tmp_path / "baked.blend")
    res = _bake("--blend", src, "--out", dst, "--json")
    assert res.returncode == 0, res.stderr[-2000:]
    summary = json.loads(res.stdout[res.stdout.index("{") :])
    assert summary["source_kind"] == "image" and summary["blend"] == dst
    assert "[imageworks-ibl]" in res.stderr  # progress lines in background mode
    import addon.blender as ab

    ab.register()
    try:
        bpy.ops.wm.open_mainfile(filepath=dst)
        world = bpy.context.scene.world
        tagged = [im for im in bpy.data.images if im.get("imageworks_ibl") is not None]
        own = [im for im in tagged if im["imageworks_ibl"]["owner"] == world.name_full]
        assert sorted(im.name for im in own) == sorted(summary["images"].values())
        assert all(im.packed_file is not None for im in tagged)  # bake and tables
        assert world.imageworks_ibl.status.startswith("OK")
        # the node group was built and saved, pointing at the packed bake
        group = bpy.data.node_groups[summary["node_group"]]
        from addon.blender import nodes

        used = {
            n.image.name for n in nodes.all_nodes(group) if getattr(n, "image", None) is not None
        }
        assert set(summary["images"].values()) <= used
    finally:
        ab.unregister()
    bpy.ops.wm.open_mainfile(filepath=src)  # --out leaves the source file as it was
    assert not [im for im in bpy.data.images if im.get("imageworks_ibl") is not None]


def test_bake_command_without_a_world_is_a_clear_error(bpy_empty, tmp_path):
    src = _tiny_blend(bpy_empty, tmp_path, with_world=False)
    before = os.path.getmtime(src)
    res = _bake("--blend", src)
    assert res.returncode == 2
    assert "no world" in res.stderr and "Traceback" not in res.stderr
    assert os.path.getmtime(src) == before  # nothing saved
    missing = _bake("--blend", str(tmp_path / "nope.blend"))
    assert missing.returncode == 2 and "no such .blend" in missing.stderr
