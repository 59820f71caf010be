"""Blender tier: probe renders of the node group against its numpy evaluation (issue 4).

Few, small renders (32 px), one bpy process. Every texture the group reads is sampled with
Closest taps and manual bilinear, so the only tolerance left is the film's precision (Eevee:
half float) and float32 shader maths; test_sampling_facts re-measures the facts this relies on.
"""

import os
import tempfile
from types import SimpleNamespace

import numpy as np
import pytest

pytestmark = pytest.mark.blender

SIZE = 32
#: Eevee: its film is half float, up to one half ulp (2^-10 = 9.8e-4 relative, BLENDER_NOTES 4.1),
#: plus float32 shader maths. Measured max 9.5e-4, mean 3.6e-4 (bpy 5.0.1, llvmpipe) with
#: high-quality normals; with Blender's default 10-bit mesh normals it was 2.1e-3.
EEVEE_RTOL = 1.2e-3
#: Cycles: float32 film and maths; the pixel centre is jittered inside the 0.01-px box filter.
#: Measured max 1.2e-4, mean 2.4e-5.
CYCLES_RTOL = 5e-4
#: Cycles with rung 5's lights (see test_fitted_rungs_render_as_evaluated).
CYCLES_LIGHTS_RTOL = 1e-3
#: Eevee with rung 5's lights: the interpolated normal of the probe's sphere (512 x 256
#: segments: (2 pi / 512)^2 / 8 = 1.9e-5 rad between vertices, plus float32) moves a pixel on a
#: light's steep highlight by slope x this, slope = the relative change of the numpy
#: evaluation per radian of normal (normal_slope). Measured (the test prints it with -s): the
#: lights render's worst pixel has slope 9.1 per radian, the median pixel 0.77.
NORMAL_ERR = 5e-5


def smooth_bake():
    """A stand-in EnvBake (env-bake contract) of smooth positive maps, row 0 = top."""
    from addon.core.env.equirect import directions

    def img(h, a, b, c):
        d = directions(h, 2 * h)
        val = 1.0 + a * d[..., 0] + b * d[..., 2] + c * d[..., 1] * d[..., 0]
        return np.stack([val, 0.8 * val + 0.1 * d[..., 2], 1.2 - 0.3 * d[..., 1]], -1)

    spec = [
        img(h, 0.5, 0.3 - 0.02 * i, 0.2) for i, h in enumerate((64, 64, 32, 32, 16, 16, 16, 16, 16))
    ]
    return SimpleNamespace(
        specular=[s.astype(np.float32) for s in spec],
        specular_rough=[i / 8 for i in range(9)],
        multiple=[img(16, 0.3, 0.2 + 0.01 * i, 0.1).astype(np.float32) for i in range(8)],
        multiple_rough=[i / 7 for i in range(8)],
        diffuse=[
            [img(16, 0.2 + 0.05 * k, 0.1 * i, 0.05).astype(np.float32) for k in range(4)]
            for i in range(4)
        ],
        diffuse_rough=[i / 3 for i in range(4)],
        diffuse_r=[k / 3 for k in range(4)],
    )


PARAMS = {
    "Base Color": (0.8, 0.5, 0.2),
    "Reflectivity": (0.5, 0.3, 0.9),
    "Edge Tint": (0.4, 0.7, 0.2),
    "Roughness": 0.37,
}


def expected(arrays, graph, size):
    from addon.blender.scene import pixel_geometry, rim_free_mask

    normals, inside = pixel_geometry(size)
    # Leave out the outermost ring at the silhouette (the polygonal rim, issue 4).
    core = rim_free_mask(size)
    return evaluate_at(arrays, graph, normals[core]), core, inside


def evaluate_at(arrays, graph, n):
    """The numpy evaluation of the group's Color at PARAMS for normals n (P, 3), viewed along
    +y as in the probe."""
    from addon.blender.probe import numpy_color

    return numpy_color(graph, arrays, PARAMS, n)


def normal_slope(arrays, graph, core, step=1e-4, tries=4, seed=0):
    """Per pixel of core, the largest relative change of the numpy evaluation per radian when
    the normal tilts by step in one of a few seeded random tangent directions."""
    normals = expected_normal(core)
    base = evaluate_at(arrays, graph, normals)
    rng = np.random.default_rng(seed)
    slope = np.zeros(len(normals))
    for _ in range(tries):
        d = rng.normal(size=normals.shape)
        d -= np.sum(d * normals, -1)[:, None] * normals
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        tilted = normals + step * d
        tilted /= np.linalg.norm(tilted, axis=1, keepdims=True)
        change = np.abs(evaluate_at(arrays, graph, tilted) - base) / np.abs(base)
        slope = np.maximum(slope, change.max(-1) / step)
    return slope


def expected_normal(core):
    from addon.blender.scene import pixel_geometry

    return pixel_geometry(SIZE)[0][core]


@pytest.fixture(scope="module")
def bake():
    return smooth_bake()


@pytest.mark.parametrize("engine,rtol", [("eevee", EEVEE_RTOL), ("cycles", CYCLES_RTOL)])
def test_probe_matches_numpy_evaluation(bake, engine, rtol):
    from addon.blender import probe

    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, f"probe_{engine}.exr")
        pixels, arrays, graph = probe.render_probe(bake, PARAMS, SIZE, engine, out)
    want, core, inside = expected(arrays, graph, SIZE)
    got = pixels[core][:, :3]
    rel = np.abs(got - want) / np.abs(want)
    worst = np.unravel_index(rel.argmax(), rel.shape)
    print(engine, "max rel", rel.max(), "mean rel", rel.mean(), "p99", np.percentile(rel, 99))
    print("worst pixel normal", expected_normal(core)[worst[0]], "channel", worst[1])
    assert rel.max() < rtol, (engine, rel.max())
    # Film transparent: alpha 1 on the sphere, 0 outside it.
    assert np.all(pixels[core][:, 3] > 0.999)
    corner = ~inside
    assert np.all(pixels[corner][:, 3] < 1e-3)


def lit_bake(free=False, rows=2):
    """The smooth stand-in plus two extracted lights (light_shading.lights_array rows), the second
    elongated: rung 5.
    free: also light-free copies of levels 1-3 (other smooth maps), which the table rows from
    rough 0.4 on read with every gate open (PARAMS' 0.37 blends row 0.3, as scheduled, and row
    0.4, light-free). rows > 2: as many lights in all, the others dimmer small lights around
    the sphere (the bake's largest lights array: env/bake.MAX_LIGHT_ROWS)."""
    from addon.core import light_shading
    from addon.core.env.equirect import directions

    b = smooth_bake()
    d = np.array([[0.3, -0.8, 0.52], [-0.6, -0.3, -0.74]])
    b.lights = np.zeros((2, light_shading.COLUMNS))
    b.lights[:, light_shading.FROM_LEVEL] = (0, 3)  # the second is scheduled: gate 0.2-1
    b.lights[:, :3] = d / np.linalg.norm(d, axis=1, keepdims=True)
    b.lights[:, 3] = (0.02, 0.15)  # spread (rad)
    b.lights[:, 4:7] = ((5.0, 4.0, 3.0), (1.0, 2.0, 0.5))
    b.lights[:, 7] = (1e-3, 0.07)
    # the sun is round (no axis); the softbox is elongated (aspect 0.4, the .IW Light shape path)
    axis = np.cross(b.lights[1, :3], [0.0, 0.0, 1.0])
    b.lights[1, light_shading.AXIS : light_shading.AXIS + 3] = axis / np.linalg.norm(axis)
    b.lights[:, light_shading.ASPECT] = (1.0, 0.4)
    if rows > 2:
        more = np.zeros((rows - 2, light_shading.COLUMNS))
        az = np.linspace(0.0, 2.0 * np.pi, rows - 2, endpoint=False) + 0.4
        more[:, :3] = np.stack([np.cos(az) * 0.8, np.sin(az) * 0.8, np.full_like(az, 0.6)], 1)
        more[:, 3] = 0.03
        more[:, 4:7] = (0.8, 0.7, 0.6)
        more[:, 7] = 3e-3
        more[:, light_shading.ASPECT] = 1.0
        b.lights = np.concatenate([b.lights, more])
    if free:
        b.specular_free = [None] * len(b.specular)
        for i in (1, 2, 3):
            h = b.specular[i].shape[0]
            d = directions(h, 2 * h)
            val = 0.6 + 0.3 * d[..., 1] - 0.2 * d[..., 0] * d[..., 2]
            b.specular_free[i] = np.stack([val, 1.1 * val, 0.9 - 0.1 * d[..., 0]], -1).astype(
                np.float32
            )
        b.lights_free_rough = 0.4
    return b


def test_the_most_lights_a_bake_makes_link_and_render_in_eevee():
    """env/bake.MAX_LIGHT_ROWS lights: the material's uniform block holds every light's node
    constants (8 overflowed Eevee's 64 KiB: "Uniform block node_tree too big (68912/65536)"),
    and the render matches the group's numpy evaluation within the rung-5 tolerance of the
    test below (a shader that failed to link renders no sphere)."""
    from addon.blender import probe
    from addon.core.env import bake as env_bake

    bake = lit_bake(rows=env_bake.MAX_LIGHT_ROWS)
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "probe_eevee_most_lights.exr")
        pixels, arrays, graph = probe.render_probe(
            bake, PARAMS, SIZE, "eevee", out, lookup="lights"
        )
    assert arrays["env:lights"].shape[1] == 3 * env_bake.MAX_LIGHT_ROWS
    want, core, _ = expected(arrays, graph, SIZE)
    rel = np.abs(pixels[core][:, :3] - want) / np.abs(want)
    print(f"eevee {env_bake.MAX_LIGHT_ROWS} lights max rel", rel.max(), "mean rel", rel.mean())
    slope = normal_slope(arrays, graph, core)
    assert (rel - (EEVEE_RTOL + NORMAL_ERR * slope[:, None])).max() < 0.0, rel.max()


@pytest.mark.parametrize("lookup", ["fitted", "lights", "lights-free"])
@pytest.mark.parametrize("engine,rtol", [("eevee", EEVEE_RTOL), ("cycles", CYCLES_RTOL)])
def test_fitted_rungs_render_as_evaluated(engine, rtol, lookup):
    """Rungs 4 and 5 (two fitted lookups; lights through .IW Light plus the residual's pair)
    in Eevee and Cycles: the same film-precision tolerance as the default rung. lights-free:
    rung 5 on a bake with light-free copies, which a pixel at PARAMS' roughness reads."""
    from addon.blender import probe

    bake = lit_bake(free=lookup == "lights-free")
    lookup = lookup.removesuffix("-free")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, f"probe_{engine}_{lookup}.exr")
        pixels, arrays, graph = probe.render_probe(bake, PARAMS, SIZE, engine, out, lookup=lookup)
    want, core, _ = expected(arrays, graph, SIZE)
    rel = np.abs(pixels[core][:, :3] - want) / np.abs(want)
    print(engine, lookup, "max rel", rel.max(), "mean rel", rel.mean())
    if engine == "cycles" and lookup == "lights":
        # The lights' highlights are steeper than the smooth maps, so Cycles' pixel jitter
        # inside the 0.01 px filter moves them more: measured max 6.9e-4 (mean 5e-5); 8.9e-4
        # (mean 5.6e-5) since the softbox is elongated (aspect 0.4).
        rtol = CYCLES_LIGHTS_RTOL
    if engine == "eevee" and lookup == "lights":
        # ... and Eevee's interpolated normals (NORMAL_ERR): per pixel, film and maths plus
        # the highlight's slope times the normal's error. Measured max 1.08e-3 (slope 9.1 at
        # that pixel), mean 3.8e-4; at 1fab40e, with the table fitted before the anisotropic
        # widening, 1.29e-3, over the flat 1.2e-3. With the softbox elongated (aspect 0.4):
        # max 1.15e-3 (slope 7.5 at that pixel), mean 3.8e-4.
        slope = normal_slope(arrays, graph, core)
        worst = rel.max(-1).argmax()
        print("slope per rad: worst pixel", slope[worst], "median", np.median(slope))
        rtol = rtol + NORMAL_ERR * slope[:, None]
    excess = rel - rtol
    assert excess.max() < 0.0, (engine, lookup, rel.max(), excess.max())


def lobe_bake():
    """lit_bake plus rung 6's rows at rough 0.3 and 0.45 (PARAMS' 0.37 blends both), lobe levels
    of a smooth map (lobe_levels.bake_sets at 16 x 32, 8 orientations, 4 theta nodes): the
    first keeps the sun in its levels (gate 0), the second shades both lights."""
    from addon.core import lookup_mix
    from addon.core.env import bake as env_bake
    from addon.core.env import lobe_levels
    from addon.core.env.equirect import directions

    b = lit_bake()
    d = directions(32, 64)
    val = 1.0 + 0.5 * d[..., 0] + 0.3 * d[..., 2] + 0.2 * d[..., 1] * d[..., 0]
    env = np.stack([val, 0.8 * val + 0.1 * d[..., 2], 1.2 - 0.3 * d[..., 1]], -1)
    rows = []
    for rough, gates in ((0.3, (0.0, 1.0)), (0.45, (1.0, 1.0))):
        sets = lobe_levels.bake_sets(
            env.astype(np.float32),
            rough,
            16,
            8,
            lobe_levels.mu_nodes(4),
            32,
            (None, lookup_mix.grazing_excess),
        )
        rows.append(env_bake.LobeRow(rough, np.asarray(gates), *sets))
    b.lobe = rows
    return b


@pytest.mark.parametrize("engine,rtol", [("eevee", EEVEE_RTOL), ("cycles", CYCLES_LIGHTS_RTOL)])
def test_lobe_rung_renders_as_evaluated(engine, rtol):
    """Rung 6 (lobe levels read from one atlas with Closest taps, two rows, the lights gated by
    the rows) in Eevee and Cycles: the lights rung's tolerances (film precision, and in Eevee
    the interpolated normals times the highlight's slope)."""
    from addon.blender import probe

    bake = lobe_bake()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, f"probe_{engine}_lobe.exr")
        pixels, arrays, graph = probe.render_probe(bake, PARAMS, SIZE, engine, out, lookup="lobe")
    want, core, _ = expected(arrays, graph, SIZE)
    rel = np.abs(pixels[core][:, :3] - want) / np.abs(want)
    print(engine, "lobe max rel", rel.max(), "mean rel", rel.mean())
    if engine == "eevee":
        rtol = rtol + NORMAL_ERR * normal_slope(arrays, graph, core)[:, None]
    excess = rel - rtol
    assert excess.max() < 0.0, (engine, rel.max(), excess.max())


def sampling_graph():
    """Channels: R = Environment Texture Linear along R, G = the same with Closest,
    B = Image Texture Closest at the node-computed equirect UV of R (the group's own mapping)."""
    from node_groups import _spec, equirect_taps

    g = _spec.Graph("IW test sampling", 1, "re-measure the sampling facts the group relies on")
    g.add_output("Shader", "shader", "emission")
    geo = g.geometry()
    n, v = geo["Normal"], geo["Incoming"]
    nv = g.vmath("DOT_PRODUCT", n, v)
    refl = g.vmath("SUBTRACT", g.vmath("SCALE", n, scale=g.math("MULTIPLY", nv, 2.0)), v)
    lin = g.separate_color(g.environment("env", refl))[0]
    clo = g.separate_color(g.environment("env", refl, interpolation="Closest"))[0]
    uv = g.group(equirect_taps.build_uv(), Direction=refl)
    tap = g.separate_color(g.image("env", g.combine_xyz(uv["U"], uv["V"]))[0])[0]
    g.set_output("Shader", g.emission(g.combine_color(lin, clo, tap)))
    return g


def _local_contrast(img, u, v):
    """max - min of the 2 x 2 texels that bilinear filtering blends at (u, v) (wrap u, clamp v)."""
    h, w = img.shape
    tx, ty = u * w - 0.5, np.clip(v * h - 0.5, 0.0, h - 1.0)
    i0 = np.mod(np.floor(tx), w).astype(int)
    i1 = (i0 + 1) % w
    j0 = np.clip(np.floor(ty), 0, h - 2).astype(int)
    j1 = j0 + 1
    quad = np.stack([img[j0, i0], img[j0, i1], img[j1, i0], img[j1, i1]])
    return quad.max(0) - quad.min(0)


def test_sampling_facts_closest_exact_linear_seamless():
    """Closest is exact (film rounding only), Environment Texture Linear has no seam, and the
    node-computed equirect UV picks the same texels as Blender's own mapping."""
    import bpy

    from addon.blender import images as bl_images
    from addon.blender import nodes, scene
    from addon.blender.probe import material_with_group
    from addon.core.quadrature import seeded_rng
    from node_groups import _eval

    size, h = SIZE, 16
    env = seeded_rng(9).uniform(0.2, 1.0, (h, 2 * h, 4))  # Blender orientation
    graph = sampling_graph()
    sc = scene.reset()
    group = nodes.build(graph, {"env": bl_images.float_image("IW test env", env)})
    mat = material_with_group(group, {})
    scene.add_sphere(sc, mat)
    scene.add_camera(sc)
    scene.set_world(sc)
    scene.configure_render(sc, size, "eevee")
    with tempfile.TemporaryDirectory() as tmp:
        pixels = scene.render(sc, os.path.join(tmp, "s.exr"))
        from addon.core.exr import read_exr

        pixels = read_exr(pixels)
    from addon.blender.scene import pixel_geometry, rim_free_mask

    normals, _ = pixel_geometry(size)
    core = rim_free_mask(size)
    n = normals[core]
    vv = np.broadcast_to([0.0, -1.0, 0.0], n.shape)
    want = _eval.evaluate(graph, {}, {"Normal": n, "Incoming": vv, "Position": n}, {"env": env})
    want = want["Shader"]
    got = pixels[core][:, :3]
    refl = 2 * np.sum(n * vv, -1)[:, None] * n - vv
    u, vcoord = _eval.equirect_uv(refl)
    # Texel-boundary distance: Closest may pick either side within float rounding of the edge.
    edge = np.minimum(
        np.abs(u * 2 * h - np.round(u * 2 * h)), np.abs(vcoord * h - np.round(vcoord * h))
    )
    safe = edge > 1e-3
    # Eevee's half-float film: up to one half ulp (2^-10 relative), not always round-to-nearest
    # (BLENDER_NOTES 4.1: 0.1234567 -> 0.12341309, below the nearest half).
    ulp = 2.0**-10
    rel_c = [np.abs(got[safe, ch] - want[safe, ch]) / want[safe, ch] for ch in (1, 2)]
    # Linear: compare the error with the contrast of the 2 x 2 texels the filter blends. A seam
    # bug (wrong neighbour across u = 0/1) would give errors of the order of that contrast.
    contrast = _local_contrast(env[..., 0], u, vcoord)
    err = np.abs(got[:, 0] - want[:, 0])
    ratio = np.maximum(err - ulp * want[:, 0], 0.0) / np.maximum(contrast, 1e-6)
    seam = np.minimum(u, 1 - u) * 2 * h < 1.0  # within one texel of the u = 0/1 wrap
    rel = err / want[:, 0]
    print(
        f"Closest env max rel {rel_c[0].max():.3g}, Closest image at node UV {rel_c[1].max():.3g}"
        f" ({int(safe.sum())} of {len(safe)} pixels off texel edges); Linear max rel"
        f" {rel.max():.3g}, p99 {np.percentile(rel, 99):.3g}; error / texel contrast: max"
        f" {ratio.max():.3g}, p99 {np.percentile(ratio, 99):.3g}, on the seam ({int(seam.sum())}"
        f" px) {ratio[seam].max() if seam.any() else float('nan'):.3g}"
    )
    assert rel_c[0].max() <= ulp, "Environment Texture Closest"
    assert rel_c[1].max() <= ulp, "Image Texture Closest at the node-computed equirect UV"
    assert seam.sum() >= 3, "the probe must see the seam"
    # Measured max ratio 1.1e-3 (hardware filter weights) with high-quality normals; with
    # Blender's default 10-bit mesh normals the lookup direction itself was off and the ratio
    # reached 0.049. The bound 1/64 catches a wrong neighbour (ratio ~0.5) or coarse normals
    # anywhere, and the seam must be no worse than elsewhere.
    assert ratio.max() <= 1.0 / 64.0
    assert ratio[seam].max() <= max(ratio[~seam].max(), 1e-3) * 1.5
    del bpy
