"""The default rung (5) against the exact model on the hardest bundled case, in numpy.

The node group's numpy evaluation (node_groups._eval, which tests/test_probe_blender.py checks
Eevee against) of the whole material, through tools/term_errors.py, against
probe_reference.render_exact. docs/accuracy_training.md measures the same case in Eevee.
"""

import os
import warnings

import numpy as np
import pytest

from addon.core import probe_reference as pr
from addon.core.env import bake, hdri
from tools.beyond_split_sum import bundled_hdris
from tools.term_errors import MATERIALS, term_images


def _bundled(name):
    paths = [p for p in bundled_hdris() if os.path.basename(p) == f"{name}.exr"]
    if not paths:
        pytest.skip(f"{name}.exr: Blender's bundled HDRIs are not installed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return hdri.prepare(paths[0])[0]


def test_the_default_meets_the_goal_on_studio_gold_at_rough_0_2():
    """Studio gold at rough 0.2, 32 px: within the issue's 3% on both figures (1.21 / 1.88%
    relL2 / MRE, 2.45 / 1.94% with the softboxes as whole lights: `tools/turn_sweep.py --hdris
    studio --turns 0,137.5 --rough 0.2 [--halo-kurtosis 0]`; 0.92 / 1.95% with the tables
    fitted before c03e4b6, at turn 0 only). Scheduled by their spread, studio's strip light
    stayed in the levels that row 0.2's lookups read, and the MRE was 3.32%
    (docs/beyond_split_sum.md "Scheduling lights by their area")."""
    env = _bundled("studio")
    b = bake.bake_terms(env, bake.EnvConfig(lights_max=bake.DEFAULT_LIGHTS))
    r, g, rho = MATERIALS["gold"]
    ref, _ = pr.render_exact(env, 32, 0.2, r, g, rho)
    got = sum(term_images(b, 32, 0.2, "gold").values())
    rel, mre = pr.metrics(got, ref)
    assert np.isfinite(rel) and rel < 0.03 and mre < 0.03, (rel, mre)


def test_core_and_halo_keep_studio_turned_within_the_goal():
    """Studio turned 137.5 degrees about +Z (its largest softbox's highlight at mu_o 0.53), gold
    at rough 0.2, 32 px: 1.69 / 1.58% with the softboxes as core and halo, 13.36 / 1.67% as
    whole lights (the same turn_sweep command; env/halos.py; docs/beyond_split_sum.md "Lights
    with a halo"; 2.97 / 1.91 and 14.19 / 2.00% with the tables fitted before c03e4b6)."""
    import dataclasses

    from tools.beyond_split_sum import prepared_hdri

    _bundled("studio")  # skips without the bundled HDRIs
    env = prepared_hdri("studio", 137.5)
    r, g, rho = MATERIALS["gold"]
    ref, _ = pr.render_exact(env, 32, 0.2, r, g, rho)
    config = bake.EnvConfig(lights_max=bake.DEFAULT_LIGHTS)
    figures = {}
    for halo in (config.lights_halo_kurtosis, 0.0):
        b = bake.bake_terms(env, dataclasses.replace(config, lights_halo_kurtosis=halo))
        figures[halo] = pr.metrics(sum(term_images(b, 32, 0.2, "gold").values()), ref)
    rel, mre = figures[config.lights_halo_kurtosis]
    assert rel < 0.03 and mre < 0.03, figures
    assert figures[0.0][0] > 0.1, figures  # the whole softboxes' ellipses: the test can fail
