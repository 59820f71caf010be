"""Numerical stability (issue 6): property-based checks with fixed seeds.

* Random small HDRIs, with NaN / inf / negative texels sprinkled in, bake to finite,
  non-negative maps that never exceed the brightest sanitised texel (every term is a weighted
  average of the radiance).
(The node group's furnace under random parameters is in tests/test_node_group_furnace.py.)
"""

import warnings

import numpy as np
import pytest

from addon.core.env import bake as env_bake
from addon.core.quadrature import seeded_rng

SMALL = env_bake.EnvConfig(
    specular_levels=9,
    specular_heights=(16, 8, 8, 8, 8, 8, 8, 8),
    multiple_height=8,
    diffuse_height=8,
)


def random_hdri(rng, h=16):
    img = np.exp(rng.normal(0.0, 2.0, (h, 2 * h, 3))).astype(np.float32)
    img[rng.integers(0, h), rng.integers(0, 2 * h)] = 5e4  # a small intense "sun"
    bad = rng.random(img.shape[:2]) < 0.02
    img[bad] = rng.choice([np.nan, np.inf, -np.inf, -3.0], size=(bad.sum(), 1))
    return img


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_hdris_bake_to_bounded_weighted_averages(seed):
    rng = seeded_rng(seed)
    img = random_hdri(rng)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        baked = env_bake.bake_environment(img, SMALL)
    clean = np.where(np.isfinite(img) & (img > 0), img, 0.0)
    top = float(clean.max())
    for _name, _kind, _params, image in baked.images():
        assert np.all(np.isfinite(image))
        assert image.min() >= 0.0
        assert image.max() <= top * (1 + 1e-5)


def test_values_beyond_half_float_range_are_kept_exactly():
    from addon.core.env import hdri

    img = np.ones((16, 32, 3), np.float32)
    img[3, 7] = (1e6, 70000.0, 123456.7)
    out, _ = hdri.prepare(img)
    assert out.dtype == np.float32
    np.testing.assert_array_equal(out[3, 7], img[3, 7])


def test_truncated_exr_is_a_clear_error(tmp_path):
    from addon.core import exr
    from addon.core.env import hdri

    path = tmp_path / "full.exr"
    exr.write_exr(str(path), np.random.default_rng(2).random((64, 128, 3)).astype(np.float32))
    data = path.read_bytes()
    cut = tmp_path / "truncated.exr"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(hdri.HdriError, match="truncated.exr"):
        hdri.prepare(str(cut))
