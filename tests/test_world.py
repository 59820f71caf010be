"""Bake for this world (Blender tier): the world's radiance, the bake's datablocks, data safety.

Small on purpose: 64x32 environments written with numpy, one Cycles render of 64x32. Shares the
pytest process's bpy; each test starts from an empty file (wm.read_homefile(use_empty=True)).
"""

import os

import numpy as np
import pytest

pytestmark = pytest.mark.blender

W, H = 64, 32


@pytest.fixture(scope="module")
def bl():
    bpy = pytest.importorskip("bpy")
    import addon.blender as ab

    ab.register()
    from addon.blender import bake_world, datablocks, world

    yield bpy, world, bake_world, datablocks
    bpy.ops.wm.read_homefile(use_empty=True)
    ab.unregister()


@pytest.fixture(autouse=True)
def empty_file(bl):
    bl[0].ops.wm.read_homefile(use_empty=True)
    yield


def _tree(idblock):
    """The node tree of a material/world (4.2 creates it on demand: compat.ensure_tree)."""
    from addon.blender import compat

    return compat.ensure_tree(idblock)


def _env_array(seed=0):
    rng = np.random.default_rng(seed)
    return (rng.random((H, W, 3)) * np.linspace(0.5, 3.0, W)[None, :, None]).astype(np.float32)


def _write_exr(path, arr):
    from addon.core import exr

    exr.write_exr(str(path), arr)
    return str(path)


def _image_world(bpy, path, strength=1.0, name="W", rotation_z=None):
    world = bpy.data.worlds.new(name)
    tree = _tree(world)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputWorld")
    bg = tree.nodes.new("ShaderNodeBackground")
    env = tree.nodes.new("ShaderNodeTexEnvironment")
    env.image = bpy.data.images.load(path, check_existing=False)
    env.interpolation = "Closest"
    bg.inputs["Strength"].default_value = strength
    tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    tree.links.new(bg.outputs["Background"], out.inputs["Surface"])
    if rotation_z is not None:
        coord = tree.nodes.new("ShaderNodeTexCoord")
        mapping = tree.nodes.new("ShaderNodeMapping")
        mapping.inputs["Rotation"].default_value = (0.0, 0.0, rotation_z)
        tree.links.new(coord.outputs["Generated"], mapping.inputs["Vector"])
        tree.links.new(mapping.outputs["Vector"], env.inputs["Vector"])
    bpy.context.scene.world = world
    return world, env


def _imageworks_material(bpy, name, albedo, refl, tint, rough):
    """An object with a material holding a stand-in group named 'Imageworks IBL'."""
    group = bpy.data.node_groups.get("Imageworks IBL")
    if group is None:
        group = bpy.data.node_groups.new("Imageworks IBL", "ShaderNodeTree")
        for sock, kind in (
            ("Base Color", "NodeSocketColor"),
            ("Reflectivity", "NodeSocketColor"),
            ("Edge Tint", "NodeSocketColor"),
            ("Roughness", "NodeSocketFloat"),
        ):
            group.interface.new_socket(sock, in_out="INPUT", socket_type=kind)
    mat = bpy.data.materials.new(name)
    tree = _tree(mat)
    node = tree.nodes.new("ShaderNodeGroup")
    node.node_tree = group
    node.inputs["Base Color"].default_value = (*albedo, 1.0)
    node.inputs["Reflectivity"].default_value = (*refl, 1.0)
    node.inputs["Edge Tint"].default_value = (*tint, 1.0)
    node.inputs["Roughness"].default_value = rough
    mesh = bpy.data.meshes.new(name)
    mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return mat, node


def _pixels(im):
    w, h = im.size
    buf = np.empty(w * h * 4, np.float32)
    im.pixels.foreach_get(buf)
    return buf


# --------------------------------------------------------------------------- world radiance


def test_image_world_is_read_directly_with_its_strength_and_packed(bl, tmp_path):
    bpy, world, *_ = bl
    arr = _env_array()
    w, env = _image_world(bpy, _write_exr(tmp_path / "env.exr", arr), strength=2.5)
    got, src = world.world_radiance(bpy.context.scene)
    assert src.kind == "image" and src.strength == pytest.approx(2.5)
    np.testing.assert_allclose(got, 2.5 * arr, rtol=1e-6)  # row 0 = top, like the file
    env.image.pack()
    os.remove(tmp_path / "env.exr")  # the packed copy is all that is left
    got2, src2 = world.world_radiance(bpy.context.scene)
    assert src2.packed
    np.testing.assert_allclose(got2, 2.5 * arr, rtol=1e-6)


def test_byte_srgb_image_is_decoded_to_linear(bl, tmp_path):
    bpy, world, *_ = bl
    values = np.linspace(0.0, 1.0, W, dtype=np.float32)
    im = bpy.data.images.new("byte", W, H, alpha=True)
    px = np.ones((H, W, 4), np.float32)
    px[..., :3] = values[None, :, None]
    im.pixels.foreach_set(px.ravel())
    im.filepath_raw = str(tmp_path / "byte.png")
    im.file_format = "PNG"
    im.save()
    bpy.data.images.remove(im)
    _image_world(bpy, str(tmp_path / "byte.png"))
    got, src = world.world_radiance(bpy.context.scene)
    assert src.kind == "image"
    v = np.round(values * 255.0) / 255.0  # what 8 bits hold
    expect = np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)  # IEC 61966-2-1
    np.testing.assert_allclose(got[0, :, 0], expect, atol=2e-6)


def test_plain_colour_and_procedural_worlds_are_classified(bl):
    bpy, world, *_ = bl
    w = bpy.data.worlds.new("plain")
    bpy.context.scene.world = w
    tree = _tree(w)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputWorld")
    bg = tree.nodes.new("ShaderNodeBackground")
    bg.inputs["Color"].default_value = (0.2, 0.4, 0.8, 1.0)
    bg.inputs["Strength"].default_value = 0.5
    tree.links.new(bg.outputs[0], out.inputs["Surface"])
    got, src = world.world_radiance(bpy.context.scene)
    assert src.kind == "color"
    np.testing.assert_allclose(got, np.broadcast_to([0.1, 0.2, 0.4], got.shape), rtol=1e-6)
    sky = tree.nodes.new("ShaderNodeTexSky")
    tree.links.new(sky.outputs[0], bg.inputs["Color"])
    assert world.world_source(w).kind == "render"
    bpy.data.worlds.remove(w)
    with pytest.raises(world.WorldError, match="no world"):
        world.world_radiance(bpy.context.scene)


def test_rotated_world_is_rendered_with_cycles_in_the_right_orientation(bl, tmp_path):
    """A Mapping Z rotation of 180 deg forces the Cycles route; the render must equal the
    source rolled by half its width (Closest texels, render pixels = texels)."""
    bpy, world, *_ = bl
    arr = _env_array(1)
    _image_world(bpy, _write_exr(tmp_path / "env.exr", arr), rotation_z=np.pi)
    scene = bpy.context.scene
    engine, n_scenes = scene.render.engine, len(bpy.data.scenes)
    # 1 spp: each pixel's single sample lies inside its own texel. (At 16 spp, 6 of 2048 pixels
    # blend a neighbour texel: samples of the 1-px box filter reach across texel edges.)
    got, src = world.world_radiance(scene, render_size=(W, H), samples=1)
    assert src.kind == "render" and "Mapping" in src.reason
    assert got.shape == (H, W, 3)
    np.testing.assert_allclose(got, np.roll(arr, W // 2, axis=1), rtol=1e-4, atol=1e-5)
    # the user's scene is untouched and the temporary scene is gone
    assert scene.render.engine == engine and len(bpy.data.scenes) == n_scenes
    assert not [c for c in bpy.data.cameras if c.name.startswith("IWIBL")]


# --------------------------------------------------------------------------- bake + data safety


def test_bake_creates_tagged_non_color_float_images_and_prunes(bl, tmp_path):
    bpy, world, bake_world, datablocks = bl
    w, _ = _image_world(bpy, _write_exr(tmp_path / "env.exr", _env_array()))
    _imageworks_material(bpy, "gold", (0, 0, 0), (1, 0.78, 0.34), (0.98, 0.86, 0.58), 0.4)
    w.imageworks_ibl.quality = "DOMINANT"  # one lookup at the material's roughness
    out = bake_world.bake_world(bpy.context.scene, connect=False)
    assert out["plan"]["diffuse_rough_keep"] == []  # all metal: no diffuse term
    # only the levels around rough 0.4 are computed (Blender's float32 0.4 lies just above the
    # 0.4 specular level, so 0.5 is kept too; M levels 0.375 and 0.5), no Q
    assert out["baked"] == [
        "specular rough 0.4",
        "specular rough 0.5",
        "M rough 0.375",
        "M rough 0.5",
    ]
    assert out["layout"]["specular_rough"] == [0.4, 0.5]
    assert out["layout"]["diffuse_baked"] is False
    # no diffuse term: no env:Q image, and the layout says so (issue 5: the node group is
    # then built without its Q branch, tests/test_world_pruned_group.py)
    assert out["layout"]["diffuse"] is None and out["layout"]["terms"] == ["single", "multiple"]
    assert "env:Q" not in out["images"]
    assert "env:M" in out["images"] and len(out["images"]) >= 3
    for key, name in out["images"].items():
        im = bpy.data.images[name]
        assert name.startswith(datablocks.PREFIX)
        assert datablocks.tag_of(im)["role"] == key and datablocks.is_ours(im, w.name_full)
        assert im.is_float and im.colorspace_settings.name == "Non-Color"
        assert not im.use_half_precision and im.packed_file is not None
        assert np.all(np.isfinite(_pixels(im)))
    assert w.imageworks_ibl.status.startswith("OK")
    assert w.imageworks_ibl.checksum == out["source_sha256"]
    # the default quality (rung 5): its fitted lookups read s_min-s_max x rough, so the plan
    # keeps those levels too (scene_needs.lookup_widths), and the lights image joins the bake
    w.imageworks_ibl.quality = "LIGHTS"
    lit = bake_world.bake_world(bpy.context.scene, connect=False)
    from addon.core import lookup_mix
    from addon.core.env import prefilter

    s_min, s_max = lookup_mix.width_range()
    nodes = [float(x) for x in prefilter.level_roughness(prefilter.LEVELS)]
    kept = lit["layout"]["specular_rough"]
    # Blender's float32 0.4 is just above 0.4: the levels around s x 0.4 are kept, no more
    lo = max(x for x in nodes if x <= s_min * 0.4 + 1e-9)
    hi = min((x for x in nodes if x >= min(s_max * 0.4, nodes[-1]) - 1e-9), default=nodes[-1])
    assert kept[0] <= lo + 1e-6 and kept[-1] >= hi - 1e-6, (kept, s_min, s_max)
    assert kept == [x for x in nodes if kept[0] - 1e-6 <= x <= kept[-1] + 1e-6]
    assert "env:lights" in lit["images"] and lit["layout"]["lookup"] == "lights"
    assert bpy.ops.imageworks_ibl.bake_world() == {"FINISHED"}
    # background mode has no event loop: invoke() falls back to execute()
    assert bpy.ops.imageworks_ibl.bake_world("INVOKE_DEFAULT") == {"FINISHED"}
    with pytest.raises(bake_world.BakeError, match="save it first"):
        bake_world.bake_world(
            bpy.context.scene, storage="SAVE", connect=False
        )  # the .blend is unsaved
    assert w.imageworks_ibl.status.startswith("FAILED") and bake_world.baked_images(w)


def test_rebake_replaces_only_its_own_data(bl, tmp_path):
    bpy, world, bake_world, datablocks = bl
    path = _write_exr(tmp_path / "env.exr", _env_array())
    # the user's own image with the name the bake would like: must be left alone
    user = bpy.data.images.new("IWIBL W M", 4, 2, float_buffer=True)
    user.pixels.foreach_set(np.full(4 * 2 * 4, 0.25, np.float32))
    user_mat = bpy.data.materials.new("IWIBL W M")
    w, _ = _image_world(bpy, path)
    other, _ = _image_world(bpy, path, name="Other")
    bake_world.bake_world(bpy.context.scene, world=other, connect=False)
    other_names = sorted(im.name for im in datablocks.owned(bpy.data.images, other.name_full))
    bpy.context.scene.world = w
    first = bake_world.bake_world(bpy.context.scene, connect=False)
    assert first["images"]["env:M"] == "IWIBL W M.001"  # picked another name
    # a node that uses the first bake's image follows the re-bake
    user_tree = _tree(bpy.data.materials.new("uses bake"))
    tex = user_tree.nodes.new("ShaderNodeTexEnvironment")
    tex.image = bpy.data.images[first["images"]["env:Q"]]
    old_ptr = tex.image.as_pointer()
    second = bake_world.bake_world(bpy.context.scene, connect=False)
    assert tex.image is not None and tex.image.name == second["images"]["env:Q"]
    assert tex.image.as_pointer() != old_ptr
    assert datablocks.tag_of(tex.image)["bake"] == second["bake_id"]
    assert second["images"] == first["images"]  # same names, old images replaced
    assert len(datablocks.owned(bpy.data.images, w.name_full)) == len(second["images"])
    assert (
        datablocks.tag_of(bpy.data.images[second["images"]["env:M"]])["bake"] == second["bake_id"]
    )
    # the user's datablocks and the other world's bake are untouched
    assert bpy.data.images["IWIBL W M"] == user and datablocks.tag_of(user) is None
    np.testing.assert_array_equal(_pixels(user), 0.25)
    assert bpy.data.materials["IWIBL W M"] == user_mat
    assert sorted(im.name for im in datablocks.owned(bpy.data.images, other.name_full)) == (
        other_names
    )


@pytest.mark.parametrize("breakage", ["missing file", "all NaN"])
def test_failed_bake_leaves_the_previous_bake(bl, tmp_path, breakage):
    bpy, world, bake_world, datablocks = bl
    w, env = _image_world(bpy, _write_exr(tmp_path / "env.exr", _env_array()))
    before = bake_world.bake_world(bpy.context.scene, connect=False)
    snap = {k: _pixels(bpy.data.images[n]).copy() for k, n in before["images"].items()}
    if breakage == "missing file":
        env.image = bpy.data.images.load(str(tmp_path / "env.exr"), check_existing=False)
        env.image.filepath = str(tmp_path / "gone.exr")
        env.image.reload()
        expected = (world.WorldError, bake_world.BakeError)
    else:
        nan = np.full((H, W, 3), np.nan, np.float32)
        env.image = bpy.data.images.load(_write_exr(tmp_path / "nan.exr", nan))
        expected = bake_world.BakeError
    n_images = len(bpy.data.images)
    with pytest.raises(expected):
        bake_world.bake_world(bpy.context.scene, connect=False)
    assert len(bpy.data.images) == n_images  # no half-made images left behind
    assert w.imageworks_ibl.status.startswith("FAILED")
    now = bake_world.baked_images(w)
    assert {k: im.name for k, im in now.items()} == before["images"]
    for k, im in now.items():
        np.testing.assert_array_equal(_pixels(im), snap[k])
    with pytest.raises(RuntimeError):  # the operator reports the error and cancels
        bpy.ops.imageworks_ibl.bake_world()


def test_save_and_reopen_keeps_packed_images_and_status(bl, tmp_path):
    bpy, world, bake_world, datablocks = bl
    w, _ = _image_world(bpy, _write_exr(tmp_path / "env.exr", _env_array()))
    out = bake_world.bake_world(bpy.context.scene, connect=False)
    snap = {k: _pixels(bpy.data.images[n]).copy() for k, n in out["images"].items()}
    blend = str(tmp_path / "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    os.remove(tmp_path / "env.exr")
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=blend)
    w = bpy.context.scene.world
    assert w.imageworks_ibl.status.startswith("OK")
    imgs = bake_world.baked_images(w)
    assert {k: im.name for k, im in imgs.items()} == out["images"]
    for k, im in imgs.items():
        assert im.packed_file is not None and im.colorspace_settings.name == "Non-Color"
        np.testing.assert_array_equal(_pixels(im), snap[k])
    # "save beside the .blend": OpenEXR files in //imageworks_ibl
    s, _ = _image_world(bpy, _write_exr(tmp_path / "env2.exr", _env_array(2)), name="S")
    s.imageworks_ibl.storage = "SAVE"
    saved = bake_world.bake_world(bpy.context.scene, connect=False)
    assert saved["storage"] == "SAVE"
    files = sorted(os.listdir(tmp_path / "imageworks_ibl"))
    assert len(files) == len(saved["images"]) and all(f.endswith(".exr") for f in files)


def test_plan_reads_the_materials_inputs(bl):
    bpy, world, bake_world, datablocks = bl
    _imageworks_material(bpy, "plastic", (0.8, 0.8, 0.8), (0.04,) * 3, (0, 0, 0), 0.3)
    _, gold = _imageworks_material(bpy, "gold", (0, 0, 0), (1, 0.8, 0.3), (1, 0.9, 0.6), 0.7)
    mats = {m.name: m for m in bake_world.scene_materials(bpy.context.scene)}
    assert mats["plastic/Group"].roughness == pytest.approx(0.3)
    assert mats["gold/Group"].albedo == (0.0, 0.0, 0.0)
    tree = gold.id_data
    val = tree.nodes.new("ShaderNodeValue")
    tree.links.new(val.outputs[0], gold.inputs["Roughness"])  # linked -> unknown
    mats = {m.name: m for m in bake_world.scene_materials(bpy.context.scene)}
    assert mats["gold/Group"].roughness is None


def test_wide_image_is_area_averaged_while_read(bl, tmp_path):
    bpy, world, *_ = bl
    arr = np.random.default_rng(4).random((64, 128, 3)).astype(np.float32)
    arr[10, 20, 1] = np.nan  # zeroed before averaging, like hdri.sanitise
    arr[11, 21, 0] = -5.0
    _image_world(bpy, _write_exr(tmp_path / "wide.exr", arr))
    got, src = world.world_radiance(bpy.context.scene, max_width=64)
    clean = np.where(np.isfinite(arr) & (arr > 0), arr, 0.0)
    expect = clean.reshape(32, 2, 64, 2, 3).mean(axis=(1, 3))
    assert got.shape == (32, 64, 3)
    np.testing.assert_allclose(got, expect, rtol=1e-6, atol=1e-7)


def test_world_without_node_tree_uses_its_colour(bl):
    """Fallback (4.2 worlds can have no tree; 5.0 always makes one, so a stand-in is used)."""
    import types

    _, world, *_ = bl
    fake = types.SimpleNamespace(
        name="old", library=None, node_tree=None, color=(0.3, 0.2, 0.1), use_nodes=False
    )
    src = world.world_source(fake)
    assert src.kind == "color" and src.color == (0.3, 0.2, 0.1) and "no node tree" in src.reason


def test_linked_library_world_is_baked(bl, tmp_path):
    bpy, world, bake_world, datablocks = bl
    arr = _env_array(3)
    w, env = _image_world(bpy, _write_exr(tmp_path / "env.exr", arr), name="Lib World")
    env.image.pack()
    lib = str(tmp_path / "lib.blend")
    bpy.ops.wm.save_as_mainfile(filepath=lib)
    bpy.ops.wm.read_homefile(use_empty=True)
    with bpy.data.libraries.load(lib, link=True) as (src, dst):
        dst.worlds = ["Lib World"]
    linked = dst.worlds[0]
    assert linked.library is not None
    bpy.context.scene.world = linked
    got, src = world.world_radiance(bpy.context.scene)
    assert src.linked and src.kind == "image"
    np.testing.assert_allclose(got, arr, rtol=1e-6)
    out = bake_world.bake_world(bpy.context.scene, connect=False)
    imgs = bake_world.baked_images(linked)
    assert {k: im.name for k, im in imgs.items()} == out["images"]
    assert all(im.library is None for im in imgs.values())  # the bake lives in this file


def test_node_group_follows_the_bake_and_keeps_material_values(bl, tmp_path):
    bpy, world, bake_world, datablocks = bl
    w, env = _image_world(bpy, _write_exr(tmp_path / "a.exr", _env_array(0)))
    first = bake_world.bake_world(bpy.context.scene)
    group = bpy.data.node_groups[first["node_group"]]
    mat = bpy.data.materials.new("user material")
    tree = _tree(mat)
    gn = tree.nodes.new("ShaderNodeGroup")
    gn.node_tree = group
    gn.inputs["Roughness"].default_value = 0.77
    gn.inputs["Edge Tint"].default_value = (1.0, 1.0, 1.0, 1.0)
    gn.inputs["Base Color"].default_value = (0.0, 0.0, 0.0, 1.0)  # a metal: no diffuse term
    out = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    tree.links.new(gn.outputs["Shader"], out.inputs["Surface"])
    mesh = bpy.data.meshes.new("m")
    mesh.materials.append(mat)
    bpy.context.scene.collection.objects.link(bpy.data.objects.new("o", mesh))

    env.image = bpy.data.images.load(_write_exr(tmp_path / "b.exr", _env_array(1)))
    second = bake_world.bake_world(bpy.context.scene)
    assert second["plan"]["diffuse_rough_keep"] == []  # the plan changed ...
    assert bpy.data.node_groups[second["node_group"]] == group  # ... the group did not
    assert gn.inputs["Roughness"].default_value == pytest.approx(0.77)
    assert out.inputs["Surface"].links[0].from_node == gn
    from addon.blender import nodes

    used = {n.image for n in nodes.all_nodes(group) if getattr(n, "image", None) is not None}
    env_used = {im for im in used if datablocks.tag_of(im)["owner"] == w.name_full}
    assert {datablocks.tag_of(im)["bake"] for im in env_used} == {second["bake_id"]}
    assert all(datablocks.is_ours(im) for im in used)  # tables are tagged images too


def test_a_foreign_node_group_of_that_name_is_left_alone(bl, tmp_path):
    bpy, world, bake_world, datablocks = bl
    _image_world(bpy, _write_exr(tmp_path / "a.exr", _env_array(0)))
    user = bpy.data.node_groups.new("Imageworks IBL", "ShaderNodeTree")
    user.nodes.new("ShaderNodeMath")
    out = bake_world.bake_world(bpy.context.scene)
    assert "not built by this add-on" in out["node_group_error"]
    assert len(user.nodes) == 1 and bpy.data.node_groups["Imageworks IBL"] == user
    assert out["images"]  # the bake itself stands


def sphere_and_camera(bpy, mat):
    """A unit UV sphere with `mat` and an orthographic camera on -Y framing it (ortho 2.2)."""
    import math

    bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8, radius=1.0)
    bpy.context.object.data.materials.append(mat)
    cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam"))
    cam.data.type = "ORTHO"
    cam.data.ortho_scale = 2.2
    cam.location = (0.0, -5.0, 0.0)
    cam.rotation_euler = (math.pi / 2.0, 0.0, 0.0)
    bpy.context.scene.collection.objects.link(cam)
    bpy.context.scene.camera = cam


def _render_cycles(bpy, path):
    scene = bpy.context.scene
    r = scene.render
    r.engine = "CYCLES"
    r.resolution_x = r.resolution_y = 16
    r.resolution_percentage = 100
    r.film_transparent = True  # the world's own image is deleted: only the bake may matter
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.filepath = path
    scene.cycles.samples = 1
    scene.cycles.device = "CPU"
    scene.cycles.use_denoising = False
    scene.cycles.pixel_filter_type = "BOX"
    scene.cycles.filter_width = 0.01
    # 4.2's SVM stack overflows on the Imageworks group (renders black): OSL there (compat).
    from addon.blender import compat

    scene.cycles.shading_system = compat.cycles_shading_system_for_group()
    bpy.ops.render.render(write_still=True)
    from addon.core import exr

    return exr.read_exr(path)


def test_material_renders_the_same_after_save_and_reopen(bl, tmp_path):
    """The Imageworks material, lit by the packed bake, renders identically from the reopened
    file after the source HDRI is deleted (Cycles, 16x16, 1 spp: no shader compile)."""

    bpy, world, bake_world, datablocks = bl
    src = _write_exr(tmp_path / "env.exr", _env_array(2))
    _image_world(bpy, src)
    out = bake_world.bake_world(bpy.context.scene)
    assert "node_group" in out, out.get("node_group_error")
    group = bpy.data.node_groups[out["node_group"]]
    mat = bpy.data.materials.new("gold")
    tree = _tree(mat)
    gn = tree.nodes.new("ShaderNodeGroup")
    gn.node_tree = group
    gn.inputs["Roughness"].default_value = 0.3
    mo = next(n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputMaterial")
    tree.links.new(gn.outputs["Shader"], mo.inputs["Surface"])
    sphere_and_camera(bpy, mat)
    before = _render_cycles(bpy, str(tmp_path / "before.exr"))
    centre = before[6:10, 6:10, :3]
    assert np.all(np.isfinite(before)) and centre.min() > 0.0
    blend = str(tmp_path / "scene.blend")
    bpy.ops.wm.save_as_mainfile(filepath=blend)
    os.remove(src)
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.ops.wm.open_mainfile(filepath=blend)
    after = _render_cycles(bpy, str(tmp_path / "after.exr"))
    np.testing.assert_allclose(after, before, rtol=1e-5, atol=1e-6)


def test_quality_lights_bakes_lights_and_connects_the_light_rung(bl, tmp_path):
    """World quality "Lights + Fitted": the bake extracts a compact sun, the connected group
    shades it through .IW Light (rung 5); switching the quality back and rebaking connects the
    one-lookup group again (the same group)."""
    bpy, world, bake_world, datablocks = bl
    env = _env_array() * 0.2
    env[8, 20] = (400.0, 350.0, 300.0)  # a one-texel sun: a compact light
    w, _ = _image_world(bpy, _write_exr(tmp_path / "sun.exr", env))
    w.imageworks_ibl.quality = "LIGHTS"
    out = bake_world.bake_world(bpy.context.scene)
    assert out["layout"]["lookup"] == "lights" and out["layout"]["lights"] == bake_world.LIGHTS_MAX
    lights = [im for im in bpy.data.images if "lights" in im.name]
    assert lights, [im.name for im in bpy.data.images]
    assert "node_group" in out, out.get("node_group_error")
    group = bpy.data.node_groups[out["node_group"]]
    subs = {n.node_tree.name for n in group.nodes if n.type == "GROUP"}
    assert ".IW Light" in subs
    w.imageworks_ibl.quality = "DOMINANT"
    again = bake_world.bake_world(bpy.context.scene)
    assert again["layout"]["lookup"] == "dominant" and again["node_group"] == group.name
    assert ".IW Light" not in {n.node_tree.name for n in group.nodes if n.type == "GROUP"}
