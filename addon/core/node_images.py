"""The image set the `Imageworks IBL` node group samples, as numpy arrays (bpy-free).

node_images(bake, lut_dir) -> (images, layout)
  images: {key: (H, W, 4) float32, Blender orientation (array row 0 = bottom image row)}
    lut:ggx_E, lut:ggx_E_avg, lut:F_avg, lut:D0      shipped tables (luts/, luts.load_luts)
    lut:EF_basis, lut:EF_coeff                       rank-4 E_F basis (ef_basis.py)
    lut:mix_full, lut:mix_residual                   fitted lookup pairs (lookup_mix.py)
    env:spec_atlas prefiltered single-scatter levels shelf-packed (default sampling)
    env:spec_dir   (1, L) directory: texel l = (x0, y0, width, height) of level l's tile;
                   (2, L) with the light-free copies of a bake with lights (row 1, the top)
    env:spec:<l>   level l alone, for Environment Texture Linear (specular_sampling
                   "environment")
    env:lights     (1, 3 L) extracted lights (bakes with lights only; lights_image)
    env:M          atlas of the M(n; rough) levels, level l in texel rows [l H, (l + 1) H)
    env:Q          Q(n; rough_i, r_k) by colour channel: tile (x = c W, y = i H), RGBA = the r
                   slices k = 0..3 of channel c (q_atlas)
    env:lobe       rung 6's lobe levels (bakes with EnvConfig.lobe_rough only; lobe_atlas)
  layout: the sizes and roughness/reflectivity axes node_groups.imageworks_ibl.build() needs.

`bake` follows the environment-bake contract (addon/core/env/bake.py EnvBake): lists of (H, W, 3)
equirect images with row 0 = TOP (+Z), as exr.read_exr returns them; they are flipped here.
M and Q levels must lie on uniform axes (first value + step), each level with one size.
"""

from __future__ import annotations

import numpy as np

from . import ef_basis, light_shading, lookup_mix, luts


class LayoutError(ValueError):
    """The environment bake does not have a layout the node group can address."""


def _rgba(img):
    a = np.asarray(img, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] not in (3, 4):
        raise LayoutError(f"expected an (H, W, 3|4) image, got shape {a.shape}")
    if a.shape[2] == 3:
        a = np.concatenate([a, np.ones(a.shape[:2] + (1,), np.float32)], axis=2)
    return np.ascontiguousarray(a)


def uniform_axis(values, what):
    """(first, step) of a uniformly spaced, increasing axis (step 1 for a single value)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    if v.size == 0:
        raise LayoutError(f"{what}: empty axis")
    if v.size == 1:
        return float(v[0]), 1.0
    steps = np.diff(v)
    if np.any(steps <= 0) or np.ptp(steps) > 1e-6 * max(1.0, abs(steps[0])):
        raise LayoutError(f"{what}: the node group needs a uniform increasing axis, got {v}")
    return float(v[0]), float(steps[0])


def _same_size(images, what):
    shapes = {np.asarray(im).shape[:2] for im in images}
    if len(shapes) != 1:
        raise LayoutError(f"{what}: all levels must have one size, got {sorted(shapes)}")
    return shapes.pop()


def lut_images(lut_dir=None):
    """The table images (Blender orientation, RGBA float32) and their shapes."""
    lut_dir = lut_dir or luts.default_lut_dir()
    arrays, manifest = luts.load_luts(lut_dir)
    basis = ef_basis.load(lut_dir)
    images = {f"lut:{k}": _rgba(arrays[k]) for k in ("ggx_E", "ggx_E_avg", "F_avg", "D0")}
    images.update({f"lut:{k}": _rgba(basis[k]) for k in ("EF_basis", "EF_coeff")})
    for name, table in lookup_mix.load(lut_dir).items():
        images[f"lut:mix_{name}"] = lookup_mix.table_image(table)
    d0 = manifest["tables"]["D0"]
    shapes = {k.split(":")[1]: v.shape[:2] for k, v in images.items()}
    shapes["mix_n_mu"] = len(lookup_mix.MU_NODES)
    shapes["D0_n_mu"] = int(d0["slices"]["width"])
    shapes["D0_n_r"] = int(d0["slices"]["axis"]["count"])
    return images, shapes


def q_atlas(rows):
    """Q packed by colour channel: tile (x = channel c, y = roughness level i) holds, in its
    RGBA, channel c of the (up to 4) reflectivity slices Q(n; rough_i, r_k), k = 0..3.

    One Closest lookup per channel and level then returns all slices of that channel, which the
    group weighs by the channel's own hat weights in r (zeros pad missing slices).
    """
    h, w = np.asarray(rows[0][0]).shape[:2]
    out = np.zeros((len(rows) * h, 3 * w, 4), np.float32)
    for i, row in enumerate(rows):
        for k, im in enumerate(row):
            flipped = np.asarray(im, np.float32)[::-1]
            for c in range(3):
                out[i * h : (i + 1) * h, c * w : (c + 1) * w, k] = flipped[..., c]
    return out


def specular_atlas(levels, free=None):
    """The levels shelf-packed into one image, and the directory of their tiles.

    Tiles are placed by decreasing height, left to right on shelves as wide as the widest tile,
    shelves stacked bottom-up (Blender orientation); each tile keeps its own texels, so the
    lookup (equirect_taps, tile offsets from the directory) is unchanged. Returns (atlas
    (H, W, 4), directory (rows, L, 4) with texel l = (x0, y0, W_l, H_l) in texels). Unused
    atlas texels are 0. free (EnvBake.specular_free): per level a light-free copy or None;
    with it the directory has a second row (the top one), texel l = the copy's tile, or level
    l's own where it has none.
    """
    free = list(free) if free is not None else []
    extra = [(lev, img) for lev, img in enumerate(free) if img is not None]
    tiles = [_rgba(np.asarray(img)[::-1]) for img in list(levels) + [im for _, im in extra]]
    width = max(t.shape[1] for t in tiles)
    order = sorted(range(len(tiles)), key=lambda i: (-tiles[i].shape[0], i))
    places, shelf_y, shelf_h, x = {}, 0, 0, 0
    for i in order:
        h, w = tiles[i].shape[:2]
        if x + w > width:
            shelf_y, shelf_h, x = shelf_y + shelf_h, 0, 0
        places[i] = (x, shelf_y)
        x, shelf_h = x + w, max(shelf_h, h)
    height = shelf_y + shelf_h
    atlas = np.zeros((height, width, 4), np.float32)
    n = len(levels)
    directory = np.zeros((2 if extra else 1, n, 4), np.float32)
    for i, t in enumerate(tiles):
        x0, y0 = places[i]
        atlas[y0 : y0 + t.shape[0], x0 : x0 + t.shape[1]] = t
        if i < n:
            directory[:, i] = (x0, y0, t.shape[1], t.shape[0])
        else:
            directory[1, extra[i - n][0]] = (x0, y0, t.shape[1], t.shape[0])
    return atlas, directory


def lobe_atlas(rows):
    """Rung 6's rows (env/bake.LobeRow) in one image: row i (height H_i, from texel row y0_i)
    holds, for set s (0 plain, 1 grazing), theta node q (q = 0 at mu_o = 1, lobe_levels.mu_nodes
    descending) and orientation j, its (2 H_i x H_i) tile at x = j 2 H_i, y = y0_i + (s M + q)
    H_i (Blender orientation). Returns (atlas (H, W, 4), layout "lobe")."""
    first = rows[0].plain
    m_count, j_count = first.values.shape[:2]
    for row in rows:
        if row.plain.values.shape[:2] != (m_count, j_count) or row.grazing.values.shape != (
            row.plain.values.shape
        ):
            raise LayoutError("every lobe row needs the same orientations and mu nodes")
        if not np.allclose(row.plain.mu, first.mu):
            raise LayoutError("every lobe row needs the same mu nodes")
    theta = np.arccos(np.clip(first.mu, -1.0, 1.0))[::-1]
    if theta[0] > 1e-9 or np.ptp(np.diff(theta)) > 1e-9:
        raise LayoutError("lobe levels need mu nodes uniform in theta_o from mu_o = 1")
    width = max(j_count * 2 * row.plain.height for row in rows)
    height = sum(2 * m_count * row.plain.height for row in rows)
    atlas = np.zeros((height, width, 4), np.float32)
    atlas[..., 3] = 1.0
    meta, y0 = [], 0
    for row in rows:
        h = row.plain.height
        for s, levels in enumerate((row.plain, row.grazing)):
            for q in range(m_count):
                for j in range(j_count):
                    y = y0 + (s * m_count + q) * h
                    tile = levels.values[m_count - 1 - q, j][::-1]
                    atlas[y : y + h, j * 2 * h : (j + 1) * 2 * h, :3] = tile
        meta.append(
            {"rough": float(row.rough), "height": int(h), "y0": int(y0), "gates": row.gates}
        )
        y0 += 2 * m_count * h
    layout = {
        "rows": meta,
        "orients": int(j_count),
        "mu_count": int(m_count),
        "theta_step": float(theta[1] - theta[0]),
        "width": int(width),
        "height": int(height),
    }
    return atlas, layout


def lights_image(lights):
    """(1, 3 L, 4) float32: texel 3j = (direction, spread), 3j + 1 = (RGB power, from level),
    3j + 2 = (major axis, aspect) of light j (light_shading.lights_array rows; the solid angle
    is not read by the group)."""
    arr = light_shading.as_array(lights)
    a = light_shading.AXIS
    cols = [0, 1, 2, 3, 4, 5, 6, light_shading.FROM_LEVEL, a, a + 1, a + 2, light_shading.ASPECT]
    per = light_shading.TEXELS_PER_LIGHT
    return arr[:, cols].reshape(1, per * arr.shape[0], 4).astype(np.float32)


def env_images(bake, specular_sampling="atlas"):
    """Environment images and the layout part that describes them.

    specular_sampling "atlas" (default): the levels in one atlas read with Closest taps and
    manual bilinear (exact); "environment": one image per level for Environment Texture Linear
    (the GPU's bilinear filter; measured coarse on llvmpipe, docs/node_group.md).
    """
    images = {}
    rough = [float(x) for x in bake.specular_rough]
    if len(rough) != len(bake.specular) or bool(np.any(np.diff(rough) <= 0)):
        raise LayoutError(f"specular_rough must increase, one per level: {rough}")
    if specular_sampling == "atlas":
        free = getattr(bake, "specular_free", None)
        atlas, directory = specular_atlas(bake.specular, free)
        images["env:spec_atlas"], images["env:spec_dir"] = atlas, directory
        spec_layout = {"width": atlas.shape[1], "height": atlas.shape[0]}
        if directory.shape[0] == 2:
            spec_layout["free_rough"] = float(bake.lights_free_rough)
    elif specular_sampling == "environment":
        for lev, img in enumerate(bake.specular):
            images[f"env:spec:{lev}"] = _rgba(np.asarray(img)[::-1])
        spec_layout = None
    else:
        raise ValueError(
            f"unknown specular sampling {specular_sampling!r}: use 'atlas' or 'environment'"
        )

    h, w = _same_size(bake.multiple, "multiple")
    m0, mstep = uniform_axis(bake.multiple_rough, "multiple_rough")
    images["env:M"] = np.concatenate([_rgba(np.asarray(im)[::-1]) for im in bake.multiple], 0)
    multiple = {"width": w, "height": h, "levels": len(bake.multiple), "rough0": m0}
    multiple["rough_step"] = mstep

    rows = [list(row) for row in bake.diffuse]
    qh, qw = _same_size([im for row in rows for im in row], "diffuse")
    q0, qstep = uniform_axis(bake.diffuse_rough, "diffuse_rough")
    r0, rstep = uniform_axis(bake.diffuse_r, "diffuse_r")
    if len(rows) != len(bake.diffuse_rough) or any(len(r) != len(bake.diffuse_r) for r in rows):
        raise LayoutError("diffuse must be a [rough][r] grid matching diffuse_rough, diffuse_r")
    if len(rows[0]) > 4:
        raise LayoutError(f"the node group packs at most 4 reflectivity slices, got {len(rows[0])}")
    images["env:Q"] = q_atlas(rows)
    diffuse = {"width": qw, "height": qh, "n_rough": len(rows), "n_r": len(rows[0])}
    diffuse.update(rough0=q0, rough_step=qstep, r0=r0, r_step=rstep)
    layout = {"specular_rough": rough, "multiple": multiple, "diffuse": diffuse}
    layout["specular_sampling"] = specular_sampling
    lights = getattr(bake, "lights", None)
    layout["lights"] = 0 if lights is None else int(np.asarray(lights).shape[0])
    layout["light_texels"] = light_shading.TEXELS_PER_LIGHT
    if layout["lights"]:
        images["env:lights"] = lights_image(lights)
    if spec_layout is not None:
        layout["specular_atlas"] = spec_layout
    lobe = getattr(bake, "lobe", None)
    if lobe:
        images["env:lobe"], layout["lobe"] = lobe_atlas(lobe)
        for meta in layout["lobe"]["rows"]:  # one gate per light row (padding rows: shaded)
            gates = np.ones(layout["lights"])
            gates[: len(meta["gates"])] = meta["gates"][: layout["lights"]]
            meta["gates"] = [float(x) for x in gates]
    return images, layout


def node_images(bake, lut_dir=None, specular_sampling="atlas"):
    """Every image of the node group and its layout (see the module docstring)."""
    images, shapes = lut_images(lut_dir)
    env, layout = env_images(bake, specular_sampling)
    images.update(env)
    layout["lut"] = shapes
    return images, layout
