"""Light extraction: synthetic sky + disc sun, labelling, energy bookkeeping, bad inputs."""

import math
from collections import deque

import numpy as np
import pytest

from addon.core.env import equirect, lights

H, W = 256, 512


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def _sky_with_suns(suns):
    """Smooth sky 0.2 + 0.6 max(z, 0) plus discs (direction, radius_rad, rgb radiance)."""
    d = equirect.directions(H, W)
    img = (0.2 + 0.6 * np.maximum(d[..., 2], 0.0))[..., None] * np.array([0.6, 0.8, 1.0])
    for direction, radius, rgb in suns:
        inside = d @ _unit(direction) > math.cos(radius)
        img = img + inside[..., None] * np.asarray(rgb)
    return img


def test_disc_sun_recovers_direction_solid_angle_and_power():
    sun_dir = _unit([0.4, -0.6, 0.5])
    radius = math.radians(3.0)
    rgb = np.array([900.0, 800.0, 700.0])
    img = _sky_with_suns([(sun_dir, radius, rgb)])
    ex = lights.extract_lights(img, k=10)
    assert ex.n_regions == 1 and len(ex.lights) == 1
    light = ex.lights[0]
    # Direction: the disc's centroid; the texel grid (0.7 degrees) limits it to a small fraction.
    assert math.degrees(math.acos(min(1.0, light.direction @ sun_dir))) < 0.1
    # Solid angle: exactly the texels whose centres lie in the disc; against the analytic cap
    # the texel staircase of the rim leaves a few percent at 256 rows (measured 3.4%).
    d = equirect.directions(H, W)
    om = equirect.solid_angles(H, W)
    inside = d @ sun_dir > math.cos(radius)
    assert light.solid_angle == pytest.approx(float(om[inside].sum()), rel=1e-12)
    cap = 2 * math.pi * (1 - math.cos(radius))
    assert light.solid_angle == pytest.approx(cap, rel=0.05)
    assert light.angular_radius == pytest.approx(radius, rel=0.03)
    # Power of the excess over the threshold: sum of L (1 - T / Y) dOmega over the disc texels,
    # and the same with the sky taken as constant over the disc and the analytic cap.
    y = img @ lights.LUMA
    exact = np.sum((img * (1 - ex.threshold / y)[..., None] * om[..., None])[inside], axis=0)
    np.testing.assert_allclose(light.power, exact, rtol=1e-9)
    sky = (0.2 + 0.6 * sun_dir[2]) * np.array([0.6, 0.8, 1.0])
    total = sky + rgb
    approx = total * (1 - ex.threshold / (total @ lights.LUMA)) * cap
    np.testing.assert_allclose(light.power, approx, rtol=0.05)
    assert ex.lights_fraction > 0.5


def test_energy_is_conserved_and_residual_clamped():
    img = _sky_with_suns(
        [([1, 0, 0.3], 0.05, [400, 400, 400]), ([-0.5, 0.5, 0.2], 0.03, [300, 200, 100])]
    )
    ex = lights.extract_lights(img)
    om = equirect.solid_angles(H, W)
    res_energy = float(np.sum(om * (ex.residual.astype(np.float64) @ lights.LUMA)))
    assert res_energy + ex.lights_energy == pytest.approx(ex.total_energy, rel=1e-6)
    assert float(np.max(ex.residual @ lights.LUMA)) <= ex.threshold * (1 + 1e-6)
    # Colour is kept by the clamp: residual / image is a per-texel scalar.
    ratio = ex.residual / np.maximum(img, 1e-30)
    np.testing.assert_allclose(ratio[..., 0], ratio[..., 2], rtol=1e-5)


def test_strongest_lights_first_and_max_lights():
    suns = [
        ([1, 0, 0.2], 0.04, [100, 100, 100]),
        ([0, 1, 0.2], 0.04, [500, 500, 500]),
        ([-1, 0, 0.2], 0.04, [300, 300, 300]),
    ]
    ex = lights.extract_lights(_sky_with_suns(suns), max_lights=2)
    assert ex.n_regions == 3 and len(ex.lights) == 2
    assert ex.lights[0].direction @ _unit([0, 1, 0.2]) > 0.999
    assert ex.lights[1].direction @ _unit([-1, 0, 0.2]) > 0.999
    # The weakest region stays in the residual with the default clamp, is cut with clamp="all".
    assert ex.unextracted_energy > 0
    lum = ex.residual @ lights.LUMA
    assert lum.max() > ex.threshold
    cut = lights.extract_lights(_sky_with_suns(suns), max_lights=2, clamp="all")
    assert (cut.residual @ lights.LUMA).max() <= cut.threshold * (1 + 1e-6)


def test_regions_wrap_across_the_seam_and_the_pole():
    seam = _sky_with_suns([([-1, 0, 0.1], 0.05, [500, 500, 500])])  # -X sits on the u seam
    ex = lights.extract_lights(seam)
    assert ex.n_regions == 1
    assert ex.lights[0].direction @ _unit([-1, 0, 0.1]) > 0.9995
    pole = _sky_with_suns([([0.0, 0.0, 1.0], 0.04, [500, 500, 500])])
    ex = lights.extract_lights(pole)
    assert ex.n_regions == 1
    assert ex.lights[0].direction[2] > 0.9999


def _bfs_labels(mask):
    """Reference labelling with the same neighbourhood, by breadth-first search."""
    h, w = mask.shape
    labels = -np.ones((h, w), dtype=int)
    n = 0
    for j in range(h):
        for i in range(w):
            if not mask[j, i] or labels[j, i] >= 0:
                continue
            labels[j, i] = n
            q = deque([(j, i)])
            while q:
                a, b = q.popleft()
                nbrs = [(a + dj, (b + di) % w) for dj in (-1, 0, 1) for di in (-1, 0, 1)]
                if a in (0, h - 1):
                    nbrs += [(a, (b + w // 2 + di) % w) for di in (-1, 0, 1)]
                for c, e in nbrs:
                    if 0 <= c < h and mask[c, e] and labels[c, e] < 0:
                        labels[c, e] = n
                        q.append((c, e))
            n += 1
    return labels, n


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_labelling_matches_breadth_first_search(seed):
    mask = np.random.default_rng(seed).random((12, 24)) > 0.6
    labels, n = lights.label_regions(mask)
    ref, n_ref = _bfs_labels(mask)
    assert n == n_ref
    # Same partition: a one-to-one map between the label sets.
    pairs = set(zip(labels[mask].tolist(), ref[mask].tolist(), strict=True))
    assert len(pairs) == n


def test_no_lights_in_a_uniform_sky_and_in_black():
    ex = lights.extract_lights(np.ones((16, 32, 3)))
    assert ex.lights == [] and ex.lights_fraction == 0.0
    ex = lights.extract_lights(np.zeros((16, 32, 3)))
    assert ex.lights == [] and ex.total_energy == 0.0


def test_bad_inputs():
    with pytest.raises(ValueError):
        lights.extract_lights(np.ones((16, 32)))
    with pytest.raises(ValueError):
        lights.extract_lights(np.ones((16, 32, 3)), k=0)
    with pytest.raises(ValueError):
        lights.extract_lights(np.ones((16, 32, 3)), clamp="some")
    img = np.ones((16, 32, 3))
    img[3, 4] = np.nan
    img[5, 6, 1] = -2.0
    ex = lights.extract_lights(img)  # documented fallback: treated as 0, counted
    assert ex.extra["sanitised_components"] == 4
    assert np.all(np.isfinite(ex.residual))


def test_manifest_entry_is_plain_json():
    import json

    ex = lights.extract_lights(_sky_with_suns([([0.3, 0.3, 0.9], 0.05, [800, 700, 600])]))
    text = json.dumps(ex.to_manifest())
    back = json.loads(text)
    assert back["k"] == 10.0 and len(back["lights"]) == 1
    assert set(back["lights"][0]) >= {"direction", "solid_angle_sr", "power_rgb"}


def _softboxes(centres, background=0.002, radiance=50.0, core_deg=3.0, edge_deg=1.0):
    """Dark studio: discs of `radiance` inside `core_deg`, falling linearly to the background
    over `edge_deg` beyond it (a softbox's soft rim)."""
    core, edge = math.radians(core_deg), math.radians(edge_deg)
    d = equirect.directions(H, W)
    img = np.full((H, W), background)
    for c in centres:
        angle = np.arccos(np.clip(d @ _unit(c), -1, 1))
        ramp = np.clip((core + edge - angle) / edge, 0, 1)
        img = np.maximum(img, background + (radiance - background) * ramp)
    return img[..., None] * np.array([1.0, 0.9, 0.8])


def test_growing_a_softbox_leaves_no_plateau_in_the_residual():
    img = _softboxes([[0.3, -1, 0.4]])
    plain = lights.extract_lights(img)
    grown = lights.extract_lights(img, grow_k=(1.0,))
    y_plain, y_grown = plain.residual @ lights.LUMA, grown.residual @ lights.LUMA
    # Cut at T the softbox leaves a plateau of luminance T = 10 x mean, hundreds of times the
    # background; grown down to the mean, the residual holds at most the mean there.
    assert y_plain.max() == pytest.approx(plain.threshold, rel=1e-6)
    assert y_plain.max() > 100 * 0.002
    assert y_grown.max() <= grown.mean_luminance * (1 + 1e-6)
    # The same light, a little wider and stronger; the energy is still conserved.
    (a,), (b,) = plain.lights, grown.lights
    assert b.direction @ a.direction > 0.99999
    assert a.spread < b.spread <= lights.GROW_SPREAD * a.spread
    assert b.luminance_power > a.luminance_power
    om = equirect.solid_angles(H, W)
    res_energy = float(np.sum(om * (grown.residual.astype(np.float64) @ lights.LUMA)))
    assert res_energy + grown.lights_energy == pytest.approx(grown.total_energy, rel=1e-6)
    np.testing.assert_allclose(grown.residual + grown.excess[0], img, rtol=1e-5, atol=1e-6)


def test_a_sun_is_not_grown_into_the_sky_around_it():
    # High in the smooth sky, which is above the mean luminance at z > 0.75: grown to the mean,
    # the sun would take that cap of sky with it (spread tens of degrees); the limit refuses it.
    img = _sky_with_suns([([0.2, -0.3, 0.93], math.radians(1.0), [3000, 2800, 2500])])
    plain = lights.extract_lights(img)
    sky_z = equirect.directions(H, W)[..., 2]
    assert np.all((img @ lights.LUMA)[sky_z > 0.8] > plain.mean_luminance)
    grown = lights.extract_lights(img, grow_k=(1.0,))
    assert grown.lights[0].spread == plain.lights[0].spread
    np.testing.assert_array_equal(grown.residual, plain.residual)


def test_two_lights_in_one_low_region_are_not_grown():
    # Two softboxes joined by a dim band of 3 x the mean luminance: grown to the mean, either
    # would take the other with it; grown to 5 x the mean, each is grown alone.
    centres = np.array([[1, 0, 0.2], [1, 0.25, 0.2]])
    img = _softboxes(centres)
    d = equirect.directions(H, W)
    elev, azim = np.arcsin(d[..., 2]), np.arctan2(d[..., 1], d[..., 0])
    band = (np.abs(elev - np.arcsin(0.2 / np.linalg.norm(centres[0]))) < math.radians(1.0)) & (
        (azim > 0) & (azim < math.atan2(0.25, 1))
    )
    mean = lights.extract_lights(img).mean_luminance
    img = np.where(band[..., None], np.maximum(img, 3 * mean / 0.9 * np.array([1, 0.9, 0.8])), img)
    plain = lights.extract_lights(img)
    assert len(plain.lights) == 2 and 2 * plain.mean_luminance < 3 * mean < 4 * plain.mean_luminance
    grown = lights.extract_lights(img, grow_k=(1.0,))
    np.testing.assert_array_equal(grown.residual, plain.residual)
    apart = lights.extract_lights(img, grow_k=(1.0, 5.0))
    for a, b in zip(plain.lights, apart.lights, strict=True):
        assert b.luminance_power > a.luminance_power


def test_growing_factors_must_lie_below_k():
    with pytest.raises(ValueError, match="grow_k"):
        lights.extract_lights(np.ones((16, 32, 3)), grow_k=(10.0,))
    with pytest.raises(ValueError, match="grow_k"):
        lights.extract_lights(np.ones((16, 32, 3)), grow_k=(0.0,))


def test_the_bake_grows_only_when_its_config_asks():
    from addon.core.env import bake

    img = _softboxes([[0.3, -1, 0.4]])
    assert "lights_grow_k" not in bake.EnvConfig().to_json()  # off: earlier hashes stay valid
    cfg = bake.EnvConfig(lights_max=4, lights_grow_k=(1.0,))
    assert cfg.to_json()["lights_grow_k"] == [1.0]
    off = bake.extract_lights(img, bake.EnvConfig(lights_max=4))
    on = bake.extract_lights(img, cfg)
    assert on.lights[0].luminance_power > off.lights[0].luminance_power
    np.testing.assert_array_equal(on.residual, lights.extract_lights(img, grow_k=(1.0,)).residual)


def _arch(rgb=(60.0, 55.0, 50.0)):
    """The smooth sky with an archway of uniform radiance towards +x: a band at elevation 14-18
    degrees, azimuth -12..12, on two pillars at azimuth 8-12 degrees either side, elevation 2-14
    (courtyard.exr's 8-degree sky patch is such a shape; docs/beyond_split_sum.md "Wide lights
    as sub-lights")."""
    img = _sky_with_suns([])
    d = equirect.directions(H, W)
    el, az = np.degrees(np.arcsin(d[..., 2])), np.degrees(np.arctan2(d[..., 1], d[..., 0]))
    band = (el > 14) & (el < 18) & (np.abs(az) < 12)
    pillars = (el > 2) & (el <= 14) & (np.abs(az) > 8) & (np.abs(az) < 12)
    return img + (band | pillars)[..., None] * np.asarray(rgb)


def test_a_wide_arch_is_split_into_sub_lights_that_sum_to_it():
    img = _arch()
    whole = lights.extract_lights(img)
    split = lights.extract_lights(img, split_deg=4.0, split_slots=4)
    (arch,) = whole.lights
    # ceil((8.95 / 4)^2) = 6 sub-lights wanted, 1 + 4 slots given.
    assert math.degrees(arch.area_spread) == pytest.approx(8.95, abs=0.01)
    assert lights.split_counts(whole.lights, math.radians(4.0), 4) == [5]
    assert len(split.lights) == 5
    # The same region, partitioned: the residual is unchanged, the excesses and powers add up.
    np.testing.assert_array_equal(split.residual, whole.residual)
    np.testing.assert_allclose(sum(split.excess), whole.excess[0], rtol=1e-6, atol=1e-6)
    power = sum(sub.power for sub in split.lights)
    np.testing.assert_allclose(power, arch.power, rtol=1e-9)
    assert split.lights_energy == pytest.approx(whole.lights_energy, rel=1e-9)
    assert sum(sub.n_texels for sub in split.lights) == arch.n_texels
    lum = img @ lights.LUMA
    for sub, excess in zip(split.lights, split.excess, strict=True):
        np.testing.assert_array_equal(sub.whole.power, arch.power)
        assert sub.spread < 0.35 * arch.spread
        assert sub.direction @ arch.direction > math.cos(math.radians(15.0))
        mine = (excess @ lights.LUMA) > 0
        assert sub.peak_luminance == pytest.approx(lum[mine].max(), rel=1e-6)
    # Deterministic: the same input gives the same sub-lights.
    again = lights.extract_lights(img, split_deg=4.0, split_slots=4)
    for a, b in zip(split.lights, again.lights, strict=True):
        np.testing.assert_array_equal(a.direction, b.direction)


def test_sub_lights_shade_an_arch_that_one_ellipse_cannot():
    """The arch's exact single scatter (F = 1) on the 24 px probe against the light model of
    the whole arch as one uniform ellipse (its moments) and as 5 sub-lights: relL2 49.3 / 20.4%
    against 2.6 / 0.5% at rough 0.2 / 0.3 (measured)."""
    from addon.core.light_shading import lights_array
    from tools.light_shapes import model_error

    img = _arch()
    whole = lights.extract_lights(img)
    split = lights.extract_lights(img, split_deg=4.0, split_slots=4)
    for rough, one_at_least, split_at_most in ((0.2, 0.4, 0.03), (0.3, 0.15, 0.01)):
        one = model_error(lights_array(whole.lights, 1), whole.excess[0], 24, rough)
        rows = lights_array(split.lights, len(split.lights))
        subs = model_error(rows, whole.excess[0], 24, rough)
        assert one > one_at_least and subs < split_at_most, (rough, one, subs)


def test_slots_go_to_the_strongest_wide_light_and_never_to_a_compact_one():
    sun = ([0.2, -0.9, 0.4], math.radians(0.5), [20000.0, 19000.0, 18000.0])
    img = _sky_with_suns([sun]) + _arch(rgb=(30.0, 28.0, 25.0)) - _sky_with_suns([])
    whole = lights.extract_lights(img)
    assert whole.lights[0].spread < math.radians(1.0)  # the sun is the strongest
    assert lights.split_counts(whole.lights, math.radians(4.0), 2) == [1, 3]
    split = lights.extract_lights(img, split_deg=4.0, split_slots=2)
    assert len(split.lights) == 4 and split.lights[0].whole is None
    for sub in split.lights[1:]:
        np.testing.assert_array_equal(sub.whole.power, whole.lights[1].power)
    # A light no wider than split_deg stays whole, whatever the slots.
    assert lights.split_counts(whole.lights, math.radians(10.0), 4) == [1, 1]
    off = lights.extract_lights(img, split_deg=4.0, split_slots=0)
    assert [a.power.tolist() for a in off.lights] == [a.power.tolist() for a in whole.lights]


def test_split_parameters_are_checked():
    for bad in ({"split_deg": -1.0, "split_slots": 2}, {"split_deg": 4.0, "split_slots": -1}):
        with pytest.raises(ValueError, match="split"):
            lights.extract_lights(np.ones((16, 32, 3)), **bad)


def test_the_bake_schedules_sub_lights_as_their_whole_light():
    """Sub-lights leave the levels with the light they were split from (bake.schedule_size):
    out of the levels from their own, smaller size they took held-out forest's gold at rough
    0.2 from 1.40 to 3.40% relL2 (tools/term_errors.py --split)."""
    from addon.core import light_shading
    from addon.core.env import bake

    img = _arch()
    cfg = bake.EnvConfig(lights_max=2)
    assert cfg.lights_split_deg > 0 and cfg.lights_split_slots > 0  # on by default
    split = bake.extract_lights(img, cfg)
    whole = lights.extract_lights(img, max_spread=math.radians(cfg.lights_wide_deg))
    assert len(split.lights) == 1 + cfg.lights_split_slots
    sizes = {bake.schedule_size(sub, cfg) for sub in split.lights}
    assert sizes == {bake.schedule_size(whole.lights[0], cfg)}
    # The bake's lights array: a row per light made, lights_max rows at least.
    small = np.ascontiguousarray(img[::4, ::4])
    few = bake.bake_terms(small, bake.EnvConfig(lights_max=1, lights_split_slots=2))
    assert few.lights.shape[0] == 3 and np.all(few.lights[:, 4:7] > 0)
    from_level = few.lights[:, light_shading.FROM_LEVEL]
    assert np.all(from_level == from_level[0])
    none = bake.bake_terms(small, bake.EnvConfig(lights_max=3, lights_split_deg=0.0))
    assert none.lights.shape[0] == 3 and np.all(none.lights[1:, 4:7] == 0)
    off = dataclasses_replace(cfg, lights_split_deg=0.0)
    assert "lights_split_deg" not in off.to_json() and "lights_split_deg" in cfg.to_json()


def dataclasses_replace(obj, **kw):
    import dataclasses

    return dataclasses.replace(obj, **kw)


def test_the_bake_keeps_at_most_eight_light_rows():
    """bake.MAX_LIGHT_ROWS: what the residual table was fitted with (4 + 4 lights); the split's
    slots shrink to fit, more lights than that are refused."""
    from addon.core.env import bake

    img = _arch()
    assert bake.MAX_LIGHT_ROWS == 8
    five = bake.extract_lights(img, bake.EnvConfig(lights_max=5, lights_split_slots=4))
    assert len(five.lights) == 4  # 1 + the 3 slots left of 8
    eight = bake.extract_lights(img, bake.EnvConfig(lights_max=8, lights_split_slots=4))
    assert len(eight.lights) == 1
    with pytest.raises(ValueError, match="at most 8"):
        bake.extract_lights(img, bake.EnvConfig(lights_max=9))
