"""Bright texels (suns, lamps) handled exactly, the rest of the environment on coarse grids.

The prefilter and the M/Q convolutions read an area-averaged source of twice the output height
(prefilter.py). That is accurate for smooth radiance, but a sun of a few texels carrying a
large share of the energy (bundled sunrise.exr: 26 texels hold 54 % of it) is then moved to a
coarse texel centre, a visible error near the sun for sharp kernels. So the working image is
split (``split``):

    L = residual + sum_b excess_b delta(w - w_b)

where the bright texels b are the (at most MAX_COUNT) texels whose mean-RGB luminance Y exceeds
TAU times the image's solid-angle-weighted mean, ranked by excess power; the residual keeps
each bright texel clamped to the threshold (colour kept: L * thr / Y), the excess
L (1 - thr / Y) Omega_b is a point light at the texel centre w_b. The split is exact: the
residual plus the excess is the input, texel for texel.

``convolve_split`` convolves the residual's coarse pyramid level with the FFT engine and adds
each point light with the kernel evaluated exactly at every output texel; both parts share
the coarse texel sum of the kernel as normaliser, so constants are still reproduced.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from . import equirect
from . import kernels as kernel_mod
from .convolve import zonal_convolve_many

#: Threshold on luminance in units of the mean (issue 3 suggests 10x for light extraction;
#: the bake only needs the few texels that dominate). Measured in docs/environment.md.
TAU = 64.0
#: Largest number of point lights kept (ranked by excess power); cost ~ output texels x count.
MAX_COUNT = 256


@dataclasses.dataclass(frozen=True)
class Bright:
    """Point lights: unit directions (N, 3) float64 and excess power L Omega (N, C) float64."""

    directions: np.ndarray
    power: np.ndarray

    @property
    def count(self):
        return int(self.directions.shape[0])


def split(image, tau=TAU, max_count=MAX_COUNT):
    """(residual float32, Bright) with residual + point lights == image (see module doc)."""
    img = np.asarray(image, dtype=np.float32)
    h, w, n_c = img.shape
    om = equirect.row_solid_angles(h, w)
    y = img.mean(axis=2, dtype=np.float64)
    mean = float((y * om[:, None]).sum() / (4.0 * np.pi))
    empty = Bright(np.zeros((0, 3)), np.zeros((0, n_c)))
    if not mean > 0.0 or max_count < 1:
        return img, empty
    thr = tau * mean
    rows, cols = np.nonzero(y > thr)
    if rows.size == 0:
        return img, empty
    excess = (y[rows, cols] - thr) * om[rows]
    order = np.argsort(-excess, kind="stable")[: int(max_count)]
    rows, cols = rows[order], cols[order]
    keep = (thr / y[rows, cols]).astype(np.float64)  # residual share of each bright texel
    val = img[rows, cols].astype(np.float64)
    residual = img.copy()
    residual[rows, cols] = (val * keep[:, None]).astype(np.float32)
    # Excess = input - residual exactly as stored (float32 residual), so the split is exact.
    power = (val - residual[rows, cols].astype(np.float64)) * om[rows][:, None]
    dirs = equirect.directions(h, w)[rows, cols]
    return residual, Bright(dirs, power)


#: Kernel samples per chunk of point_sums (float32): 4 MB, so the pass stays in cache.
POINT_CHUNK = 1 << 20


def point_sums(bright, out_h, out_w, kernels):
    """Unnormalised sum_b K(x(n, w_b)) power_b at every output texel, per kernel: a list of
    (out_h, out_w, C) float64. The angles are computed once for all kernels."""
    # float64 dot products: near a light x = (1 - n.w) / 2 is small and a sharp kernel's
    # relative slope is ~2 / alpha^2, so float32 rounding of n.w (6e-8) is too coarse (measured
    # 2.6e-4 of the mean in test_every_term_matches_dense_sum).
    n = equirect.directions(out_h, out_w).reshape(-1, 3)
    power = bright.power.astype(np.float32)  # float32 sums of <= MAX_COUNT terms: ~1e-7
    outs = [np.empty((n.shape[0], power.shape[1]), np.float64) for _ in kernels]
    step = max(1, POINT_CHUNK // max(1, bright.count))  # output texels per chunk (cache-sized)
    for s in range(0, n.shape[0], step):
        t = n[s : s + step] @ bright.directions.T
        t *= -0.5
        t += 0.5
        x = np.clip(t, 0.0, 1.0, out=t).astype(np.float32)
        for out, k in zip(outs, kernel_mod.evaluate(kernels, x), strict=True):
            out[s : s + step] = k @ power
    return [out.reshape(out_h, out_w, -1) for out in outs]


def convolve_split_many(residual_src, bright, out_h, out_w, kernels, x_max=0.5, point_kernels=None):
    """Residual by the FFT engine plus the point lights exactly, for each kernel: a list of
    float32 (out_h, out_w, C) images. x_max: the kernels' common support (zonal_convolve_many);
    point_kernels: the kernels the lights see (default: the same), e.g. the uncut kernels when
    `kernels` cut a sharp lobe's tail (prefilter.prefilter)."""
    res = zonal_convolve_many(residual_src, out_h, out_w, kernels, x_max=x_max, return_norm=True)
    if bright.count == 0:
        return [img for img, _ in res]
    pts = point_sums(bright, out_h, out_w, point_kernels or kernels)
    return [
        (img + p / norm[:, None, None]).astype(np.float32)
        for (img, norm), p in zip(res, pts, strict=True)
    ]


def convolve_split(residual_src, bright, out_h, out_w, kernel):
    """convolve_split_many for one kernel."""
    return convolve_split_many(residual_src, bright, out_h, out_w, [kernel])[0]
