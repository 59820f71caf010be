"""Node-group specs (bpy-free tier): structure, the numpy interpreter, and the model it computes.

Three independent computations of the same radiance:
  * node_groups._eval.evaluate: interprets the spec node by node (what Eevee should compute);
  * table_model(): the same tables, written directly with numpy (bilinear_nodes, sample_bilinear);
  * addon.core.split_model.radiance: exact directional albedos by quadrature (no tables).
The first two must agree to rounding; the third differs by what the tables cost.
"""

from types import SimpleNamespace

import numpy as np
import pytest

import node_groups
from addon.core import ef_basis, luts, node_images, split_model
from addon.core.env.equirect import sample_bilinear
from addon.core.fresnel import tint_coordinate
from addon.core.quadrature import seeded_rng
from node_groups import _eval, _spec, imageworks_ibl

#: interpreter (float64) vs direct numpy of the same tables; env.equirect.sample_bilinear returns
#: float32 (measured max relative difference 5e-8), hence not 1e-12.
SAME_MODEL_RTOL = 1e-6


def make_bake(seed=3, spec_heights=(32, 32, 16, 16, 8, 8, 8, 8, 8), m_size=(8, 16), q_size=(8, 16)):
    """A stand-in EnvBake (the env-bake contract): positive random maps, row 0 = top.

    Random texels (not smooth) make any addressing error (flip, offset, seam) visible.
    """
    rng = seeded_rng(seed)

    def img(h, w):
        return rng.uniform(0.05, 2.0, (h, w, 3)).astype(np.float32)

    n_spec = len(spec_heights)
    return SimpleNamespace(
        specular=[img(h, 2 * h) for h in spec_heights],
        specular_rough=[i / (n_spec - 1) for i in range(n_spec)],
        multiple=[img(*m_size) for _ in range(8)],
        multiple_rough=[i / 7 for i in range(8)],
        diffuse=[[img(*q_size) for _ in range(4)] for _ in range(4)],
        diffuse_rough=[i / 3 for i in range(4)],
        diffuse_r=[k / 3 for k in range(4)],
    )


def random_points(n, seed=5):
    """Unit normals facing the view (0, -1, 0) (mu_o >= 0.05), and the view vectors."""
    rng = seeded_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:, 1] = -np.abs(d[:, 1])
    keep = -d[:, 1] >= 0.05
    d = d[keep]
    return d, np.broadcast_to([0.0, -1.0, 0.0], d.shape).copy()


def run_spec(graph, images, normals, view, base, refl, tint, rough):
    geometry = {"Normal": normals, "Incoming": view, "Position": normals}
    inputs = {
        "Base Color": np.broadcast_to(base, normals.shape),
        "Reflectivity": np.broadcast_to(refl, normals.shape),
        "Edge Tint": np.broadcast_to(tint, normals.shape),
        "Roughness": np.full(len(normals), float(rough)),
    }
    return _eval.evaluate(graph, inputs, geometry, images)


def table_model(
    bake, normals, view, base, refl, tint, rough, variant="improved", lookup="dominant"
):
    """The node group's model written directly with numpy and the same tables."""
    arrays, manifest = luts.load_luts(luts.default_lut_dir())
    basis = ef_basis.load(luts.default_lut_dir())
    n, v = normals, view
    npts = len(n)
    rho, r, g = (np.clip(np.broadcast_to(c, (npts, 3)), 0, 1) for c in (base, refl, tint))
    nv = np.sum(n * v, -1)
    mu = np.clip(nv, 0, 1)
    refl_dir = 2 * nv[:, None] * n - v
    rough_p = np.full(npts, rough)
    if lookup == "dominant":
        refl_dir = split_model.dominant_direction(n, refl_dir, rough_p)
    e = ef_basis.bilinear_nodes(arrays["ggx_E"], mu, rough_p)[:, 0]
    e_avg = ef_basis.bilinear_nodes(arrays["ggx_E_avg"], rough_p, 0.0)[:, 0]
    e_f = np.stack([ef_basis.evaluate(basis, mu, rough_p, r[:, c], g[:, c]) for c in range(3)], -1)
    y = tint_coordinate(r, g)  # F_avg's rows: the edge-tint coordinate (luts.py)
    f_avg = np.stack(
        [ef_basis.bilinear_nodes(arrays["F_avg"], r[:, c], y[:, c])[:, 0] for c in range(3)], -1
    )
    f_ms = f_avg**2 * e_avg[:, None] / (1 - f_avg * (1 - e_avg[:, None]))
    n_r = manifest["tables"]["D0"]["slices"]["axis"]["count"]
    n_mu = manifest["tables"]["D0"]["slices"]["width"]
    d0_slices = arrays["D0"].reshape(arrays["D0"].shape[0], n_r, n_mu, 3)[..., 0]  # [rough, k, mu]
    per_slice = ef_basis.bilinear_nodes(d0_slices.transpose(0, 2, 1), mu, rough_p)  # [P, k]
    d0 = np.empty((npts, 3))
    for c in range(3):
        t = r[:, c] * (n_r - 1)
        k0 = np.minimum(np.floor(t), n_r - 2).astype(int)
        f = t - k0
        lo = np.take_along_axis(per_slice, k0[:, None], 1)[:, 0]
        hi = np.take_along_axis(per_slice, k0[:, None] + 1, 1)[:, 0]
        d0[:, c] = lo * (1 - f) + hi * f
    # The group's energy guards: E_F <= E, F_ms <= 1, diffuse weight <= 1 - D'.
    e_f = np.minimum(e_f, e[:, None])
    f_ms = np.minimum(f_ms, 1.0)
    headroom = np.maximum(1 - (e_f + (1 - e)[:, None] * f_ms), 0.0)
    p, m, q = split_model.env_terms(bake, n, refl_dir, rough_p, r)
    out = p * e_f + (1 - e)[:, None] * f_ms * m
    if variant == "improved":
        return out + rho * np.minimum((1 - g) * (1 - d0), headroom) * q
    return out + rho * headroom * q


MATERIALS = {
    "gold": ((0.0, 0.0, 0.0), (0.944, 0.776, 0.373), (0.998, 0.981, 0.751), 0.3),
    "copper": ((0.0, 0.0, 0.0), (0.955, 0.638, 0.538), (1.0, 0.906, 0.866), 0.7),
    "dielectric": ((0.8, 0.3, 0.1), (0.04, 0.04, 0.04), (0.0, 0.0, 0.0), 0.5),
    "semiconductor": ((1.0, 1.0, 1.0), (0.5, 0.5, 0.5), (1.0, 1.0, 1.0), 0.2),
    "mixed": ((0.3, 0.6, 0.9), (0.2, 0.5, 0.9), (0.1, 0.5, 0.9), 0.93),
}


@pytest.fixture(scope="module")
def setup():
    bake = make_bake()
    images, layout = node_images.node_images(bake)
    return bake, images, layout


@pytest.mark.parametrize("name", sorted(MATERIALS))
def test_interpreter_matches_direct_table_model(setup, name):
    bake, images, layout = setup
    graph = imageworks_ibl.build(layout, lookup="dominant")
    n, v = random_points(400)
    base, refl, tint, rough = MATERIALS[name]
    got = run_spec(graph, images, n, v, base, refl, tint, rough)
    want = table_model(bake, n, v, base, refl, tint, rough)
    np.testing.assert_allclose(got["Color"], want, rtol=SAME_MODEL_RTOL, atol=1e-12)
    np.testing.assert_allclose(got["Shader"], got["Color"], rtol=0, atol=0)


def test_environment_texture_sampling_option():
    """specular_sampling 'environment' (one Environment Texture per level) computes the same."""
    bake = make_bake()
    images, layout = node_images.node_images(bake, specular_sampling="environment")
    assert "env:spec_atlas" not in images and "env:spec:8" in images
    graph = imageworks_ibl.build(layout, lookup="dominant")
    n, v = random_points(200, seed=12)
    base, refl, tint, rough = MATERIALS["copper"]
    got = run_spec(graph, images, n, v, base, refl, tint, rough)["Color"]
    want = table_model(bake, n, v, base, refl, tint, rough)
    np.testing.assert_allclose(got, want, rtol=SAME_MODEL_RTOL, atol=1e-12)
    with pytest.raises(ValueError, match="specular sampling"):
        node_images.node_images(bake, specular_sampling="mipmaps")


def test_specular_atlas_directory():
    bake = make_bake()
    atlas, directory = node_images.specular_atlas(bake.specular)
    for lev, img in enumerate(bake.specular):
        x0, y0, w, h = directory[0, lev].astype(int)
        np.testing.assert_array_equal(atlas[y0 : y0 + h, x0 : x0 + w, :3], img[::-1])


@pytest.mark.parametrize("rough", [0.0, 0.0625, 0.125, 0.61, 1.0])
def test_roughness_levels_interpolate(setup, rough):
    """Between levels and exactly on them (t integer), incl. both ends."""
    bake, images, layout = setup
    graph = imageworks_ibl.build(layout, lookup="dominant")
    n, v = random_points(60, seed=13)
    base, refl, tint, _ = MATERIALS["mixed"]
    got = run_spec(graph, images, n, v, base, refl, tint, rough)["Color"]
    want = table_model(bake, n, v, base, refl, tint, rough)
    np.testing.assert_allclose(got, want, rtol=SAME_MODEL_RTOL, atol=1e-12)


def test_conventional_variant(setup):
    bake, images, layout = setup
    graph = imageworks_ibl.build(layout, variant="conventional", lookup="dominant")
    n, v = random_points(200, seed=8)
    base, refl, tint, rough = MATERIALS["dielectric"]
    got = run_spec(graph, images, n, v, base, refl, tint, rough)["Color"]
    want = table_model(bake, n, v, base, refl, tint, rough, variant="conventional")
    np.testing.assert_allclose(got, want, rtol=SAME_MODEL_RTOL, atol=1e-12)


#: Tables vs exact albedos, relative to the radiance. Measured at mu_o >= 0.05: max 3.2e-3, mean
#: 1.1e-3 (semiconductor), max 2.8e-3, mean 4.3e-4 (gold-like); sources: the rank-4 E_F basis
#: (`python -m addon bench fresnel`) and the bilinear tables. Before F_avg and the E_F
#: coefficients were read at the edge-tint coordinate (addon/core/fresnel.tint_coordinate) the
#: gold-like case (g 0.998) read max 1.9e-2, mean 3.4e-3: F_avg along g errs by up to 1e-2 next
#: to g = 1, and (1 - E) F_ms amplifies it (tests/test_tables.py).
CORE_RTOL = 6e-3
CORE_MEAN_RTOL = 2e-3


@pytest.mark.parametrize("name", sorted(MATERIALS))
def test_interpreter_matches_core_split_model(setup, name):
    bake, images, layout = setup
    graph = imageworks_ibl.build(layout, lookup="dominant")
    n, v = random_points(40, seed=11)
    base, refl, tint, rough = MATERIALS[name]
    got = run_spec(graph, images, n, v, base, refl, tint, rough)["Color"]
    want = split_model.radiance(bake, n, v, base, refl, tint, rough)
    rel = np.abs(got - want) / want
    print(f"{name}: tables vs exact albedos, max rel {rel.max():.2e}, mean {rel.mean():.2e}")
    assert rel.max() < CORE_RTOL, (name, rel.max())
    assert rel.mean() < CORE_MEAN_RTOL, (name, rel.mean())


def test_reflection_lookup_option(setup):
    """Rung 1 (the talk's lookup along R) stays available and matches its direct model."""
    bake, images, layout = setup
    graph = imageworks_ibl.build(layout, lookup="reflection")
    n, v = random_points(200, seed=8)
    base, refl, tint, rough = MATERIALS["copper"]
    got = run_spec(graph, images, n, v, base, refl, tint, rough)["Color"]
    want = table_model(bake, n, v, base, refl, tint, rough, lookup="reflection")
    np.testing.assert_allclose(got, want, rtol=SAME_MODEL_RTOL, atol=1e-12)
    dominant = run_spec(
        imageworks_ibl.build(layout, lookup="dominant"), images, n, v, base, refl, tint, rough
    )
    assert np.abs(dominant["Color"] - got).max() > 1e-3  # the two rungs really differ
    with pytest.raises(ValueError, match="lookup"):
        imageworks_ibl.build(layout, lookup="sideways")


def test_rough_zero_mirror_reads_level_zero(setup):
    """rough 0, white Fresnel (r = 1): L = E_F P_0(R), and E_F -> 1, so L = P_0(R)."""
    bake, images, layout = setup
    graph = imageworks_ibl.build(layout, lookup="dominant")
    n, v = random_points(100, seed=2)
    got = run_spec(graph, images, n, v, (0, 0, 0), (1, 1, 1), (1, 1, 1), 0.0)["Color"]
    refl_dir = 2 * np.sum(n * v, -1)[:, None] * n - v
    # rtol: the rank-4 E_F basis at the r = 1 edge (measured max 1.5e-3 relative).
    np.testing.assert_allclose(got, sample_bilinear(bake.specular[0], refl_dir), rtol=5e-3)


def test_every_socket_is_documented():
    graph = imageworks_ibl.build()
    for g in graph.all_groups().values():
        for s in g.inputs + g.outputs:
            assert s.description, (g.name, s.name)
    names = [s.name for s in graph.inputs]
    assert names == ["Base Color", "Reflectivity", "Edge Tint", "Roughness", "Normal"]
    assert [s.name for s in graph.outputs] == ["Shader", "Color"]
    for s in graph.inputs:
        assert s.min is not None and s.max is not None, s.name
    assert next(s for s in graph.inputs if s.name == "Roughness").subtype == "FACTOR"


def test_every_node_kind_is_interpreted_and_known():
    graph = imageworks_ibl.build()
    for g in graph.all_groups().values():
        for node in g.nodes:
            assert node.kind in _spec.KINDS
            if node.kind == "math":
                assert node.op in _eval.MATH, node.op
            if node.kind == "vmath":
                assert node.op in _eval.VMATH, node.op


def test_stamp_changes_with_content():
    a = imageworks_ibl.build().stamp()
    assert a == imageworks_ibl.build().stamp()
    lay = imageworks_ibl.default_layout()
    lay["specular_rough"] = [0.0, 0.5, 1.0]
    assert imageworks_ibl.build(lay).stamp() != a
    assert imageworks_ibl.build(variant="conventional").stamp() != a


def test_inputs_are_clamped(setup):
    bake, images, layout = setup
    graph = imageworks_ibl.build(layout, lookup="dominant")
    n, v = random_points(50, seed=4)
    hi = run_spec(graph, images, n, v, (2, 2, 2), (1.5, 1.5, 1.5), (3, 3, 3), 4.0)["Color"]
    ok = run_spec(graph, images, n, v, (1, 1, 1), (1, 1, 1), (1, 1, 1), 1.0)["Color"]
    np.testing.assert_allclose(hi, ok, rtol=1e-12)


def test_bad_layouts_and_variants_raise():
    bake = make_bake()
    bake.multiple_rough = [0.0, 0.1, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
    with pytest.raises(node_images.LayoutError, match="uniform"):
        node_images.node_images(bake)
    bake = make_bake()
    bake.specular_rough = bake.specular_rough[::-1]
    with pytest.raises(node_images.LayoutError, match="increase"):
        node_images.node_images(bake)
    bake = make_bake()
    bake.multiple[2] = bake.multiple[2][:4]
    with pytest.raises(node_images.LayoutError, match="one size"):
        node_images.node_images(bake)
    with pytest.raises(ValueError, match="variant"):
        imageworks_ibl.build(variant="fancy")
    with pytest.raises(ValueError, match="terms"):
        imageworks_ibl.build(terms=("single", "sheen"))


def test_term_subsets_add_up(setup):
    bake, images, layout = setup
    n, v = random_points(80, seed=14)
    base, refl, tint, rough = MATERIALS["mixed"]  # every term is non-zero (g < 1, rho > 0)
    full = run_spec(
        imageworks_ibl.build(layout, lookup="dominant"), images, n, v, base, refl, tint, rough
    )["Color"]
    parts = [
        run_spec(
            imageworks_ibl.build(layout, terms=(t,), lookup="dominant"),
            images,
            n,
            v,
            base,
            refl,
            tint,
            rough,
        )
        for t in imageworks_ibl.TERMS
    ]
    np.testing.assert_allclose(sum(p["Color"] for p in parts), full, rtol=1e-12)
    assert all(np.all(p["Color"] > 0) for p in parts)


def test_interpreter_rejects_unknown_things():
    g = _spec.Graph("t", 1, "test")
    g.add_output("Color", "color", "out")
    x = g.math("NOT_AN_OP", 1.0)
    g.set_output("Color", x)
    geo = {"Normal": np.zeros((2, 3))}
    with pytest.raises(KeyError):
        _eval.evaluate(g, {}, geo, {})
    g2 = _spec.Graph("t2", 1, "test")
    g2.add_output("Color", "color", "out")
    col, _ = g2.image("lut:missing", (0.5, 0.5, 0.0))
    g2.set_output("Color", col)
    with pytest.raises(KeyError, match="lut:missing"):
        _eval.evaluate(g2, {}, geo, {})


def test_package_lists_every_group_module():
    for mod in ("bilerp", "channel", "equirect_taps", "imageworks_ibl", "lut_taps"):
        assert hasattr(node_groups, mod)


def test_default_levels_match_the_bake():
    from addon.core.env import prefilter

    assert list(imageworks_ibl.SPECULAR_ROUGH) == list(prefilter.DEFAULT_ROUGH)
    assert imageworks_ibl.default_layout()["specular_rough"] == list(prefilter.DEFAULT_ROUGH)
    from addon.core.env.bake import EnvConfig

    q = imageworks_ibl.default_layout()["diffuse"]
    for axis, n, x0, step in (
        ("diffuse_rough", "n_rough", "rough0", "rough_step"),
        ("diffuse_r", "n_r", "r0", "r_step"),
    ):
        nodes = getattr(EnvConfig(), axis)
        assert q[n] == len(nodes)
        np.testing.assert_allclose(q[x0] + q[step] * np.arange(q[n]), nodes, atol=1e-12)


def test_specular_atlas_is_shelf_packed():
    """Tiles side by side on shelves: no overlap, and far fewer rows than a plain stack."""
    levels = [np.full((h, 2 * h, 3), float(i), np.float32) for i, h in enumerate((8, 8, 4, 2, 2))]
    atlas, directory = node_images.specular_atlas(levels)
    assert atlas.shape[:2] == (8 + 8 + 4, 16)
    covered = np.zeros(atlas.shape[:2], int)
    for lev, img in enumerate(levels):
        x0, y0, w, h = directory[0, lev].astype(int)
        covered[y0 : y0 + h, x0 : x0 + w] += 1
        np.testing.assert_array_equal(atlas[y0 : y0 + h, x0 : x0 + w, :3], img[::-1])
    assert covered.max() == 1


def test_specular_atlas_with_free_copies_has_a_second_directory_row():
    """Row 1 of the directory points at each level's light-free copy, or at the level itself."""
    levels = [np.full((h, 2 * h, 3), float(i), np.float32) for i, h in enumerate((8, 4, 4, 2))]
    free = [None, np.full((4, 8, 3), 10.0, np.float32), None, np.full((2, 4, 3), 13.0, np.float32)]
    atlas, directory = node_images.specular_atlas(levels, free)
    assert directory.shape[:2] == (2, 4)
    for lev in range(4):
        want = levels[lev] if free[lev] is None else free[lev]
        for row in (0, 1):
            x0, y0, w, h = directory[row, lev].astype(int)
            tile = atlas[y0 : y0 + h, x0 : x0 + w, :3]
            expect = levels[lev] if row == 0 else want
            np.testing.assert_array_equal(tile, expect[::-1])
    assert not np.array_equal(directory[0, 1], directory[1, 1])
    np.testing.assert_array_equal(directory[0, 0], directory[1, 0])


def test_free_test_agrees_with_the_core():
    from addon.core import lookup_mix

    assert imageworks_ibl.FREE_EPS == lookup_mix.FREE_EPS


def _lit_setup(seed=21, from_level=(0, 3), free_rough=None):
    """The stand-in bake plus two lights (light_shading.lights_array rows) and its images; the
    softbox is scheduled (taken out of levels 3 and up only), so rung 5 gates it. free_rough:
    also light-free copies of levels 2-4 (other random maps), which the table rows from that
    roughness on read."""
    from addon.core import light_shading

    bake = make_bake()
    rng = seeded_rng(seed)
    dirs = rng.normal(size=(2, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    bake.lights = np.zeros((2, light_shading.COLUMNS))
    bake.lights[:, :3] = dirs
    bake.lights[:, 3] = (0.01, 0.2)  # spread (rad): a sun, a softbox
    bake.lights[:, 4:7] = rng.uniform(1.0, 30.0, (2, 3))
    bake.lights[:, 7] = (1e-4, 0.1)
    bake.lights[:, light_shading.FROM_LEVEL] = from_level
    # the softbox is elongated (aspect 0.3) about an axis perpendicular to its direction
    axis = np.cross(dirs[1], [0.0, 0.0, 1.0])
    bake.lights[1, light_shading.AXIS : light_shading.AXIS + 3] = axis / np.linalg.norm(axis)
    bake.lights[:, light_shading.ASPECT] = (1.0, 0.3)
    if free_rough is not None:
        free_rng = seeded_rng(seed + 1)
        bake.specular_free = [
            free_rng.uniform(0.05, 2.0, img.shape).astype(np.float32) if 2 <= i <= 4 else None
            for i, img in enumerate(bake.specular)
        ]
        bake.lights_free_rough = free_rough
    images, layout = node_images.node_images(bake)
    return bake, images, layout


@pytest.mark.parametrize("name", ["gold", "mixed"])
def test_rough_rows_read_the_light_free_levels(name):
    """Rung 5 on a bake with light-free copies: the table rows from free_rough (0.4) on read the
    copies with every gate open, the rows below the levels as scheduled, as split_model does.
    Pixels at or below row 0.3 are as without copies; above it the copies count (they are other
    maps); across rows 0.3 and 0.4 the radiance is continuous (rows blend linearly)."""
    bake, images, layout = _lit_setup(free_rough=0.4)
    _, images_off, layout_off = _lit_setup()
    assert layout["specular_atlas"]["free_rough"] == 0.4
    graph = imageworks_ibl.build(layout, lookup="lights")
    graph_off = imageworks_ibl.build(layout_off, lookup="lights")
    n, v = random_points(60, seed=17)
    base, refl, tint, _ = MATERIALS[name]

    def color(x, g=graph, im=images):
        return run_spec(g, im, n, v, base, refl, tint, x)["Color"]

    for x in (0.25, 0.3, 0.35, 0.45, 0.6):
        got = color(x)
        want = split_model.radiance(bake, n, v, base, refl, tint, x, lookup="lights")
        rel = np.abs(got - want) / want
        assert rel.max() < CORE_RTOL and rel.mean() < CORE_MEAN_RTOL, (name, x, rel.max())
        off = color(x, graph_off, images_off)
        if x <= 0.3:
            np.testing.assert_allclose(got, off, rtol=1e-6)
        else:
            assert np.abs(got - off).max() > 1e-3 * np.abs(off).max(), x
    # Continuity: a jump between the rows would be > 1e-3 (the copies' share above), while
    # the smooth slope of the gates times a bright wide light (the second, spread 0.2 rad) moves
    # the colour by up to ~50 x the step relative (1e-4 at a step of 1e-6 with the disc lights).
    for x in (0.3, 0.4):
        np.testing.assert_allclose(color(x - 1e-7), color(x + 1e-7), rtol=1e-4)


def test_light_subgroup_is_the_exact_brdf():
    """The lights' share of the node group equals light_shading.shade (both exact formulas)."""
    from addon.core import light_shading

    bake, images, layout = _lit_setup(from_level=(0, 0))  # ungated: every gate is 1
    dark = dict(images)
    unpowered = np.ones(light_shading.COLUMNS)
    unpowered[4:7] = 0.0
    dark["env:lights"] = node_images.lights_image(bake.lights * unpowered)
    graph = imageworks_ibl.build(layout, lookup="lights")
    n, v = random_points(300, seed=4)
    for name in ("gold", "semiconductor", "dielectric"):
        base, refl, tint, _ = MATERIALS[name]
        for rough in (0.0, 0.05, 0.3, 1.0):
            lit = run_spec(graph, images, n, v, base, refl, tint, rough)["Color"]
            unlit = run_spec(graph, dark, n, v, base, refl, tint, rough)["Color"]
            want = light_shading.shade(bake.lights, n, v, rough, refl, tint)
            scale = max(np.abs(want).max(), 1e-12)
            np.testing.assert_allclose(lit - unlit, want, atol=2e-6 * scale, rtol=1e-5)


def test_a_layout_from_before_the_lights_shape_reads_round_lights():
    """A bake stored before the lights' shape has 2 texels per light and no "light_texels" in
    its layout: the group built for it reads those texels and shades round lights, as the core
    shades their 9-column arrays (light_shading.as_array)."""
    from addon.core import light_shading

    bake, images, layout = _lit_setup(from_level=(0, 0))
    old = bake.lights[:, : light_shading.FROM_LEVEL + 1]
    assert layout.pop("light_texels") == 3
    cols = [0, 1, 2, 3, 4, 5, 6, light_shading.FROM_LEVEL]
    texels = old[:, cols].reshape(1, 4, 4).astype(np.float32)  # 2 texels per light
    images = dict(images, **{"env:lights": texels})
    unpowered = np.array([[1, 1, 1, 1], [0, 0, 0, 1]] * 2, np.float32)[None]
    dark = dict(images, **{"env:lights": texels * unpowered})
    graph = imageworks_ibl.build(layout, lookup="lights")
    n, v = random_points(200, seed=5)
    base, refl, tint, _ = MATERIALS["gold"]
    lit = run_spec(graph, images, n, v, base, refl, tint, 0.3)["Color"]
    unlit = run_spec(graph, dark, n, v, base, refl, tint, 0.3)["Color"]
    want = light_shading.shade(old, n, v, 0.3, refl, tint)
    np.testing.assert_allclose(lit - unlit, want, atol=2e-6 * np.abs(want).max(), rtol=1e-5)
    shaped = light_shading.shade(bake.lights, n, v, 0.3, refl, tint)
    assert np.abs(shaped - want).max() > 1e-2 * np.abs(want).max()  # the shape matters here


def test_light_constants_agree_with_the_core():
    from addon.core import ggx, light_shading
    from node_groups import light

    assert light.DISC_RADIUS == light_shading.DISC_RADIUS
    assert light.TEXELS == light_shading.TEXELS_PER_LIGHT
    assert light.ELLIPSE_NODES == light_shading.ELLIPSE_NODES
    assert light.SPREAD_MIN == light_shading.SPREAD_MIN
    assert light.SERIES_BELOW == light_shading.SERIES_BELOW
    assert light.VH2_MIN == light_shading.VH2_MIN
    assert light.CROSS2_MIN == light_shading.CROSS2_MIN
    assert light.NH2_MIN == light_shading.NH2_MIN
    assert light.DISC_FLOOR == light_shading.DISC_FLOOR
    assert light.MU_MIN == ggx.MU_MIN and light.ALPHA_MIN == ggx.ALPHA_EVAL_MIN


def test_lights_lookup_needs_a_bake_with_lights(setup):
    _, _, layout = setup
    assert layout["lights"] == 0
    with pytest.raises(ValueError, match="lights"):
        imageworks_ibl.build(layout, lookup="lights")


def test_default_rung_resolves_to_what_the_layout_supports():
    """The default (DEFAULT_LOOKUP, rung 5) needs a bake with lights; without them it is rung
    4, the best rung that needs none; an explicit "lights" without lights is an error."""
    from addon.core import scene_needs

    assert scene_needs.DEFAULT_LOOKUP == imageworks_ibl.DEFAULT_LOOKUP == "lights"
    _, _, lit_layout = _lit_setup()
    assert imageworks_ibl.resolve_lookup(None, lit_layout) == "lights"
    assert imageworks_ibl.resolve_lookup(None, {"lights": 0}) == "fitted"
    assert imageworks_ibl.resolve_lookup("reflection", lit_layout) == "reflection"
    bake, images, layout = _lit_setup()
    n, v = random_points(30, seed=3)
    base, refl, tint, rough = MATERIALS["gold"]
    default, lights = imageworks_ibl.build(layout), imageworks_ibl.build(layout, lookup="lights")
    assert default.to_data() == lights.to_data()
    got = run_spec(default, images, n, v, base, refl, tint, rough)
    want = run_spec(lights, images, n, v, *MATERIALS["gold"])
    # Not bit-equal: numpy's vectorised reductions may round differently between two arrays'
    # memory alignments (measured 3e-16 relative, in about one run of three).
    np.testing.assert_allclose(got["Color"], want["Color"], rtol=1e-12)


def test_default_layout_has_the_shipped_table_shapes():
    """The bpy-free default layout (bench nodegroup, build() without a layout) declares the
    shapes node_images gives the shipped tables: a stale one builds a group that reads fewer
    lookups per row than the tables hold (it did, when the tables went from 2 to 3)."""
    _, shapes = node_images.lut_images()
    for key, shape in shapes.items():
        want = tuple(shape) if isinstance(shape, (list, tuple)) else shape
        assert imageworks_ibl.LUT_SHAPES[key] == want, key


def test_fitted_keys_interpolate_in_mu_as_the_core_reads_them(setup):
    """The tables' keys (t, s) change from one mu node to the next (lookup_mix.refine_row); the
    node group reads them, with the weights, by one bilinear tap, which is the core's hat
    interpolation in mu (lookup_mix.predict). Keys perturbed per node (t by up to 0.2, s by up
    to 20%): the interpreted group follows the core within the tables' tolerance, and reads
    otherwise than with the unperturbed keys (the perturbation is seen)."""
    from addon.core import lookup_mix

    bake, images, layout = setup
    tables = lookup_mix.load()
    table = dict(tables["full"])
    keys = lookup_mix.per_node_keys(table["keys"]).copy()
    j = np.arange(keys.shape[2])
    keys[..., 0] += 0.2 * np.sin(1.7 * j)
    keys[..., 1] *= 1.0 + 0.2 * np.cos(2.3 * j)
    table["keys"] = keys
    perturbed = dict(images, **{"lut:mix_full": lookup_mix.table_image(table)})
    graph = imageworks_ibl.build(layout, lookup="fitted")
    n, v = random_points(80, seed=23)
    for name in ("copper", "dielectric"):
        base, refl, tint, rough = MATERIALS[name]
        got = run_spec(graph, perturbed, n, v, base, refl, tint, rough)["Color"]
        want = split_model.radiance(
            bake, n, v, base, refl, tint, rough, lookup="fitted", mix_tables={"full": table}
        )
        rel = np.abs(got - want) / want
        assert rel.max() < CORE_RTOL and rel.mean() < CORE_MEAN_RTOL, (name, rel.max())
        plain = run_spec(graph, images, n, v, base, refl, tint, rough)["Color"]
        assert np.abs(plain - got).max() > 10 * CORE_RTOL * np.abs(got).max(), name


def _lobe_setup(roughs=(0.3, 0.6), gates=((0.0, 1.0), (1.0, 1.0)), seed=31):
    """_lit_setup plus rung 6's rows (env/bake.LobeRow) with random texels (any addressing
    error, flip or offset of a tile, shows): heights 8 and 4, J = 4 orientations, M = 3 nodes."""
    from addon.core.env import bake as env_bake
    from addon.core.env import lobe_levels

    bake, _, _ = _lit_setup()
    rng = seeded_rng(seed)
    mu = lobe_levels.mu_nodes(3)
    rows = []
    for rough, gate, h in zip(roughs, gates, (8, 4), strict=True):
        sets = [
            lobe_levels.LobeLevels(
                rng.uniform(0.05, 2.0, (3, 4, h, 2 * h, 3)).astype(np.float32), rough, mu, h
            )
            for _ in range(2)
        ]
        rows.append(env_bake.LobeRow(rough, np.asarray(gate), *sets))
    bake.lobe = rows
    images, layout = node_images.node_images(bake)
    return bake, images, layout


@pytest.mark.parametrize("name", ["gold", "semiconductor", "mixed"])
def test_lobe_rung_matches_the_core(name):
    """Rung 6 (lookup "lobe"): the group's reads of the lobe atlas (orientation psi in R's
    equirect frame, theta_o nodes, bilinear texels, rows blended in roughness, the rows' gates
    on the lights) give split_model's lobe_levels.sample model, at rows, between them and
    outside them (clamped to the end rows)."""
    bake, images, layout = _lobe_setup()
    assert layout["lobe"]["orients"] == 4 and len(layout["lobe"]["rows"]) == 2
    graph = imageworks_ibl.build(layout, lookup="lobe")
    n, v = random_points(80, seed=23)
    base, refl, tint, _ = MATERIALS[name]
    # from 0.2: at rough 0.1 the tables' E_F of the semiconductor is 0.8% off the exact one in
    # every rung ("dominant" and "lights" too), which is not the lobe rung's to test
    for x in (0.2, 0.3, 0.45, 0.6, 0.9):
        got = run_spec(graph, images, n, v, base, refl, tint, x)["Color"]
        want = split_model.radiance(bake, n, v, base, refl, tint, x, lookup="lobe")
        rel = np.abs(got - want) / want
        assert rel.max() < CORE_RTOL and rel.mean() < CORE_MEAN_RTOL, (name, x, rel.max())


def test_lobe_rung_reads_its_own_tiles():
    """Changing one tile's texels (plain set, row 0, one theta node and orientation) changes
    exactly the points that read that tile, in the group as in the core."""
    bake, images, layout = _lobe_setup()
    graph = imageworks_ibl.build(layout, lookup="lobe")
    n, v = random_points(200, seed=29)
    base, refl, tint, _ = MATERIALS["gold"]
    before = run_spec(graph, images, n, v, base, refl, tint, 0.3)["Color"]
    want_before = split_model.radiance(bake, n, v, base, refl, tint, 0.3, lookup="lobe")
    bake.lobe[0].plain.values[1, 2] *= 3.0
    images, layout = node_images.node_images(bake)
    after = run_spec(graph, images, n, v, base, refl, tint, 0.3)["Color"]
    want_after = split_model.radiance(bake, n, v, base, refl, tint, 0.3, lookup="lobe")
    moved = np.abs(after - before).max(-1) > 1e-9
    moved_core = np.abs(want_after - want_before).max(-1) > 1e-9
    assert 0 < moved.sum() < len(n)
    np.testing.assert_array_equal(moved, moved_core)


def test_lobe_rung_needs_lobe_levels(setup):
    _, _, layout = setup
    with pytest.raises(ValueError, match="lobe levels"):
        imageworks_ibl.build(layout, lookup="lobe")
