"""The standard probe scene (issue 4), built from an empty file.

Smooth UV sphere of radius 1 at the origin (512 x 256 segments: the interpolated normal is
within ~2e-5 rad of the sphere's), orthographic camera at (0, -5, 0) looking along +Y with Z up
and ortho scale 2 (the sphere fills the frame), world = the HDRI through an Environment Texture
with Blender's default mapping, film transparent, view transform Standard, the narrowest pixel
filter (Eevee filter_size 0, Cycles box of width 0.01), linear float32 RGBA EXR output, and
high-quality (16-bit) mesh normals for Eevee.
"""

from __future__ import annotations

import math

import bmesh
import bpy

from . import compat

SEGMENTS, RINGS = 512, 256


def reset():
    """Empty file; deterministic texture filtering (BLENDER_NOTES 4.2: aniso off)."""
    bpy.ops.wm.read_homefile(use_empty=True)
    bpy.context.preferences.system.anisotropic_filter = "FILTER_0"
    return bpy.context.scene


def sphere_mesh(name="IW probe sphere"):
    """The probe's smooth unit UV sphere (SEGMENTS x RINGS), a new mesh datablock."""
    mesh = bpy.data.meshes.new(name)
    bm = bmesh.new()
    bmesh.ops.create_uvsphere(bm, u_segments=SEGMENTS, v_segments=RINGS, radius=1.0)
    bm.to_mesh(mesh)
    bm.free()
    mesh.polygons.foreach_set("use_smooth", [True] * len(mesh.polygons))
    mesh.update()
    return mesh


def add_sphere(scene, material):
    mesh = sphere_mesh()
    mesh.materials.append(material)
    obj = bpy.data.objects.new("IW probe sphere", mesh)
    scene.collection.objects.link(obj)
    return obj


def add_camera(scene):
    cam = bpy.data.cameras.new("IW probe camera")
    cam.type = "ORTHO"
    cam.ortho_scale = 2.0
    cam.clip_start, cam.clip_end = 0.1, 100.0
    obj = bpy.data.objects.new("IW probe camera", cam)
    obj.location = (0.0, -5.0, 0.0)
    obj.rotation_euler = (math.pi / 2.0, 0.0, 0.0)  # -Z (view) -> +Y, +Y (up) -> +Z
    scene.collection.objects.link(obj)
    scene.camera = obj
    return obj


def set_world(scene, hdri_image=None, strength=1.0):
    world = bpy.data.worlds.new("IW probe world")
    tree = compat.ensure_tree(world)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputWorld")
    bg = tree.nodes.new("ShaderNodeBackground")
    bg.inputs["Strength"].default_value = strength
    if hdri_image is not None:
        env = tree.nodes.new("ShaderNodeTexEnvironment")
        env.image = hdri_image
        tree.links.new(env.outputs["Color"], bg.inputs["Color"])
    tree.links.new(bg.outputs["Background"], out.inputs["Surface"])
    scene.world = world
    return world


def configure_render(scene, size, engine, samples=1, lookup=None):
    """Render settings of the standard probe (issue 4): size px square, film transparent,
    Standard view, point-sampled pixels, float EXR; Cycles' shading system is the one the
    group built with `lookup` needs (None: the default rung)."""
    if size < 1:
        raise ValueError(f"--size must be a positive number of pixels, got {size}")
    if samples < 1:
        raise ValueError(f"samples must be at least 1, got {samples}")
    compat.set_engine(scene, engine)
    r = scene.render
    r.resolution_x = r.resolution_y = int(size)
    r.resolution_percentage = 100
    r.film_transparent = True
    # Eevee draws meshes with 10-bit packed normals unless this is set (blender/blender
    # draw/intern/mesh_extractors: GPUPackedNormal i10 vs short4): a direction error of ~2e-3,
    # which showed as 2.1e-3 relative error in the probe test (tests/test_probe_blender.py).
    r.use_high_quality_normals = True
    r.image_settings.file_format = "OPEN_EXR"
    r.image_settings.color_depth = "32"
    r.image_settings.color_mode = "RGBA"
    scene.view_settings.view_transform = "Standard"
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0
    if engine == "eevee":
        r.filter_size = 0.0
        scene.eevee.taa_render_samples = int(samples)
    else:
        c = scene.cycles
        c.device = "CPU"
        c.samples = int(samples)
        c.use_denoising = False
        c.use_adaptive_sampling = False
        c.pixel_filter_type = "BOX"
        c.filter_width = 0.01
        # SVM (the default, also on GPU): rungs 1-2 fit its 255-float stack since Q is packed
        # by colour channel (docs/node_group.md). Rungs 4 and 5 (six lookups per row; the
        # lights and their gates) do not, nor does any rung with 4.2's SVM compiler: those
        # take OSL (compat.OSL_LOOKUPS).
        c.shading_system = compat.cycles_shading_system_for_group(lookup)


def render(scene, path):
    """Render a still to the EXR `path`."""
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)
    return path


def pixel_geometry(size):
    """Analytic sphere normals at the pixel centres of the probe, row 0 = TOP (EXR order).

    Returns (normals (H, W, 3), inside mask (H, W) of centres on the sphere). The camera looks
    along +Y from y = -5: pixel (row j, col i) sees x = -1 + (i + 0.5) 2 / N and
    z = 1 - (j + 0.5) 2 / N.
    """
    import numpy as np

    c = -1.0 + (np.arange(size) + 0.5) * 2.0 / size
    x, z = np.meshgrid(c, -c)
    rr = x * x + z * z
    inside = rr < 1.0
    y = -np.sqrt(np.maximum(1.0 - rr, 0.0))
    return np.stack([x, y, z], axis=-1), inside


def rim_free_mask(size, ring_px=2.5):
    """(H, W) mask of the probe's pixel centres at least ring_px pixels inside the silhouette:
    the pixels a render is compared on, leaving out the rim where Eevee's polygonal sphere and
    the analytic one differ (issue 4: the outermost ring is left out)."""
    import numpy as np

    c = -1.0 + (np.arange(size) + 0.5) * 2.0 / size
    x, z = np.meshgrid(c, -c)
    return (x * x + z * z) < (1.0 - ring_px / size) ** 2


def bundled_hdri_dir():
    """Blender's bundled studio-light HDRIs (<version>/datafiles/studiolights/world)."""
    import glob
    import os

    found = bpy.utils.system_resource("DATAFILES", path=os.path.join("studiolights", "world"))
    if found and os.path.isdir(found):
        return found
    here = os.path.dirname(os.path.abspath(bpy.__file__))
    for _ in range(6):
        hits = glob.glob(os.path.join(here, "*", "datafiles", "studiolights", "world"))
        hits += glob.glob(os.path.join(here, "datafiles", "studiolights", "world"))
        if hits:
            return sorted(hits)[0]
        here = os.path.dirname(here)
    raise FileNotFoundError(f"bundled HDRIs not found above {bpy.__file__}")
