"""GGX-prefiltered radiance levels (the single-scatter half of the split sum).

Karis 2013 (THEORY 5.1, 5.4): with the "n = v = R" assumption the prefiltered radiance at
reflection direction R is

    P(R; rough) = sum_l L(l) D(h) (n.l)+ dOmega_l / sum_l D(h) (n.l)+ dOmega_l,   n = v = R,

the GGX distribution of half vectors pushed to light directions, weighted by n.l and
normalised by the sum of weights (Filament's and Eevee-legacy's importance-sampled form
estimates the same ratio). alpha = rough^2 (THEORY conventions).

Roughness-to-level mapping (default 17 levels, DEFAULT_ROUGH): rough 0, 0.05, ..., 0.3 in
steps of 0.05, then 0.4, ..., 1.0 in steps of 0.1, then 1.25, 1.5 and 2; alpha = rough^2. A
shader picks the level pair around its roughness and blends linearly in rough. Level 0 is the
working source itself (rough 0, a mirror). The three levels above rough 1 are the same kernel
at alpha > 1 (D then grows towards grazing half vectors, so the kernel is wider than the
cosine lobe of alpha = 1): no material roughness reads them, only the fitted lookups of issue
4's rungs 4 and 5 (lookup_mix: a lookup reads clamp(s rough, 0, 2)). A rough-1 GGX lobe is
zonal about n, its shape running from 2 mu / (1 + mu) at mu_o = 1 to nearly uniform at
grazing, wider than the cosine the rough-1 level gives; the wider levels cover that range
(docs/beyond_split_sum.md "Levels wider than rough 1").

Why this spacing (docs/environment.md, "Level spacing"): blending two levels only approximates
the lobe in between, and with the talk's uniform 9 levels (rough l / 8) the exact prefiltered
radiance at rough 0.05 / 0.2 was missed by 27% / 24% relL2 on city.exr (bright sun) from the
blend alone; spacing 0.05 below rough 0.3 brings every midpoint to <= 6% there and <= 2% on
forest.exr (tests/test_env_levels.py pins the spacing).
Resolution shrinks with roughness: level l's height is the smallest power of two with
H >= LOBE_TEXELS / alpha (the lobe's half width at half maximum, 1.29 alpha radians, spans
about 2 texels), clamped to [32, MAX_LEVEL_HEIGHT] and to the working height; the source is
SOURCE_FACTOR times the output height. A level count other than the default gives uniform
levels l / (n - 1) (the talk's 9 mips with n = 9).

Sharp levels sum the kernel's core (kernels.ggx_support: all but GGX_TAIL = 0.1% of its
weight; rough 0.05 keeps 8.8 degrees, 0.1 keeps 29, 0.15 keeps 47) at full size, which makes
the two 512-row levels about 3x cheaper, and put the far tail back from a coarse grid of
FAR_HEIGHT rows (``_with_far_tails``; the bright texels always see the whole kernel). The tail
is 0.1% of the weight but, under a light 1000x brighter than the dark part of the sky, most of
what the dark part's texels see: renormalised over the core, studio.exr's levels at rough
0.05-0.2 were 2-6% off per texel on average, with the far tails 0.07-0.13%
(tests/test_env_levels.py; docs/environment.md). Each level is
an exact texel sum (``convolve.zonal_convolve_many``) over an area-averaged source level of
twice the output height (the pyramid of ``hdri.pyramid``) plus the bright texels as exact
point lights (``bright.py``), so the cost is about H_out * 2 H_out * 4 H_out
kernel samples per level, whatever the input size. The error of using the coarser source
instead of every input texel is measured by ``python -m addon bench env``.
"""

from __future__ import annotations

import numpy as np

from . import equirect, kernels
from .bright import convolve_split_many, point_sums
from .convolve import zonal_convolve_many

#: Roughness of the default levels (see the module docstring).
DEFAULT_ROUGH = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0) + (
    1.25,
    1.5,
    2.0,
)
#: Default number of prefiltered levels.
LEVELS = len(DEFAULT_ROUGH)
#: Level height rule: H >= LOBE_TEXELS / alpha, H in [32, MAX_LEVEL_HEIGHT].
LOBE_TEXELS = 4.9
MAX_LEVEL_HEIGHT = 512
#: Source height / output height for each convolution.
SOURCE_FACTOR = 2
#: Output height of the grid the cut tails of sharp levels are summed on (_with_far_tails; 0 =
#: no far tails, the cut kernel renormalised as before).
FAR_HEIGHT = 64


def level_height(rough):
    """Output height of a level: the power of two H >= LOBE_TEXELS / alpha in [32, 512]."""
    alpha = max(float(rough) ** 2, 1e-12)
    h = 2 ** int(np.ceil(np.log2(max(LOBE_TEXELS / alpha, 1.0))))
    return int(min(max(h, 32), MAX_LEVEL_HEIGHT))


#: Output heights of levels 1.. for the default levels (level 0 is the working source): the
#: level_height rule, with rough 0.3 and 0.4 one octave finer (measured 1.5% from the exact
#: prefiltered radiance at 64 / 32 rows on city.exr; tests/test_env_levels.py checks the levels).
HEIGHTS = (512, 512, 256, 128, 128, 128, 64, 32, 32, 32, 32, 32, 32, 32, 32, 32)


def level_roughness(n_levels=LEVELS):
    """DEFAULT_ROUGH for the default count, else uniform rough_l = l / (n_levels - 1)."""
    n = int(n_levels)
    if n < 2:
        raise ValueError(f"need at least 2 prefiltered levels, got {n}")
    if n == LEVELS:
        return list(DEFAULT_ROUGH)
    return [i / (n - 1) for i in range(n)]


def plan(working_height, n_levels=LEVELS, heights=HEIGHTS, source_factor=SOURCE_FACTOR):
    """[(rough, out_height, source_height)] per level; level 0 has out = source = working."""
    roughs = level_roughness(n_levels)
    if len(heights) != len(roughs) - 1:
        raise ValueError(f"{len(roughs) - 1} level heights needed, got {len(heights)}")
    out = [(0.0, int(working_height), int(working_height))]
    for rough, h in zip(roughs[1:], heights, strict=True):
        h = min(int(h), int(working_height))
        out.append((rough, h, min(h * int(source_factor), int(working_height))))
    return out


def _with_far_tails(pyr, bright, out_h, src_h, alphas, cuts, cut_kernels, far_height):
    """Levels of one size whose kernels (cut_kernels: kernels.ggx cut at x = cuts,
    kernels.ggx_support) get their cut tails back: the core as an exact texel sum at full size,
    the far tail (kernels.ggx_far) as a texel sum over the pyramid's 2 far_height-row level into
    far_height rows, bilinearly upsampled, and both normalised by their common weight sum (so
    the level is the whole kernel's average, not the core's). The far tail is smooth (it starts
    at least 8.8 degrees from the lobe's centre), so its coarse grid costs a small fraction of
    the core's sum."""
    far_out = min(int(far_height), out_h)
    far_src = min(2 * far_out, max(pyr))
    if far_src not in pyr:
        raise ValueError(
            f"far_height must be 0 (off) or a power of two the pyramid holds ({sorted(pyr)}), "
            f"got {far_height}"
        )
    w = 2 * out_h
    core = zonal_convolve_many(
        pyr[src_h],
        out_h,
        w,
        cut_kernels,
        x_max=max(cuts),
        normalise=False,
        return_norm=True,
    )
    far_kernels = [kernels.ggx_far(a, c) for a, c in zip(alphas, cuts, strict=True)]
    far = zonal_convolve_many(
        pyr[far_src], far_out, 2 * far_out, far_kernels, normalise=False, return_norm=True
    )
    points = (
        point_sums(bright, out_h, w, [kernels.ggx(a) for a in alphas])
        if (bright is not None and bright.count)
        else [0.0] * len(alphas)
    )
    dirs = equirect.directions(out_h, w)
    lat_out = equirect.row_latitudes(out_h)
    lat_far = equirect.row_latitudes(far_out)
    order = np.argsort(lat_far)
    out = []
    for (c_sum, c_norm), (f_sum, f_norm), p, cut in zip(core, far, points, cuts, strict=True):
        if cut >= 0.5:  # nothing cut: the core is the whole kernel
            total, norm = c_sum.astype(np.float64) + p, c_norm
        else:
            total = c_sum.astype(np.float64) + p + equirect.sample_bilinear(f_sum, dirs)
            norm = c_norm + np.interp(lat_out, lat_far[order], f_norm[order])
        out.append((total / norm[:, None, None]).astype(np.float32))
    return out


def prefilter(
    pyr,
    levels,
    progress=None,
    bright=None,
    level0=None,
    tail=kernels.GGX_TAIL,
    far_height=FAR_HEIGHT,
):
    """Prefiltered images for a plan; pyr maps height -> area-averaged working image.

    With bright (bright.Bright point lights split off the working image), pyr holds the
    residual's pyramid and level0 the unsplit working image (bright.py). tail: the kernel
    weight a level leaves out of the residual's full-size texel sum (kernels.ggx_support; 0 =
    none); far_height: the rows of the coarse grid that sums it instead (_with_far_tails; 0 =
    dropped, the core renormalised); the point lights always get the whole kernel. Returns a
    list of (H_l, 2 H_l, 3) float32 equirect images.
    """
    images = [None] * len(levels)
    groups = {}  # levels of equal output and source size share one convolution pass
    for i, (rough, out_h, src_h) in enumerate(levels):
        if rough == 0.0:
            images[i] = np.array(pyr[src_h] if level0 is None else level0, dtype=np.float32)
        else:
            groups.setdefault((out_h, src_h), []).append(i)
    for (out_h, src_h), idx in groups.items():
        if progress:
            rs = ", ".join(f"{levels[i][0]:.3f}" for i in idx)
            progress(f"specular levels {idx}: rough {rs}, {2 * out_h}x{out_h}")
        alphas = [levels[i][0] ** 2 for i in idx]
        cuts = [kernels.ggx_support(a, tail) if tail > 0 else 0.5 for a in alphas]
        ks = [kernels.ggx(a, cut) for a, cut in zip(alphas, cuts, strict=True)]
        x_max = max(cuts)
        if far_height and min(cuts) < 0.5:
            res = _with_far_tails(pyr, bright, out_h, src_h, alphas, cuts, ks, far_height)
        elif bright is None:
            res = zonal_convolve_many(pyr[src_h], out_h, 2 * out_h, ks, x_max=x_max)
        else:
            full = [kernels.ggx(a) for a in alphas]
            res = convolve_split_many(
                pyr[src_h], bright, out_h, 2 * out_h, ks, x_max=x_max, point_kernels=full
            )
        for i, img in zip(idx, res, strict=True):
            images[i] = img
    return images
