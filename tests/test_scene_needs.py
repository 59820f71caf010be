"""Bake only what the scene needs (addon.core.scene_needs): plan rules, and that a pruned bake
holds exactly the same images as the full bake's matching levels (bpy-free)."""

import dataclasses
import math

import numpy as np
import pytest

from addon.core import scene_needs as sn
from addon.core.env import bake, prefilter

M = sn.MaterialParams
GOLD = dict(albedo=(0, 0, 0), reflectivity=(1.0, 0.78, 0.34), edgetint=(0.98, 0.86, 0.58))
PLASTIC = dict(albedo=(0.8, 0.2, 0.2), reflectivity=(0.04,) * 3, edgetint=(0.0,) * 3)
#: A small layout so real bakes in this file take well under a second.
SMALL = dataclasses.replace(
    bake.EnvConfig(),
    max_width=64,
    specular_levels=9,
    specular_heights=(16, 16, 8, 8, 8, 8, 8, 8),
    multiple_height=8,
    diffuse_height=8,
)


def _env():
    rng = np.random.default_rng(7)
    img = rng.random((32, 64, 3)).astype(np.float32)
    img[3, 10] = 50.0  # a bright texel
    return img


def test_no_material_is_a_full_bake():
    plan = sn.plan_bake([])
    assert plan.specular_keep == tuple(range(prefilter.LEVELS))
    assert plan.multiple_keep == tuple(range(8))
    assert plan.needs_diffuse
    assert plan.config(sn.DEFAULT) == sn.DEFAULT  # exactly the default config


def test_all_metal_scene_has_no_diffuse_term():
    plan = sn.plan_bake([M("gold", roughness=0.3, **GOLD), M("iron", roughness=0.6, **GOLD)])
    assert not plan.needs_diffuse
    cfg = plan.config()
    assert cfg.diffuse_rough == () and cfg.diffuse_r == ()
    assert any("no diffuse" in r for r in plan.reasons)


def test_edgetint_one_removes_diffuse_per_channel():
    # rho > 0 but g = 1 in every channel: weight rho (1 - g) = 0.
    m = M("white metal", albedo=(0.5,) * 3, reflectivity=(0.9,) * 3, edgetint=(1.0,) * 3)
    assert not sn.plan_bake([m]).needs_diffuse
    # one channel with g < 1 and rho > 0 brings it back, with that channel's reflectivity.
    m2 = M("x", albedo=(0.5, 0, 0), reflectivity=(0.9, 0.04, 0.04), edgetint=(0.5, 0.0, 0.0))
    plan = sn.plan_bake([m2])
    assert plan.needs_diffuse
    assert plan.diffuse_r_keep == (2, 3)  # r = 0.9 lies between 2/3 and 1


def test_roughness_bracketing_keeps_the_neighbour_levels():
    plan = sn.plan_bake([M("a", roughness=0.4, **PLASTIC)], lookup="dominant")
    plan = sn.plan_bake([M("a", roughness=0.45, **PLASTIC)], lookup="dominant")
    assert plan.specular_keep == (7, 8)  # levels 0.4 <= 0.45 <= 0.5
    plan = sn.plan_bake([M("a", roughness=0.4, **PLASTIC)], lookup="dominant")
    assert [sn.DEFAULT.multiple_rough[i] for i in plan.multiple_keep] == [0.375, 0.5]
    assert plan.diffuse_rough_keep == (2, 3)  # 1/3 <= 0.4 <= 1/2
    assert plan.diffuse_r_keep == (0, 1)  # r = 0.04
    exact = sn.plan_bake([M("b", roughness=0.5, **PLASTIC)], lookup="dominant")
    assert exact.specular_keep == (8,)  # on a node: no neighbour needed
    low = sn.plan_bake([M("c", roughness=0.03, **GOLD)], lookup="dominant")
    assert low.specular_keep == (0, 1)  # levels 0 and 0.05
    assert low.multiple_keep == (0,)  # below the first M node the shader clamps to level 0


def test_fitted_rungs_keep_the_levels_their_lookups_read():
    """Rungs 4 and 5 read levels at s x rough, s in lookup_mix.width_range(): the plan keeps
    [s_min lo, s_max hi] (the default rung is one of them)."""
    s_min, s_max = sn.lookup_widths("lights")
    assert (s_min, s_max) == sn.lookup_widths("fitted") and s_min < 1.0 < s_max
    nodes = prefilter.level_roughness(prefilter.LEVELS)
    for lookup in ("lights", "fitted"):
        plan = sn.plan_bake([M("g", roughness=0.4, **GOLD)], lookup=lookup)
        kept = [nodes[i] for i in plan.specular_keep]
        assert kept[0] <= 0.4 * s_min + 1e-12 and kept[-1] >= min(1.0, 0.4 * s_max) - 1e-12
        assert any("lookups read levels" in r for r in plan.reasons)
    assert sn.plan_bake([M("g", roughness=0.4, **GOLD)]).specular_keep == plan.specular_keep


def test_every_used_roughness_lies_inside_the_kept_levels():
    rng = np.random.default_rng(3)
    nodes = prefilter.level_roughness(prefilter.LEVELS)
    for _ in range(200):
        r = sorted(rng.random(rng.integers(1, 4)))
        plan = sn.plan_bake(
            [M(f"m{i}", roughness=x, **GOLD) for i, x in enumerate(r)], lookup="dominant"
        )
        kept = [nodes[i] for i in plan.specular_keep]
        assert kept[0] <= r[0] + 1e-12 and kept[-1] >= r[-1] - 1e-12
        assert list(plan.specular_keep) == list(
            range(plan.specular_keep[0], plan.specular_keep[-1] + 1)
        )
        # minimal: dropping an end level would leave a used roughness outside
        if len(kept) > 1:
            assert kept[1] > r[0] and kept[-2] < r[-1]


def test_unknown_inputs_count_as_their_whole_range():
    plan = sn.plan_bake([M("driven", roughness=None, **GOLD)])
    assert plan.specular_keep == tuple(range(prefilter.LEVELS))
    linked = sn.plan_bake([M("linked", albedo=None, reflectivity=(1,) * 3, edgetint=(1,) * 3)])
    assert linked.needs_diffuse  # unknown albedo: assume it may be non-zero
    unk_r = sn.plan_bake([M("r?", albedo=(0.5,) * 3, reflectivity=None, edgetint=(0,) * 3)])
    assert unk_r.diffuse_r_keep == (0, 1, 2, 3)


def test_out_of_range_and_nan_inputs_are_clamped_or_unknown():
    plan = sn.plan_bake([M("typed", albedo=(2.0, -1, 0), reflectivity=(5,) * 3, roughness=-3.0)])
    assert plan.specular_keep == (0,)
    assert plan.diffuse_r_keep == (3,)  # r clamped to 1
    nan = sn.plan_bake([M("nan", roughness=math.nan, **GOLD)])
    assert nan.specular_keep == tuple(range(prefilter.LEVELS))
    with pytest.raises(ValueError, match="3 components"):
        sn.plan_bake([M("bad", albedo=(1, 2))])


def test_pruned_bake_equals_the_full_bake_on_the_kept_levels():
    env = _env()
    full = bake.bake_environment(env, SMALL)
    plan = sn.plan_bake([M("p", roughness=0.4, **PLASTIC), M("g", roughness=0.6, **GOLD)], SMALL)
    part = bake.bake_environment(env, plan.config(SMALL))
    assert part.specular_rough == [full.specular_rough[i] for i in plan.specular_keep]
    for img, i in zip(part.specular, plan.specular_keep, strict=True):
        np.testing.assert_array_equal(img, full.specular[i])
    for img, i in zip(part.multiple, plan.multiple_keep, strict=True):
        np.testing.assert_array_equal(img, full.multiple[i])
    for a, i in enumerate(plan.diffuse_rough_keep):
        for b, j in enumerate(plan.diffuse_r_keep):
            np.testing.assert_array_equal(part.diffuse[a][b], full.diffuse[i][j])
    assert part.nbytes() < full.nbytes()


def test_all_metal_bake_stores_no_diffuse_images_and_fewer_bytes():
    env = _env()
    full = bake.bake_environment(env, SMALL)
    metal = bake.bake_environment(
        env, sn.plan_bake([M("g", roughness=0.0, **GOLD)], SMALL).config(SMALL)
    )
    assert metal.diffuse == [] and not [n for n, k, *_ in metal.images() if k == "diffuse"]
    assert metal.nbytes() < full.nbytes()


def test_bad_specular_keep_is_a_clear_error():
    with pytest.raises(ValueError, match="specular_keep"):
        bake.bake_environment(_env(), dataclasses.replace(SMALL, specular_keep=(4, 2)))
    with pytest.raises(ValueError, match="specular_keep"):
        bake.bake_environment(_env(), dataclasses.replace(SMALL, specular_keep=(9,)))


def test_node_arrays_match_the_node_images_and_store_no_q_without_diffuse():
    from addon.core import node_images

    env = _env()
    full = bake.bake_environment(env, SMALL)
    arrays, layout, baked = sn.node_arrays(full)
    ref, ref_layout = node_images.env_images(full)
    assert arrays.keys() == ref.keys() and layout["diffuse_baked"]
    assert layout["terms"] == ["single", "multiple", "diffuse"]
    assert layout["diffuse"] == ref_layout["diffuse"]
    for k in ref:
        np.testing.assert_array_equal(arrays[k], ref[k])
    metal = bake.bake_environment(
        env, sn.plan_bake([M("g", roughness=0.5, **GOLD)], SMALL, lookup="dominant").config(SMALL)
    )
    arrays, layout, baked = sn.node_arrays(metal)
    assert not layout["diffuse_baked"] and not [b for b in baked if b.startswith("Q")]
    # No diffuse term: no env:Q image at all, and the layout says the term is absent.
    assert "env:Q" not in arrays and layout["diffuse"] is None
    assert layout["terms"] == ["single", "multiple"]
    assert layout["specular_rough"] == [0.5]
    # The earlier layout (the bench's "before"): a zero Q tile the size of one M level per
    # colour channel (node_images.q_atlas stacks the channels side by side).
    old, old_layout, _ = sn.node_arrays(metal, q_stand_in=True)
    h, w = metal.multiple[0].shape[:2]
    assert (old_layout["diffuse"]["height"], old_layout["diffuse"]["width"]) == (h, w)
    assert old["env:Q"].shape[:2] == (h, 3 * w) and np.all(old["env:Q"][..., :3] == 0.0)
    assert old_layout["terms"] == ["single", "multiple", "diffuse"]
    assert not old_layout["diffuse_baked"]
    for k in arrays:
        np.testing.assert_array_equal(arrays[k], old[k])


def test_light_free_levels_are_baked_only_for_scenes_with_rough_pixels():
    """EnvConfig.lights_free_rough: rung 5's table rows from it on read light-free levels, and
    pixels above the row before (0.3) read such rows. A scene whose materials all stay at or
    below that bakes no copies; one above it (or no material: the full bake) keeps the option;
    a material that later crosses it on a rung-5 bake is reported."""
    free = sn.DEFAULT.lights_free_rough
    above = sn.free_pixels_above(free)
    assert above == pytest.approx(free - 0.1)  # the table's rows are 0.1 apart
    smooth = sn.plan_bake([M("gold", roughness=above, **GOLD)])
    rough = sn.plan_bake([M("gold", roughness=above + 0.01, **GOLD)])
    assert smooth.config().lights_free_rough is None
    assert rough.config().lights_free_rough == free
    assert sn.plan_bake([]).config().lights_free_rough == free
    changed = [M("gold", roughness=above + 0.02, **GOLD)]
    msgs = sn.uncovered(smooth, changed, lights=True)
    assert any("light-free" in m for m in msgs), msgs
    assert not any("light-free" in m for m in sn.uncovered(smooth, changed))  # other rungs
    assert not any("light-free" in m for m in sn.uncovered(rough, changed, lights=True))


def test_the_shipped_tables_are_parsed_once_per_version_of_the_file(monkeypatch, tmp_path):
    """The panels plan on every draw: lookup_widths and free_pixels_above parse
    luts/lookup_mix.json once, and again when the file changes (its mtime or size), with the
    same answers as the tables themselves."""
    import os
    import shutil

    from addon.core import lookup_mix, luts

    src = os.path.join(luts.default_lut_dir(), lookup_mix.FILE)
    shutil.copy(src, tmp_path / lookup_mix.FILE)
    monkeypatch.setattr(luts, "default_lut_dir", lambda: str(tmp_path))
    calls = []
    real_load = lookup_mix.load
    monkeypatch.setattr(lookup_mix, "load", lambda **kw: calls.append(kw) or real_load(**kw))
    sn._TABLE_FACTS.clear()
    tables = real_load(path=str(tmp_path / lookup_mix.FILE))
    for _ in range(3):
        assert sn.lookup_widths("lights") == lookup_mix.width_range(tables)
        assert sn.free_pixels_above(0.4) == lookup_mix.free_pixels_above(tables["residual"], 0.4)
    assert len(calls) == 1
    st = os.stat(tmp_path / lookup_mix.FILE)
    os.utime(tmp_path / lookup_mix.FILE, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    sn.lookup_widths("lights")
    assert len(calls) == 2
    sn._TABLE_FACTS.clear()


def test_a_bake_without_the_wide_levels_a_rough_materials_lookups_read_asks_for_a_rebake():
    """The fitted rungs read the specular levels at s x roughness (lookup_widths: up to 2 x),
    so a rough material needs the levels above rough 1. A bake stored before they existed (its
    plan keeps the first 14 levels, up to rough 1) lacks them, and the node group would clamp
    those lookups to its last level without a word: uncovered names the material for the
    fitted rungs, and not for the one-lookup rungs, which read the material's own roughness.
    Every bake covers the materials it was planned for, whatever their roughness."""
    full = sn.plan_bake([])
    old = sn.BakePlan.from_json({**full.to_json(), "specular_keep": list(range(14))})
    s_min, s_max = sn.lookup_widths()
    assert s_max > 1.0  # the shipped tables read wider than the material's roughness
    rough = [M("gold", roughness=0.8, **GOLD)]
    msgs = sn.uncovered(old, rough)
    assert len(msgs) == 1 and "gold" in msgs[0] and "lookups read" in msgs[0], msgs
    fitted = sn.uncovered(old, rough, lookup="fitted")
    assert len(fitted) == 1 and "'fitted' rung's lookups read" in fitted[0], fitted
    assert sn.uncovered(old, rough, lookup="reflection") == []
    assert sn.uncovered(full, rough) == []
    # a material whose widest lookup stays at or below rough 1 is covered by the old bake
    assert sn.uncovered(old, [M("gold", roughness=1.0 / s_max, **GOLD)]) == []
    for r in (0.0, 0.1, 0.25, 0.45, 0.66, 0.8, 1.0):
        mats = [M("gold", roughness=r, **GOLD)]
        for lookup in ("lights", "fitted", "reflection"):
            assert sn.uncovered(sn.plan_bake(mats, lookup=lookup), mats, lookup=lookup) == []
    # planned for smoother materials: the kept wide levels stop at s_max x 0.6
    planned = sn.plan_bake([M("gold", roughness=0.6, **GOLD)])
    later = [M("gold", roughness=0.9, **GOLD)]
    assert any("lookups read" in m for m in sn.uncovered(planned, later))


def test_rung_6_bakes_lobe_levels_at_the_materials_roughness():
    """Quality "lobe" (rung 6): rows at the materials' roughness values (rough < 0.15 read at
    the row 0.15, with a reason); none when a roughness is unknown or there are more than
    LOBE_MAX_ROWS values (between rows the blend is far off the lobe: the group falls back to
    rung 5); other rungs bake none; the plan stores the rows and a material moved off them
    asks for a rebake."""
    a = M("a", roughness=0.3)
    b = M("b", roughness=0.55)
    plan = sn.plan_bake([a, b], lookup="lobe")
    assert plan.lobe_rough == (0.3, 0.55)
    assert plan.config().lobe_rough == (0.3, 0.55)
    assert "lobe levels at rough 0.3, 0.55" in plan.summary()
    assert sn.plan_bake([a, b]).lobe_rough == ()
    sharp = sn.plan_bake([M("mirror", roughness=0.05), b], lookup="lobe")
    assert sharp.lobe_rough == (0.15, 0.55)
    assert any("mirror" in r and "Lights quality" in r for r in sharp.reasons)
    unknown = sn.plan_bake([M("t", roughness=None), a], lookup="lobe")
    assert unknown.lobe_rough == () and any(
        "unknown" in r and "rung 5" in r for r in unknown.reasons
    )
    many = [M(str(i), roughness=0.2 + 0.1 * i) for i in range(sn.LOBE_MAX_ROWS + 1)]
    assert sn.plan_bake(many, lookup="lobe").lobe_rough == ()
    assert sn.BakePlan.from_json(plan.to_json()) == plan
    assert sn.uncovered(plan, [a, b], lookup="lobe") == []
    moved = sn.uncovered(plan, [a, M("b", roughness=0.6)], lookup="lobe")
    assert any("lobe levels are baked at rough 0.3, 0.55" in m for m in moved)
