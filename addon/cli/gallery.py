"""Contact sheet of every material preset over roughness 0..1 on the probe sphere (issue 5).

    python -m addon gallery --hdri forest.exr --out gallery.png [--size 48] [--roughness-steps 6]
                            [--presets gold,silver,...] [--exposure 0]

The environment is baked once (addon/core/env, issue 3) and one probe scene (addon/blender/
probe.py: Imageworks IBL node group, Eevee, orthographic unit sphere) renders every tile by
changing only the group's input values, so the shader compiles once. Layout: one row per preset
(in the preset file's order, or --presets' order), one column per roughness
rough_k = k / (K - 1), k = 0..K-1 (left = smooth); tiles are size x size pixels separated by a
gap of max(1, size // 16) pixels of the background colour. Pixels: the linear, premultiplied
RGBA of the render composited over a dark grey (linear 0.02), scaled by 2^exposure, clipped to
[0, 1] and encoded with the sRGB transfer function, 8 bits per channel (for viewing only; the
linear tiles are not kept).

Labels are not drawn into the PNG (no font renderer inside the extension): a legend text file
(the PNG's path with .txt) lists the rows' presets and the columns' roughness values.

The PNG is written by `write_png` below (zlib + numpy, filter type 0), so the extension needs no
imaging library.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

NAME = "gallery"
HELP = "render every preset over roughness 0..1 into one contact-sheet PNG (Eevee, node group)"

BACKGROUND = 0.02  # linear grey behind the spheres


def add_arguments(p):
    p.add_argument("--hdri", required=True, help="equirect HDRI (EXR or .hdr)")
    p.add_argument("--out", required=True, help="output PNG path (a legend .txt is written beside)")
    p.add_argument("--size", type=int, default=48, help="tile width and height in pixels (48)")
    p.add_argument(
        "--roughness-steps", type=int, default=6, help="columns: roughness k/(K-1), k < K (6)"
    )
    p.add_argument("--presets", default="", help="comma-separated preset names (default: all)")
    p.add_argument("--exposure", type=float, default=0.0, help="exposure in stops (0)")
    p.add_argument("--samples", type=int, default=1, help="Eevee TAA samples per tile (1)")


def validate(args, presets):
    """Selected presets [(name, Preset)], after clear errors for bad arguments (before bpy)."""
    if not os.path.isfile(args.hdri):
        raise FileNotFoundError(f"HDRI not found: {args.hdri}")
    if not args.out.lower().endswith(".png"):
        raise ValueError(f"--out must name a .png file, got {args.out}")
    if not 4 <= args.size <= 1024:
        raise ValueError(f"--size must be between 4 and 1024 pixels, got {args.size}")
    if not 1 <= args.roughness_steps <= 64:
        raise ValueError(f"--roughness-steps must be between 1 and 64, got {args.roughness_steps}")
    if args.samples < 1:
        raise ValueError(f"--samples must be at least 1, got {args.samples}")
    if not np.isfinite(args.exposure):
        raise ValueError(f"--exposure must be finite, got {args.exposure}")
    names = [n.strip() for n in args.presets.split(",") if n.strip()] or list(presets)
    unknown = [n for n in names if n not in presets]
    if unknown:
        raise ValueError(f"unknown preset(s) {unknown}; known: {', '.join(presets)}")
    return [(n, presets[n]) for n in names]


def roughness_steps(k):
    """Column roughness values: k/(K-1) for K > 1, [0.5] for K = 1."""
    return [0.5] if k == 1 else [i / (k - 1) for i in range(k)]


def gap_for(size):
    return max(1, size // 16)


def contact_sheet(tiles, gap, background=BACKGROUND):
    """tiles (rows, cols, s, s, 4) premultiplied linear RGBA, row 0 = top -> (H, W, 3) float32.

    H = rows s + (rows + 1) gap, W = cols s + (cols + 1) gap; tiles composited over `background`.
    """
    tiles = np.asarray(tiles, np.float32)
    if tiles.ndim != 5 or tiles.shape[-1] != 4 or tiles.shape[2] != tiles.shape[3]:
        raise ValueError(f"tiles must be (rows, cols, s, s, 4), got {tiles.shape}")
    nr, nc, s = tiles.shape[:3]
    rgb = tiles[..., :3] + background * (1.0 - np.clip(tiles[..., 3:], 0.0, 1.0))
    step = s + gap
    grid = np.full((nr, step, nc, step, 3), background, np.float32)
    grid[:, :s, :, :s] = rgb.transpose(0, 2, 1, 3, 4)  # (rows, y, cols, x, 3)
    grid = grid.reshape(nr * step, nc * step, 3)
    sheet = np.pad(grid, ((gap, 0), (gap, 0), (0, 0)), constant_values=background)
    return sheet


def to_srgb8(linear, exposure=0.0):
    """Linear RGB -> 8-bit sRGB (IEC 61966-2-1 transfer), after 2^exposure and clipping to [0, 1].

    Non-finite values become 0.
    """
    x = np.nan_to_num(np.asarray(linear, np.float64), nan=0.0, posinf=0.0, neginf=0.0)
    x = np.clip(x * 2.0**exposure, 0.0, 1.0)
    s = np.where(x <= 0.0031308, 12.92 * x, 1.055 * x ** (1.0 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


def write_png(path, rgb8):
    """Write (H, W, 3) uint8, row 0 = top, as an 8-bit RGB PNG (filter 0 per row, zlib level 9)."""
    a = np.ascontiguousarray(rgb8, np.uint8)
    if a.ndim != 3 or a.shape[2] != 3 or a.shape[0] < 1 or a.shape[1] < 1:
        raise ValueError(f"write_png needs an (H, W, 3) uint8 image, got {a.shape}")
    h, w = a.shape[:2]
    raw = np.concatenate([np.zeros((h, 1), np.uint8), a.reshape(h, w * 3)], axis=1)

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)  # 8-bit, colour type 2 (RGB)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
    png += chunk(b"IDAT", zlib.compress(raw.tobytes(), 9)) + chunk(b"IEND", b"")
    with open(path, "wb") as f:
        f.write(png)
    return path


def legend_text(hdri, names, roughs, size, gap, exposure):
    lines = [
        f"gallery of {hdri}: probe sphere, Imageworks IBL node group, Eevee",
        f"tile {size} px, gap {gap} px, exposure {exposure:+g} stops, sRGB 8-bit",
        "columns (left to right) roughness: " + ", ".join(f"{r:.3g}" for r in roughs),
        "rows (top to bottom):",
    ]
    lines += [f"  {i + 1:2d}. {n}" for i, n in enumerate(names)]
    return "\n".join(lines) + "\n"


def grid_scene(materials, size, engine, samples=1, hdri=None):
    """Scene with one probe sphere per material, laid out like `contact_sheet` (needs bpy).

    Call `addon.blender.scene.reset()` before making the materials: this builds in the current
    (empty) scene.

    materials: rows x cols nested list of bpy materials. Every sphere is the probe's unit sphere
    seen by the probe's orthographic camera (view along +Y, 2 world units = `size` px), its
    centre on a tile's pixel-aligned centre, so each tile's pixels are the probe's pixels
    (addon/core/probe_reference.probe_pixels). Spheres are invisible to secondary rays
    (camera rays only), so with Cycles no sphere shadows or reflects another.
    """
    import bpy

    from ..blender import scene as bl_scene

    sc = bpy.context.scene  # the caller reset the file before making `materials`
    nr, nc = len(materials), len(materials[0])
    gap = gap_for(size)
    step = size + gap
    width, height = nc * step + gap, nr * step + gap
    unit = 2.0 / size  # world units per pixel
    # The probe's own sphere (scene.sphere_mesh, 512 x 256). A coarser 128 x 64 one (normals
    # within ~3e-4 rad) moved the reflected direction by ~0.03 degree, enough to put the one
    # pixel that sees a small sun's edge at rough 0.05 elsewhere: tools/sun_case.py measured
    # 17.3% relL2 there against 5.0% for the probe command.
    mesh = bl_scene.sphere_mesh("IW gallery sphere")
    mesh.materials.append(materials[0][0])
    for r, row in enumerate(materials):
        for c, mat in enumerate(row):  # one object per tile (not per pixel)
            obj = bpy.data.objects.new(f"IW gallery {r} {c}", mesh)
            sc.collection.objects.link(obj)
            obj.material_slots[0].link = "OBJECT"
            obj.material_slots[0].material = mat
            px = gap + c * step + size / 2.0
            pz = gap + r * step + size / 2.0
            obj.location = ((px - width / 2.0) * unit, 0.0, (height / 2.0 - pz) * unit)
            for flag in ("visible_diffuse", "visible_glossy", "visible_transmission"):
                setattr(obj, flag, False)
            obj.visible_shadow = False
            obj.visible_volume_scatter = False
    cam = bl_scene.add_camera(sc)
    cam.data.ortho_scale = max(width, height) * unit
    world_image = bpy.data.images.load(os.path.abspath(hdri)) if hdri else None
    bl_scene.set_world(sc, world_image)
    bl_scene.configure_render(sc, size, engine, samples)
    sc.render.resolution_x, sc.render.resolution_y = width, height
    return sc


def render_grid(sc, out, size, rows, cols):
    """Render the grid scene to the EXR `out` -> (rows, cols, size, size, 4) float32 tiles."""
    from ..blender import scene as bl_scene
    from ..core import exr

    bl_scene.render(sc, os.path.abspath(out))
    img = exr.read_exr(os.path.abspath(out))
    gap = gap_for(size)
    step = size + gap
    g = img[gap : gap + rows * step, gap : gap + cols * step, :4]
    g = g.reshape(rows, step, cols, step, 4)[:, :size, :, :size]
    return np.ascontiguousarray(g.transpose(0, 2, 1, 3, 4))


def group_materials(bake, params, **group_options):
    """Nested list (rows x cols) of node-group materials for parameter dicts (needs bpy).

    group_options go to addon.blender.probe.group_for_bake (e.g. lookup="reflection").
    """
    from ..blender import probe as bl_probe

    group = bl_probe.group_for_bake(bake, **group_options)[0]
    return [[bl_probe.material_with_group(group, p) for p in row] for row in params]


def render_tiles(hdri, presets, roughs, size, samples=1, progress=None):
    """(rows, cols, size, size, 4) float32 premultiplied linear RGBA tiles in ONE render."""
    import tempfile

    from ..blender import probe as bl_probe
    from ..blender import scene as bl_scene

    say = progress or (lambda m: None)
    say(f"baking the environment of {hdri}")
    bake = bl_probe.bake_from_hdri(hdri, progress)
    bl_scene.reset()
    params = [
        [
            {
                "Base Color": p.albedo,
                "Reflectivity": p.reflectivity,
                "Edge Tint": p.edgetint,
                "Roughness": rough,
            }
            for rough in roughs
        ]
        for _, p in presets
    ]
    sc = grid_scene(group_materials(bake, params), size, "eevee", samples, hdri)
    say(f"rendering {len(presets)} x {len(roughs)} tiles in one Eevee render")
    with tempfile.TemporaryDirectory() as tmp:
        return render_grid(sc, os.path.join(tmp, "sheet.exr"), size, len(presets), len(roughs))


def run(args):
    import time

    from ..presets import load_presets
    from . import progress

    chosen = validate(args, load_presets())
    roughs = roughness_steps(args.roughness_steps)
    t0 = time.perf_counter()
    tiles = render_tiles(args.hdri, chosen, roughs, args.size, args.samples, progress)
    gap = gap_for(args.size)
    sheet = contact_sheet(tiles, gap)
    write_png(args.out, to_srgb8(sheet, args.exposure))
    legend = os.path.splitext(args.out)[0] + ".txt"
    names = [n for n, _ in chosen]
    with open(legend, "w") as f:
        f.write(legend_text(args.hdri, names, roughs, args.size, gap, args.exposure))
    print(
        f"wrote {args.out}: {sheet.shape[1]}x{sheet.shape[0]} px, {len(names)} presets x "
        f"{len(roughs)} roughness, {time.perf_counter() - t0:.1f} s; legend {legend}"
    )
    return 0
