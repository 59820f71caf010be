"""Light extraction: compact bright regions of an HDRI as a few lights plus a residual.

Issue 3 "Light extraction" and BEYOND_SPLIT_SUM.md ("Light extraction plus a fitted mixture"):

1. Luminance Y = 0.2126 R + 0.7152 G + 0.0722 B (Rec. 709); its solid-angle-weighted mean
   Y_mean over the sphere (exact texel solid angles, ``equirect.solid_angles``).
2. Threshold T = k Y_mean (default k = 10); texels with Y > T form the mask.
3. 8-connected regions of the mask. Neighbours wrap in u (the seam is continuous), and a texel
   in the first (last) row also touches the texels across the pole: columns i + W/2 - 1 ..
   i + W/2 + 1 of the same row. Labelled by vectorised min-label hooking with pointer jumping
   (a union-find without Python loops over texels; O(log n) sweeps for compact regions).
4. Each texel's excess over the threshold keeps its colour: excess = L (1 - T / Y) where Y > T,
   so L - excess has luminance exactly T. A region's light:
       power       P = sum excess dOmega                    (RGB; radiance x sr)
       direction   the luminance-power-weighted mean of the texel directions, normalised
       solid_angle Omega = sum dOmega (sr); angular_radius = acos(1 - Omega / (2 pi)), the
                   radius of a disc (spherical cap) of that solid angle
   The strongest ``max_lights`` regions by luminance power are kept (default 4).
4b. Shape: the second moments of a kept light's luminance power in the plane perpendicular
   to its direction l, C = sum w p p^T / sum w with p = d - (d.l) l (w as for the spread), give
   its major axis (C's leading eigenvector) and its aspect sqrt(lambda_min / lambda_max):
   studio.exr's strip light reads 3.97 x 0.41 degrees RMS, which the round light of the same
   spread (3.99 degrees) shades with 22.0% relL2 of its own single scatter at rough 0.2 and the
   ellipse of these moments with 1.0% (tools/light_shapes.py; docs/beyond_split_sum.md,
   "Elongated lights").
5. Residual: the kept regions' texels are clamped to luminance T (colour kept); with
   ``clamp="all"`` every texel above T is clamped (the extra regions' excess is then dropped).
   With the default ``clamp="kept"``, residual + lights = image exactly: the energy is conserved.
6. Growing (``grow_k``, hysteresis thresholding as in Canny 1986): clamped at T, a light's
   region leaves a plateau of luminance T in the residual, often 1000x its dark surround (the
   bundled studio.exr's softboxes), which the residual's prefiltered lookups spill onto the
   pixels that see the surround. For each factor g of ``grow_k`` (lowest first) a kept region
   is grown to the 8-connected region of Y > g Y_mean that holds it, and its excess taken over
   g Y_mean instead, when that region holds no other kept light and its power spread is at
   most ``grow_spread`` x the region's own (so a sun is not merged with the sky around it).

7. Splitting (``split_deg``, ``split_slots``): a wide region is not always an ellipse
   (courtyard.exr's 8-degree sky patch is an archway: a band with two pillars), and the
   uniform ellipse of its moments shades a synthetic archway with 20.4% relL2 of its own single
   scatter at rough 0.3, its 5 sub-lights with 0.5% (tests/test_lights.py; docs/
   beyond_split_sum.md "Wide lights as sub-lights"). Up to ``split_slots`` more
   lights are handed out in order of power: a kept light of area spread s (Light.area_spread)
   becomes up to ceil((s / split_deg)^2) sub-lights, the clusters of a power-weighted
   spherical k-means of its texels (split_light), each a light of its own (power, direction,
   spread and shape of its texels' excess), so that residual + lights = image still holds.
   A sub-light keeps its whole light (Light.whole), whose size the bake's schedule reads.

Input: NaN, inf and negative components are treated as 0 (a documented fallback, counted in
``extra["sanitised_components"]``; the bundled courtyard.exr has 12 tiny negatives).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import equirect
from .luma import LUMA

DEFAULT_K = 10.0
DEFAULT_MAX_LIGHTS = 4
#: Splitting (module docstring, step 7): at most this many Lloyd steps of the k-means.
KMEANS_ITERS = 50
#: Growing (module docstring, step 6): a grown region's power spread may be at most this factor
#: times the region's own.
GROW_SPREAD = 1.25


@dataclass
class Light:
    """One extracted light: direction (unit, Blender world axes), solid angle (sr), RGB power."""

    direction: np.ndarray
    solid_angle: float
    power: np.ndarray
    n_texels: int
    peak_luminance: float
    #: RMS angle (radians) of the light's luminance power about its direction: spread^2 =
    #: sum w |d - c|^2 / sum w = 2 (1 - |sum w d| / sum w), w = excess luminance x dOmega.
    spread: float = 0.0
    #: Unit major axis of the power's second moments in the plane perpendicular to direction
    #: (step 4b of the module docstring); zeros: no orientation (a round light).
    axis: np.ndarray = field(default_factory=lambda: np.zeros(3))
    #: RMS angle across the major axis over the RMS angle along it, in (0, 1]; 1: round.
    aspect: float = 1.0
    #: A sub-light (step 7): the light it was split from, which the bake's schedule reads
    #: (env/bake.schedule_size); None: a whole light.
    whole: Light | None = field(default=None, repr=False)

    @property
    def angular_radius(self):
        """Radius (radians) of a spherical cap with this solid angle."""
        return float(np.arccos(np.clip(1.0 - self.solid_angle / (2.0 * np.pi), -1.0, 1.0)))

    @property
    def area_spread(self):
        """The spread (radians) of the round light with this light's shape's area: the RMS
        angles along and across, sigma_1 and sigma_2 = aspect sigma_1, give sqrt(2 sigma_1
        sigma_2) = spread sqrt(2 aspect / (1 + aspect^2)) (a uniform ellipse of semi-axes a, b:
        sqrt(a b / 2), the spread of the disc of its area); the spread itself for a round light.
        The bake's schedule compares the lobe with this for a wider light
        (env/bake.schedule_size)."""
        q = float(self.aspect)
        return float(self.spread * np.sqrt(2.0 * q / (1.0 + q * q)))

    @property
    def luminance_power(self):
        return float(self.power @ LUMA)

    def to_dict(self):
        return {
            "direction": [float(v) for v in self.direction],
            "solid_angle_sr": float(self.solid_angle),
            "angular_radius_rad": self.angular_radius,
            "power_rgb": [float(v) for v in self.power],
            "n_texels": int(self.n_texels),
            "peak_luminance": float(self.peak_luminance),
            "spread_rad": float(self.spread),
            "axis": [float(v) for v in self.axis],
            "aspect": float(self.aspect),
        }


@dataclass
class LightExtraction:
    """Result of ``extract_lights``; energies are luminance x sr summed over the sphere."""

    lights: list
    residual: np.ndarray
    threshold: float
    mean_luminance: float
    k: float
    total_energy: float
    lights_energy: float
    unextracted_energy: float
    n_regions: int
    clamp: str = "kept"
    extra: dict = field(default_factory=dict)
    #: (H, W, 3) float32 excess radiance of each kept light (in the order of ``lights``).
    excess: list = field(default_factory=list, repr=False)

    def residual_keeping(self, indices):
        """The residual with the excess of the kept lights ``indices`` put back (float32): the
        environment with only the other lights taken out."""
        out = np.array(self.residual, dtype=np.float32)
        for j in indices:
            out += self.excess[j]
        return out

    @property
    def lights_fraction(self):
        """Share of the image's luminance energy carried by the kept lights."""
        return self.lights_energy / self.total_energy if self.total_energy > 0 else 0.0

    def to_manifest(self):
        return {
            "method": "luminance > k mean, 8-connected regions, strongest by power",
            "k": float(self.k),
            "threshold_luminance": float(self.threshold),
            "mean_luminance": float(self.mean_luminance),
            "n_regions": int(self.n_regions),
            "clamp": self.clamp,
            "lights_energy_fraction": float(self.lights_fraction),
            "unextracted_excess_fraction": float(self.unextracted_energy / self.total_energy)
            if self.total_energy > 0
            else 0.0,
            "lights": [light.to_dict() for light in self.lights],
        }


def _check(image):
    img = np.asarray(image)
    if img.ndim != 3 or img.shape[2] < 3 or img.shape[0] < 2 or img.shape[1] < 2:
        raise ValueError(f"image must be an (H, W, 3) equirect array, got shape {img.shape}")
    if not np.issubdtype(img.dtype, np.floating) and not np.issubdtype(img.dtype, np.integer):
        raise ValueError(f"image must hold real numbers, got dtype {img.dtype}")
    img = img[..., :3].astype(np.float64)
    bad = ~np.isfinite(img) | (img < 0)
    return np.where(bad, 0.0, img), int(bad.sum())


def _edges(mask):
    """Pairs (p, q) of flat indices of 8-connected masked neighbours (wrap in u, across poles)."""
    h, w = mask.shape
    idx = np.arange(h * w).reshape(h, w)
    pairs = []
    for dj, di in ((0, 1), (1, -1), (1, 0), (1, 1)):
        a = idx[: h - dj]
        b = np.roll(idx, -di, axis=1)[dj:]
        ok = mask[: h - dj] & np.roll(mask, -di, axis=1)[dj:]
        pairs.append((a[ok], b[ok]))
    for row in (0, h - 1):
        for di in (-1, 0, 1):
            cols = np.arange(w)
            other = (cols + w // 2 + di) % w
            ok = mask[row, cols] & mask[row, other] & (cols < other)
            pairs.append((idx[row, cols[ok]], idx[row, other[ok]]))
    return np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])


def label_regions(mask):
    """(labels (H, W) int, n): 8-connected components of a boolean equirect mask, -1 outside.

    Components are numbered 0..n-1 in order of their first texel (row-major).
    """
    mask = np.asarray(mask, dtype=bool)
    h, w = mask.shape
    a, b = _edges(mask)
    parent = np.arange(h * w)
    while True:
        pa, pb = parent[a], parent[b]
        lo = np.minimum(pa, pb)
        new = parent.copy()
        np.minimum.at(new, pa, lo)
        np.minimum.at(new, pb, lo)
        while True:  # pointer jumping: every node points at its root
            jumped = new[new]
            if np.array_equal(jumped, new):
                break
            new = jumped
        if np.array_equal(new, parent):
            break
        parent = new
    roots = parent.reshape(h, w)
    labels = np.full((h, w), -1, dtype=np.int64)
    if mask.any():
        uniq, inv = np.unique(roots[mask], return_inverse=True)
        labels[mask] = inv
        return labels, int(uniq.size)
    return labels, 0


def _excess_over(img, lum, region, floor):
    """L (1 - floor / Y) inside the boolean mask ``region``, 0 outside: the radiance above
    luminance ``floor``, colour kept (step 4 with floor T, step 6 with g Y_mean)."""
    scale = np.where(region, 1.0 - floor / np.where(region, lum, 1.0), 0.0)
    return img * scale[..., None]


def _region_stats(excess, om, d):
    """(power RGB, luminance-weighted centroid (3,), spread) of an excess image (H, W, 3) over
    texel solid angles om and directions d."""
    ex_om = excess * om[..., None]
    ylum = ex_om @ LUMA
    centroid = np.einsum("hw,hwc->c", ylum, d)
    weight = float(ylum.sum())
    mean_cos = min(np.linalg.norm(centroid) / weight, 1.0) if weight > 0 else 1.0
    return ex_om.sum(axis=(0, 1)), centroid, float(np.sqrt(2.0 * (1.0 - mean_cos)))


def tangent_frame(direction):
    """(t1, t2): unit vectors that make a right-handed frame with the unit ``direction``, t1
    perpendicular to +Z (to +X near the poles)."""
    l = np.asarray(direction, np.float64)
    helper = np.array([0.0, 0.0, 1.0]) if abs(l[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    t1 = np.cross(helper, l)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(l, t1)


def light_shape(excess, om, d, direction):
    """(axis (3,), aspect) of an excess image (H, W, 3) about the unit ``direction`` (step 4b):
    axis the major axis of the luminance power's second moments in the plane perpendicular to
    direction, aspect the ratio of the minor to the major RMS angle (1 and zeros when the moments
    vanish: a single texel's light is round)."""
    w = (excess @ LUMA) * om
    on = w > 0
    w, dirs = w[on], d[on]
    t1, t2 = tangent_frame(direction)
    p = np.stack([dirs @ t1, dirs @ t2], axis=-1)
    total = float(w.sum())
    if total <= 0:
        return np.zeros(3), 1.0
    c = np.einsum("n,ni,nj->ij", w, p, p) / total
    vals, vecs = np.linalg.eigh(c)  # ascending
    if not vals[1] > 0:
        return np.zeros(3), 1.0
    major = vecs[0, 1] * t1 + vecs[1, 1] * t2
    return major / np.linalg.norm(major), float(np.sqrt(max(vals[0], 0.0) / vals[1]))


def _grow(img, lum, mean, om, d, regions, spreads, grow_k, grow_spread):
    """Step 6 of the module docstring: per kept region (boolean masks ``regions``, power spreads
    ``spreads``) the grown mask and its excess over the lower floor (None: not grown)."""
    out = [None] * len(regions)
    for g in sorted(float(x) for x in grow_k):
        low, _ = label_regions(lum > g * mean)
        owner = [int(low[m].max()) for m in regions]  # a kept region lies in one low region
        for j in range(len(regions)):
            if out[j] is not None or owner.count(owner[j]) > 1:
                continue
            grown = low == owner[j]
            excess = _excess_over(img, lum, grown, g * mean)
            if _region_stats(excess, om, d)[2] <= grow_spread * max(spreads[j], 1e-12):
                out[j] = (grown, excess)
    return out


def _spherical_kmeans(dirs, w, m, iters=KMEANS_ITERS):
    """Labels (N,) of m power-weighted spherical k-means clusters of unit dirs (N, 3) with
    weights w (N,) > 0: deterministic seeds (the weighted mean direction, then each next seed
    the texel of largest w (1 - cos) to its nearest seed), then Lloyd steps on the weighted mean
    directions until the labels stop changing."""
    mean = w @ dirs
    seeds = [mean / max(np.linalg.norm(mean), 1e-300)]
    for _ in range(m - 1):
        far = np.min(1.0 - dirs @ np.array(seeds).T, axis=1)
        seeds.append(dirs[int(np.argmax(w * far))])
    centres = np.array(seeds)
    labels = np.argmax(dirs @ centres.T, axis=1)
    for _ in range(iters):
        sums = np.stack([np.bincount(labels, w * dirs[:, c], m) for c in range(3)], axis=1)
        norms = np.linalg.norm(sums, axis=1, keepdims=True)
        centres = np.where(norms > 0, sums / np.maximum(norms, 1e-300), centres)
        new = np.argmax(dirs @ centres.T, axis=1)
        if np.array_equal(new, labels):
            break
        labels = new
    return labels


def split_light(light, excess, om, d, m):
    """[(Light, excess (H, W, 3))] of m sub-lights of one light (step 7): its texels'
    power-weighted spherical k-means clusters, each with the power, direction, spread and shape
    of its texels' excess; the excesses sum to ``excess``. Fewer than m when the light has fewer
    texels or a cluster comes out empty; [(light, excess)] for m <= 1."""
    lum_all = excess @ LUMA
    w = lum_all * om
    on = np.flatnonzero(w.ravel() > 0)
    m = min(int(m), on.size)
    if m <= 1:
        return [(light, excess)]
    labels = _spherical_kmeans(d.reshape(-1, 3)[on], w.ravel()[on], m)
    floor = light.peak_luminance - float(lum_all.max())  # the luminance its excess is over
    out = []
    for c in range(m):
        mask = np.zeros(w.size, dtype=bool)
        mask[on[labels == c]] = True
        if not mask.any():
            continue
        out.append(part_light(excess, mask.reshape(w.shape), om, d, floor, light))
    return out


def part_light(excess, mask, om, d, floor, whole):
    """(Light, its excess) of the texels ``mask`` (H, W) of the light ``whole``'s excess image:
    the power, direction, spread and shape of those texels, its peak luminance their excess's
    peak + ``floor`` (the luminance the excess is over). Sub-lights (split_light) and the
    cores and halos of halos.py."""
    part = excess * mask[..., None]
    power, centroid, spread = _region_stats(part, om, d)
    direction = centroid / np.linalg.norm(centroid)
    axis, aspect = light_shape(part, om, d, direction)
    light = Light(
        direction=direction,
        solid_angle=float(om[mask].sum()),
        power=power,
        n_texels=int(mask.sum()),
        peak_luminance=float((part @ LUMA)[mask].max()) + floor,
        spread=spread,
        axis=axis,
        aspect=aspect,
        whole=whole,
    )
    return light, part


def split_counts(lights, split_deg, slots):
    """Sub-lights per light (step 7): ceil((area_spread / split_deg)^2), at least 1, the extra
    ``slots`` handed out in the lights' order (strongest first) until none is left."""
    counts = []
    left = int(slots)
    for light in lights:
        want = int(np.ceil((light.area_spread / split_deg) ** 2 - 1e-9)) if split_deg else 1
        extra = min(max(want - 1, 0), left)
        left -= extra
        counts.append(1 + extra)
    return counts


def extract_lights(
    image,
    k=DEFAULT_K,
    max_lights=DEFAULT_MAX_LIGHTS,
    clamp="kept",
    max_spread=None,
    grow_k=(),
    grow_spread=GROW_SPREAD,
    split_deg=0.0,
    split_slots=0,
):
    """Lights and residual of an equirect HDRI (H, W, 3), row 0 = top; see the module docstring.
    max_spread (radians): only regions whose power spread (Light.spread) is at most this can
    become lights; wider ones stay in the residual (with clamp="kept"). grow_k: the factors of
    step 6 (below k; empty: no growing), grow_spread its limit. split_deg (degrees; 0: off) and
    split_slots: step 7, after which there are up to max_lights + split_slots lights."""
    img, n_bad = _check(image)
    if not k > 0:
        raise ValueError(f"threshold factor k must be > 0, got {k}")
    grow_k = tuple(float(g) for g in grow_k)
    if any(not 0 < g < k for g in grow_k):
        raise ValueError(f"grow_k factors must lie in (0, k = {k}), got {grow_k}")
    if not split_deg >= 0 or int(split_slots) < 0:
        raise ValueError(
            f"split_deg must be >= 0 and split_slots >= 0, got {split_deg}, {split_slots}"
        )
    if clamp not in ("kept", "all"):
        raise ValueError(f"clamp must be 'kept' or 'all', got {clamp!r}")
    max_lights = int(max_lights)
    h, w = img.shape[:2]
    om = equirect.solid_angles(h, w)
    lum = img @ LUMA
    total = float(np.sum(om * lum))
    mean = total / (4.0 * np.pi)
    thr = k * mean
    mask = lum > thr if mean > 0 else np.zeros((h, w), dtype=bool)
    labels, n = label_regions(mask)
    excess = _excess_over(img, lum, mask, thr)
    lights = []
    keep = np.zeros(0, dtype=np.int64)
    if n:
        lab = labels[mask]
        ex_om = excess[mask] * om[mask][:, None]
        power = np.stack([np.bincount(lab, ex_om[:, c], n) for c in range(3)], axis=1)
        ylum = ex_om @ LUMA
        d = equirect.directions(h, w)[mask]
        centroid = np.stack([np.bincount(lab, ylum * d[:, c], n) for c in range(3)], axis=1)
        solid = np.bincount(lab, om[mask], n)
        count = np.bincount(lab, minlength=n)
        peak = np.zeros(n)
        np.maximum.at(peak, lab, lum[mask])
        weight = np.bincount(lab, ylum, n)
        norms = np.linalg.norm(centroid, axis=1)
        mean_cos = np.where(weight > 0, np.minimum(norms / np.where(weight > 0, weight, 1), 1), 1)
        spread = np.sqrt(2.0 * (1.0 - mean_cos))
        order = np.argsort(-(power @ LUMA), kind="stable")
        if max_spread is not None:
            order = order[spread[order] <= max_spread]  # wide regions stay in the residual
        keep = order[: max(max_lights, 0)]
        for r in keep:
            c = centroid[r]
            norm = norms[r]
            lights.append(
                Light(
                    direction=c / norm if norm > 0 else c,
                    solid_angle=float(solid[r]),
                    power=power[r].copy(),
                    n_texels=int(count[r]),
                    peak_luminance=float(peak[r]),
                    spread=float(spread[r]),
                )
            )
    regions = [labels == r for r in keep]
    per_light = [excess * m[..., None] for m in regions]
    dirs = equirect.directions(h, w) if lights else None
    spreads = [li.spread for li in lights]
    grown = _grow(img, lum, mean, om, dirs, regions, spreads, grow_k, grow_spread) if grow_k else []
    for j, got in enumerate(grown):
        if got is None:
            continue
        m, per_light[j] = got
        power, c, spread_j = _region_stats(per_light[j], om, dirs)
        lights[j] = Light(
            direction=c / np.linalg.norm(c),
            solid_angle=float(om[m].sum()),
            power=power,
            n_texels=int(m.sum()),
            peak_luminance=lights[j].peak_luminance,
            spread=spread_j,
        )
    for j, light in enumerate(lights):
        light.axis, light.aspect = light_shape(per_light[j], om, dirs, light.direction)
    if split_deg > 0 and split_slots > 0 and lights:
        counts = split_counts(lights, np.radians(split_deg), split_slots)
        pairs = [
            pair
            for light, ex, m in zip(lights, per_light, counts, strict=True)
            for pair in split_light(light, ex, om, dirs, m)
        ]
        lights = [p[0] for p in pairs]
        per_light = [p[1] for p in pairs]
    kept_mask = np.isin(labels, keep)
    residual = img - sum(per_light, np.zeros_like(img))
    if clamp == "all":  # the other regions' excess over T is dropped
        residual = residual - excess * (mask & ~kept_mask)[..., None]
    per_light = [e.astype(np.float32) for e in per_light]
    lights_energy = float(sum(light.luminance_power for light in lights))
    unextracted = float(np.sum(om * (excess @ LUMA) * (mask & ~kept_mask)))
    return LightExtraction(
        lights=lights,
        residual=residual.astype(np.float32),
        threshold=thr,
        mean_luminance=mean,
        k=float(k),
        total_energy=total,
        lights_energy=lights_energy,
        unextracted_energy=unextracted,
        n_regions=n,
        clamp=clamp,
        extra={"sanitised_components": n_bad},
        excess=per_light,
    )
