"""Core and halo: a light with a dim halo, shaded as two lights (issue 4, rung 5).

The node group shades an extracted light (lights.py) as the uniform ellipse of its power's
second moments (light_shading.ellipse_ndf), and a dim halo far out inflates them. studio.exr's
main softbox is a uniform 3-degree disc for 90% of its power (power quantiles 1.46 / 2.11 /
2.61 / 2.95 degrees at 25 / 50 / 75 / 90%; the disc's own 1.50 / 2.12 / 2.60 / 2.85) with 10%
out to 7 degrees, so its RMS angle is 2.52 degrees, not the disc's 2.12: its ellipse is 19% too
wide and its highlight too low. Turned 137.5 degrees about +Z, where that highlight sits at
mu_o 0.53 and the ellipse stretches across by 1 / v.h, gold at rough 0.2 read 14.19% relL2
with the whole light (13.36% with the tables since c03e4b6: `tools/turn_sweep.py --hdris studio
--turns 137.5 --rough 0.2 --halo-kurtosis 0`; the light alone: `tools/light_shapes.py --hdri
studio --halo-kurtosis 0`; docs/beyond_split_sum.md "Lights with a halo").

The test: whitened by the moments about the light's direction (z = (p.a / sigma_a, p.b /
sigma_b), p the texel's offset in the plane perpendicular to the direction, a the light's
major axis, b = direction x a, sigma the RMS offsets along them), any uniform ellipse is a
uniform disc of radius 2, whose kurtosis K = E|z|^4 / (E|z|^2)^2 under the power is 4/3
(studio's softboxes 2.9 and 2.6). A light with K above ``kurtosis`` becomes
two lights: its core, the texels within sqrt 2 x the power's median |z| (the radius of the
uniform disc with that median), and its halo, the rest; each is a Light of its own texels
(power, direction, spread, shape) scheduled as the whole light (Light.whole), so residual +
lights = image still holds. They take the rows the extraction left, strongest light first.

Only wide lights (the bake passes min_spread = EnvConfig.lights_max_spread_deg, 1 degree): a
compact light is far narrower than the lobes it is shaded for from rough 0.2. Split or not,
city's sun (kurtosis 8.0) and night's and sunset's lights (2.4-64) move the default rung's gold
at rough 0.2, 0.3 and 0.5 by at most 0.005 points, sunrise's sun (64) by 0.03-0.33 (turns 0
and 137.5; `tools/turn_sweep.py --turns 0,137.5 --halo-min-deg 0` against the default), while
night's bake would take 8 light rows instead of 4.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import equirect
from . import lights as lights_mod

#: A light whose whitened kurtosis is above this is split (a uniform ellipse has 4/3).
HALO_KURTOSIS = 2.0
#: Lights of fewer texels stay whole: their moments say little about a profile.
HALO_MIN_TEXELS = 16


def _frame(light):
    """(a, b): the light's major axis and direction x axis; any frame of the plane
    perpendicular to the direction for a light without an axis."""
    l = np.asarray(light.direction, np.float64)
    a = np.asarray(light.axis, np.float64)
    if not np.linalg.norm(a) > 0.5:
        a = lights_mod.tangent_frame(l)[0]
    a = a - (a @ l) * l
    a /= np.linalg.norm(a)
    return a, np.cross(l, a)


def whitened_radii(light, excess, om, d):
    """(on (H, W): texels of positive power, w (N,) their luminance power, |z|^2 (N,)) of a
    light's excess image (H, W, 3) whitened about its direction (module docstring); None when a
    moment vanishes (a line of texels, a single texel)."""
    w = (np.asarray(excess, np.float64) @ lights_mod.LUMA) * om
    on = w > 0
    if not on.any():
        return None
    w, dirs = w[on], d[on]
    a, b = _frame(light)
    pa, pb = dirs @ a, dirs @ b
    total = float(w.sum())
    var_a, var_b = float(w @ (pa * pa)) / total, float(w @ (pb * pb)) / total
    if not (var_a > 0 and var_b > 0):
        return None
    return on, w, pa * pa / var_a + pb * pb / var_b


def whitened_profile(light, excess, om, d):
    """(kurtosis, core radius) of a light's power in whitened offsets (module docstring);
    (0, inf) when the moments are degenerate."""
    got = whitened_radii(light, excess, om, d)
    return (0.0, np.inf) if got is None else _profile(got[1], got[2])


def _profile(w, r2):
    """(kurtosis, core radius) of whitened squared radii r2 under the power w."""
    total = float(w.sum())
    kurtosis = float((w @ (r2 * r2)) / total / ((w @ r2) / total) ** 2)
    order = np.argsort(r2)
    median = r2[order][np.searchsorted(np.cumsum(w[order]) / total, 0.5)]
    return kurtosis, float(np.sqrt(2.0 * median))


def core_and_halo(light, excess, om, d, kurtosis=HALO_KURTOSIS, min_texels=HALO_MIN_TEXELS):
    """[(core, its excess), (halo, its excess)] of a light whose whitened kurtosis is above
    ``kurtosis``, or [(light, excess)] when it is not, has fewer than ``min_texels`` texels or
    a part would be empty. The excesses sum to ``excess``."""
    got = whitened_radii(light, excess, om, d) if light.n_texels >= min_texels else None
    if got is None:
        return [(light, excess)]
    on, w, r2 = got
    kurt, radius = _profile(w, r2)
    if not kurt > kurtosis:
        return [(light, excess)]
    core = np.zeros(on.shape, dtype=bool)
    core[on] = r2 <= radius * radius
    halo = on & ~core
    if not core.any() or not halo.any():
        return [(light, excess)]
    excess = np.asarray(excess, np.float64)
    floor = light.peak_luminance - float((excess @ lights_mod.LUMA).max())  # its excess's floor
    whole = light.whole if light.whole is not None else light
    return [lights_mod.part_light(excess, m, om, d, floor, whole) for m in (core, halo)]


def split_halos(extraction, rows, kurtosis=HALO_KURTOSIS, min_spread=0.0):
    """The LightExtraction with each heavy-tailed light of spread above ``min_spread`` (radians)
    as its core and halo (core_and_halo), strongest first, while the lights fit in ``rows``
    (the same object when none is split); the residual is unchanged."""
    if not kurtosis >= 0:
        raise ValueError(f"the halo kurtosis must be >= 0 (0: off), got {kurtosis}")
    lights, excess = list(extraction.lights), list(extraction.excess)
    if not (kurtosis > 0 and any(light.spread > min_spread for light in lights)):
        return extraction  # off, or no light wide enough (night's compact lights: no work)
    h, w = extraction.residual.shape[:2]
    om, d = equirect.solid_angles(h, w), equirect.directions(h, w)
    left = int(rows) - len(lights)
    out = []
    for light, ex in zip(lights, excess, strict=True):
        wide = light.spread > min_spread
        got = core_and_halo(light, ex, om, d, kurtosis) if left > 0 and wide else [(light, ex)]
        left -= len(got) - 1
        out.extend(got)
    if len(out) == len(lights):
        return extraction  # no light split
    return dataclasses.replace(
        extraction,
        lights=[p[0] for p in out],
        excess=[np.asarray(p[1], np.float32) for p in out],
    )
