"""bench accuracy: the Eevee probe of the node group against the exact model, and Eevee's own BSDFs
against Cycles (issue 4, "Measured": accuracy against ground truth).

Part 1, the Imageworks node group (32 px, 1 TAA sample, improved variant) for four materials
(preset gold, preset copper, a plastic r 0.04 g 0 albedo (0.8, 0.3, 0.2), the talk's
semiconductor r 0.5 g 1 albedo 1) at rough 0.05 / 0.2 / 0.5 / 0.8 / 1.0, against the exact model
(addon/core/probe_reference.render_exact: visible-normal quadrature + hot-texel quadrature for
single scattering, exact texel sums for multiple scattering and diffuse). Beside it the split-sum
floor: the talk's method with exact ingredients (Karis 2013 prefilter at the pixel's R with
n = v = R, times the exact E_F, plus the reference's own multiple-scattering and diffuse
images), which is probe_reference.split_sum_floor without recomputing the zonal sums.

Part 2, Blender's own BSDFs: Metallic BSDF (physical conductor, the preset's n, k; multiscatter
GGX, Blender's default) for gold and copper, and Principled BSDF (dielectric, IOR 1.5, base colour
(0.8, 0.3, 0.2)), rendered by Eevee at its default 64 TAA samples and by Cycles (CPU, SVM,
`CYCLES_SAMPLES` samples, no adaptive sampling, no denoising, box filter 0.01 px so pixels are
point samples like the probe's), 48 px. The Cycles render is the reference.

All tiles of one engine and HDRI are rendered in one frame (addon/cli/gallery.grid_scene:
pixel-aligned probe spheres invisible to secondary rays), so the shader compiles once.

Figures (issue 4) over the sphere without the outermost ring: rel L2 = ||a - b|| / ||b|| and
MRE = mean |a - b| / (|b| + 1e-3 mean b).

Cost control: the reference uses zonal_height 64 (the lead's default is 128; the multiple and
diffuse lobes are as wide as a cosine lobe, and the hot texels' excess is summed at full
resolution: probe_reference.zonal_sources; tools/make_accuracy_docs.py prints the difference
from a 4x finer height on each HDRI) and is cached in build/accuracy_cache/ keyed by every
input and by the source of the reference's modules (REFERENCE_MODULES).
--quick: forest, gold and plastic, rough 0.2 and 1.0.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time

import numpy as np

HDRIS = ("forest", "city", "sunset", "courtyard", "interior", "night", "studio", "sunrise")
ROUGH = (0.05, 0.2, 0.5, 0.8, 1.0)
NATIVE_ROUGH = (0.05, 0.2, 0.5, 0.6, 0.8, 1.0)
SIZE = 32
NATIVE_SIZE = 48
EEVEE_DEFAULT_SAMPLES = 64
CYCLES_SAMPLES = 256
ZONAL_HEIGHT = 64
PLASTIC_ALBEDO = (0.8, 0.3, 0.2)
CACHE_DIR = os.path.join("build", "accuracy_cache")
#: reference() calls answered from / added to CACHE_DIR in this process
CACHE_STATS = {"hit": 0, "miss": 0}


def materials():
    """name -> (reflectivity, edgetint, albedo) RGB triples of the four test materials."""
    from ..presets import load_presets

    p = load_presets()
    return {
        "gold": (p["gold"].reflectivity, p["gold"].edgetint, p["gold"].albedo),
        "copper": (p["copper"].reflectivity, p["copper"].edgetint, p["copper"].albedo),
        "plastic": ((0.04,) * 3, (0.0,) * 3, PLASTIC_ALBEDO),
        "semiconductor": ((0.5,) * 3, (1.0,) * 3, (1.0,) * 3),
    }


def world_dir():
    """Blender's bundled studio-light HDRIs (needs bpy)."""
    import bpy

    found = bpy.utils.system_resource("DATAFILES", path=os.path.join("studiolights", "world"))
    if not found or not os.path.isdir(found):
        raise FileNotFoundError(f"bundled HDRIs not found (Blender datafiles: {found!r})")
    return found


#: The core modules the exact model's reference images are computed by (probe_reference and
#: what it imports): their source is part of the cache key, so an edit of any of them computes
#: the references again instead of reading images an older reference drew. (The training page
#: generated at e924636 from a cache keyed without it read studio's rung 5 at rough 0.2 at
#: 8.1 / 11.8%; the same commit with fresh references reads 3.3 / 10.0%: a stale entry is the
#: likely cause, which this key rules out.)
REFERENCE_MODULES = (
    "probe_reference",
    "ggx",
    "kulla_conty",
    "env/equirect",
    "env/luma",  # LUMA, the hot texels' luminance (env/lights.py is not the reference's)
    "fresnel",
    "model",
    "quadrature",
    "albedo",
)


def reference_code_hash():
    """sha256 (16 hex digits) of the REFERENCE_MODULES' source files."""
    core = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "core")
    h = hashlib.sha256()
    for name in REFERENCE_MODULES:
        with open(os.path.join(core, *name.split("/")) + ".py", "rb") as f:
            h.update(f.read())
    return h.hexdigest()[:16]


def _key(*parts):
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()[:20]


def reference(env, env_id, size, rough, r, g, rho, cache_dir=CACHE_DIR):
    """(exact, floor) probe images (size, size, 3) float32, cached on disk by every input."""
    from ..core import probe_reference as ref
    from ..core.albedo import albedo_ss
    from ..core.model import Lobes

    key = _key(env_id, size, rough, r, g, rho, ZONAL_HEIGHT, reference_code_hash())
    path = os.path.join(cache_dir, f"{key}.npz")
    if os.path.isfile(path):
        CACHE_STATS["hit"] += 1
        with np.load(path) as z:
            return z["exact"], z["floor"]
    CACHE_STATS["miss"] += 1
    exact, parts = ref.render_exact(env, size, rough, r, g, rho, zonal_height=ZONAL_HEIGHT)
    normals, rows, cols, _ = ref.probe_pixels(size)
    lobes = Lobes(rough, r, g, rho, "improved")
    _, _, mu_o = ref.local_frames(normals)
    refl = 2.0 * mu_o[:, None] * normals - ref.VIEW[None, :]
    pre = ref.prefiltered_at(env, refl, rough)
    n = mu_o.size
    e_f = albedo_ss(mu_o, rough, np.broadcast_to(lobes.r, (n, 3)), np.broadcast_to(lobes.g, (n, 3)))
    floor = parts["multiple"] + parts["diffuse"]
    floor[rows, cols] += (pre * e_f).astype(np.float32)
    os.makedirs(cache_dir, exist_ok=True)
    np.savez_compressed(path, exact=exact, floor=floor)
    return exact, floor


def env_of(path):
    """(sanitised env (H, W, 3) float32 as probe_reference expects, its id for the cache)."""
    import warnings

    from ..core.env import hdri as env_hdri

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # negative texels of the bundled EXRs, reported by bake
        env = env_hdri.prepare(path)[0]
    env = np.asarray(env, np.float32)
    return env, hashlib.sha256(env.tobytes()).hexdigest()[:16]


def group_tiles(path, mats, roughs, size, progress, lookup=None):
    """Eevee node-group tiles (n_mats, n_rough, size, size, 4), one render.

    lookup: None (the node group's default) or a name of node_groups.imageworks_ibl.LOOKUPS;
    "lobe" (rung 6) bakes one lobe row per roughness in `roughs` (all at least
    env/bake.LOBE_MIN_ROUGH, at most scene_needs.LOBE_MAX_ROWS of them), as the world's Quality
    "Lobe Levels" bakes the rows its materials use.
    """
    from ..blender import probe as bl_probe
    from ..blender import scene as bl_scene
    from . import gallery

    lobe_rough = tuple(roughs) if lookup == "lobe" else ()
    bake = bl_probe.bake_from_hdri(
        path, lights=None if lookup is None else lookup == "lights", lobe_rough=lobe_rough
    )
    bl_scene.reset()
    params = [
        [
            {"Base Color": rho, "Reflectivity": r, "Edge Tint": g, "Roughness": rough}
            for rough in roughs
        ]
        for (r, g, rho) in mats.values()
    ]
    options = {} if lookup is None else {"lookup": lookup}
    sc = gallery.grid_scene(
        gallery.group_materials(bake, params, **options), size, "eevee", 1, path
    )
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tiles = gallery.render_grid(sc, os.path.join(tmp, "g.exr"), size, len(mats), len(roughs))
    progress(
        f"node group ({lookup or 'default'} lookup): {len(mats) * len(roughs)} tiles in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    return tiles


def native_material(kind, rough, nk=None):
    """A Metallic (physical conductor, n, k) or Principled (dielectric) material (needs bpy)."""
    import bpy

    from ..blender import compat

    mat = bpy.data.materials.new(f"IW native {kind} {rough}")
    tree = compat.ensure_tree(mat)
    tree.nodes.clear()
    out = tree.nodes.new("ShaderNodeOutputMaterial")
    if kind == "principled":
        bsdf = tree.nodes.new("ShaderNodeBsdfPrincipled")
        bsdf.inputs["Base Color"].default_value = (*PLASTIC_ALBEDO, 1.0)
        bsdf.inputs["Metallic"].default_value = 0.0
        bsdf.inputs["IOR"].default_value = 1.5
        bsdf.inputs["Roughness"].default_value = rough
        tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    else:
        bsdf = tree.nodes.new("ShaderNodeBsdfMetallic")
        bsdf.fresnel_type = "PHYSICAL_CONDUCTOR"
        n, k = nk
        bsdf.inputs["IOR"].default_value = tuple(float(v) for v in n)
        bsdf.inputs["Extinction"].default_value = tuple(float(v) for v in k)
        bsdf.inputs["Roughness"].default_value = rough
        tree.links.new(bsdf.outputs["BSDF"], out.inputs["Surface"])
    return mat


NATIVE_ROWS = ("metallic gold", "metallic copper", "principled plastic")


def native_tiles(path, env_id, engine, roughs, size, progress, seed=0):
    """Tiles (3, n_rough, size, size, 4) of NATIVE_ROWS rendered by `engine` in one frame.

    Cached in CACHE_DIR by HDRI, engine, samples, seed, roughness and size (Blender's BSDFs do
    not depend on this repository's code).
    """
    from ..blender import scene as bl_scene
    from ..presets import load_presets
    from . import gallery

    p = load_presets()
    bl_scene.reset()
    mats = [
        [native_material("metallic", r, (p["gold"].n, p["gold"].k)) for r in roughs],
        [native_material("metallic", r, (p["copper"].n, p["copper"].k)) for r in roughs],
        [native_material("principled", r) for r in roughs],
    ]
    samples = EEVEE_DEFAULT_SAMPLES if engine == "eevee" else CYCLES_SAMPLES
    key = _key(env_id, engine, samples, seed, list(roughs), size, NATIVE_ROWS, "native-v1")
    cached = os.path.join(CACHE_DIR, f"{key}.npy")
    if os.path.isfile(cached):
        return np.load(cached)
    sc = gallery.grid_scene(mats, size, engine, samples, path)
    if engine == "cycles":
        sc.cycles.shading_system = False  # plain BSDFs fit SVM (OSL is only for the node group)
        sc.cycles.seed = int(seed)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        tiles = gallery.render_grid(sc, os.path.join(tmp, "n.exr"), size, len(mats), len(roughs))
    progress(f"{engine} native BSDFs: {samples} samples, {time.perf_counter() - t0:.1f} s")
    os.makedirs(CACHE_DIR, exist_ok=True)
    np.save(cached, tiles)
    return tiles


#: Node-group columns, one per rung: (row field, lookup, heading). Rows also get "eevee", a copy
#: of the default rung's figures (node_groups/imageworks_ibl.DEFAULT_LOOKUP).
RUNGS = (
    ("plain", "reflection", "rung 1 (along R)"),
    ("dominant", "dominant", "rung 2 (dominant direction)"),
    ("fitted", "fitted", "rung 4 (fitted lookups)"),
    ("lights", "lights", "rung 5 (lights + fitted lookups)"),
)


#: Rung 6 (lookup "lobe", rows only at rough >= env/bake.LOBE_MIN_ROUGH): not on the pages'
#: grid, which holds rough 0.05; tools/lobe_accuracy.py measures it on its own.
LOBE_RUNG = ("lobe", "lobe", "rung 6 (lobe levels)")


def default_field():
    from node_groups import imageworks_ibl

    return next(f for f, lk, _ in RUNGS if lk == imageworks_ibl.DEFAULT_LOOKUP)


def measure(hdris, roughs, mat_names=None, native=True, progress=print, keep=(), rungs=RUNGS):
    """Rows of figures and kept images.

    Returns (group_rows, native_rows, images): group_rows are dicts hdri, material, rough,
    eevee (rel_l2, mre) with the group's default lookup, plain (rel_l2, mre) with the lookup
    along R (rung 1), floor (rel_l2, mre), ref_s; native_rows dicts hdri, bsdf, rough, eevee
    (rel_l2, mre) against Cycles, noise (rel_l2, mre) of a second Cycles seed against the first;
    images[(hdri, material, rough)] = (eevee, exact, floor) for
    the (hdri, material, rough) in `keep`. native: True (every HDRI), False, or HDRI names.
    rungs: the node-group columns rendered (a subset of RUNGS that holds the default rung).
    """
    from ..core import probe_reference as ref

    mats = materials()
    if mat_names:
        mats = {k: mats[k] for k in mat_names}
    wd = world_dir()
    group_rows, native_rows, images = [], [], {}
    for name in hdris:
        path = name if os.path.isabs(name) else os.path.join(wd, f"{name}.exr")
        name = os.path.basename(name)[:-4] if os.path.isabs(name) else name
        env, env_id = env_of(path)
        tiles = {
            f: group_tiles(path, mats, roughs, SIZE, progress, lookup=lk) for f, lk, _ in rungs
        }
        for i, (mat, (r, g, rho)) in enumerate(mats.items()):
            for j, rough in enumerate(roughs):
                t0 = time.perf_counter()
                exact, floor = reference(env, env_id, SIZE, rough, r, g, rho)
                eevee = tiles[default_field()][i, j, :, :, :3]
                row = {"hdri": name, "material": mat, "rough": rough}
                for field, _, _ in rungs:
                    row[field] = ref.metrics(tiles[field][i, j, :, :, :3], exact)
                row["eevee"] = row[default_field()]
                row["floor"] = ref.metrics(floor, exact)
                row["ref_s"] = time.perf_counter() - t0
                group_rows.append(row)
                if (name, mat, rough) in keep:
                    images[(name, mat, rough)] = (eevee, exact, floor)
                cells = ", ".join(f"{f} {_pct(row[f])}%" for f, _, _ in rungs)
                progress(
                    f"{name} {mat} {rough:.2f}: {cells}, floor {_pct(row['floor'])}% "
                    f"(reference {row['ref_s']:.0f} s)"
                )
        if native is True or (native and name in native):
            ev = native_tiles(path, env_id, "eevee", NATIVE_ROUGH, NATIVE_SIZE, progress)
            cy = native_tiles(path, env_id, "cycles", NATIVE_ROUGH, NATIVE_SIZE, progress)
            # a second Cycles render with another seed: the reference's own noise
            cy2 = native_tiles(path, env_id, "cycles", NATIVE_ROUGH, NATIVE_SIZE, progress, seed=1)
            for i, bsdf in enumerate(NATIVE_ROWS):
                for j, rough in enumerate(NATIVE_ROUGH):
                    a = ref.metrics(ev[i, j, :, :, :3], cy[i, j, :, :, :3])
                    noise = ref.metrics(cy2[i, j, :, :, :3], cy[i, j, :, :, :3])
                    native_rows.append(
                        {"hdri": name, "bsdf": bsdf, "rough": rough, "eevee": a, "noise": noise}
                    )
                    if (name, bsdf, rough) in keep:
                        images[(name, bsdf, rough)] = (ev[i, j, :, :, :3], cy[i, j, :, :, :3])
    return group_rows, native_rows, images


def _pct(pair):
    return f"{100 * pair[0]:.1f} / {100 * pair[1]:.1f}"


def group_table(rows, rungs=RUNGS):
    """Markdown: one line per (hdri, material, rough)."""
    heads = " | ".join(f"Eevee, {h}" for _, _, h in rungs)
    out = [
        f"| HDRI | material | rough | {heads} | split-sum floor (exact, along R) |",
        "|---|---|---:|" + "---:|" * (len(rungs) + 1),
    ]
    for r in rows:
        cells = " | ".join(_pct(r[f]) for f, _, _ in rungs)
        out.append(
            f"| {r['hdri']} | {r['material']} | {r['rough']:.2f} | {cells} | {_pct(r['floor'])} |"
        )
    return "\n".join(out)


def summary_table(rows, rungs=RUNGS):
    """Markdown: per material and rough, over the HDRIs: median rel L2 / median MRE (max of
    the two figures' maxima) for every rung and the floor."""
    heads = " | ".join(h for _, _, h in rungs)
    out = [
        f"| material | rough | HDRIs | {heads} | split-sum floor |",
        "|---|---:|---:|" + "---:|" * (len(rungs) + 1),
    ]
    keys = []
    for r in rows:
        if (r["material"], r["rough"]) not in keys:
            keys.append((r["material"], r["rough"]))
    for mat, rough in keys:
        sel = [r for r in rows if r["material"] == mat and r["rough"] == rough]
        cells = []
        for field in [f for f, _, _ in rungs] + ["floor"]:
            v = 100 * np.array([r[field] for r in sel])
            cells.append(f"{np.median(v[:, 0]):.1f} / {np.median(v[:, 1]):.1f} ({v.max():.1f})")
        out.append(f"| {mat} | {rough:.2f} | {len(sel)} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def native_table(rows):
    out = [
        "| HDRI | Blender BSDF | rough | Eevee vs Cycles: rel L2 / MRE (%) "
        "| Cycles seed 1 vs seed 0 (%) |",
        "|---|---|---:|---:|---:|",
    ]
    for r in rows:
        out.append(
            f"| {r['hdri']} | {r['bsdf']} | {r['rough']:.2f} | {_pct(r['eevee'])} "
            f"| {_pct(r['noise'])} |"
        )
    return "\n".join(out)


def run(args, progress):
    hdris = ("forest",) if args.quick else HDRIS[:3]
    roughs = (0.2, 1.0) if args.quick else ROUGH
    names = ("gold", "plastic") if args.quick else None
    t0 = time.perf_counter()
    group_rows, native_rows, _ = measure(hdris, roughs, names, progress=progress)
    print(f"Eevee node-group probe ({SIZE} px, 1 TAA sample) vs the exact model")
    print(group_table(group_rows))
    print()
    print(summary_table(group_rows))
    print()
    print(
        f"Blender's BSDFs, Eevee ({EEVEE_DEFAULT_SAMPLES} TAA samples) vs Cycles "
        f"({CYCLES_SAMPLES} samples), {NATIVE_SIZE} px"
    )
    print(native_table(native_rows))
    print(f"\ntotal {time.perf_counter() - t0:.0f} s")
    return 0
