"""Conductor Fresnel and Gulbrandsen's artist-friendly (reflectivity, edgetint) mapping.

    n_min(r) = (1 - r) / (1 + r),   n_max(r) = (1 + sqrt r) / (1 - sqrt r)
    n(r, g)  = g n_min + (1 - g) n_max
    k^2      = ((n + 1)^2 r - (n - 1)^2) / (1 - r)  =  (n_max - n) (n - 1 / n_max)   [derived]

The second form of k^2 is algebraically identical (factor the difference of squares) but has no
cancellation, so it stays exact as r -> 1 and is exactly 0 at g = 0.

Two Fresnel functions of c = cos(theta) against the microfacet normal:
  * fresnel_artistic: the approximate unpolarised conductor formula that Gulbrandsen's mapping is
    built on (the project's default, as in Imageworks' BSDL, MaterialX and Eevee).
  * fresnel_conductor_exact: the exact unpolarised complex-IOR Fresnel (Born & Wolf 14.4.1;
    pbrt-v4 FrComplex).

Every function broadcasts; RGB is simply a trailing axis of the inputs.

Clamps (each documented, each tested):
  * r in [0, R_MAX] with R_MAX = 1 - 1e-6: n_max = inf at r = 1. F(1) = r to 1e-6 there
    (every other implementation read clamps at r <= 0.99, which loses 1% at normal incidence).
  * g in [0, 1].
  * k^2 >= 0 (it is >= 0 analytically; the clamp removes rounding only).
  * c in [0, 1].
  * exact form at c = 0 with n + ik = 1 (0/0): F = 1, the grazing limit of every other IOR.

References:
    Gulbrandsen 2014, "Artist Friendly Metallic Fresnel", JCGT 3(4) (code as in alShaders2, BSDL).
    Born & Wolf, Principles of Optics, section 14.4.1; Pharr, Jakob, Humphreys, pbrt-v4, FrComplex.
"""

from __future__ import annotations

import numpy as np

R_MAX = 1.0 - 1e-6


def _rg(r, g):
    r = np.clip(np.asarray(r, dtype=np.float64), 0.0, R_MAX)
    g = np.clip(np.asarray(g, dtype=np.float64), 0.0, 1.0)
    return r, g


def n_min(r):
    """Smallest IOR of Gulbrandsen's range (edgetint 1): (1 - r) / (1 + r)."""
    r = np.clip(np.asarray(r, dtype=np.float64), 0.0, R_MAX)
    return (1.0 - r) / (1.0 + r)


def n_max(r):
    """Largest IOR of the range (edgetint 0, a dielectric): (1 + sqrt r) / (1 - sqrt r)."""
    s = np.sqrt(np.clip(np.asarray(r, dtype=np.float64), 0.0, R_MAX))
    return (1.0 + s) / (1.0 - s)


def rg_to_nk(r, g):
    """Gulbrandsen 2014 forward map: (reflectivity, edgetint) -> (n, k)."""
    r, g = _rg(r, g)
    lo, hi = n_min(r), n_max(r)
    n = g * lo + (1.0 - g) * hi
    k2 = (hi - n) * (n - 1.0 / hi)
    return n, np.sqrt(np.maximum(k2, 0.0))


def nk_to_rg(n, k):
    """Inverse map: (n, k) -> (r, g), g clamped to [0, 1]; g = 0 where r = 0 (0/0 there)."""
    n = np.asarray(n, dtype=np.float64)
    k = np.asarray(k, dtype=np.float64)
    r = ((n - 1.0) ** 2 + k * k) / ((n + 1.0) ** 2 + k * k)
    lo, hi = n_min(r), n_max(r)
    span = hi - lo
    safe = span > 1e-12
    g = np.where(safe, (hi - n) / np.where(safe, span, 1.0), 0.0)
    return r, np.clip(g, 0.0, 1.0)


def tint_coordinate(r, g):
    """Table coordinate y in [0, 1] of the edge tint at reflectivity r: the IOR's place on a log
    scale between the range's ends,

        y = ln(n_max / n) / ln(n_max / n_min),   n = n(r, g)   (y = 0 at g = 0, 1 at g = 1);

    y = g where the range is empty (r = 0: n_min = n_max = 1, and nothing depends on g).

    Why: n is linear in g, but n_max -> inf as r -> 1 while everything the Fresnel does happens
    at n of order n_min..1, so along g the tables over (r, g) (F_avg, the E_F coefficients) jump
    within 1 - g ~ (1 - r)^2 of g = 1, where measured metals' red channels sit (gold's preset
    r 0.967, g 0.9992; copper's 0.935, 0.9966). A 32 x 32 bilinear F_avg over (r, g) errs by
    up to 1.0e-2 there, over (r, y) by 6.4e-4 (tests/test_tables.py); the rank-4 E_F's largest
    relative error at metal-like points falls from 1.9 % to 0.8 % (`python -m addon bench
    fresnel`, its second table). The node group computes the same expression
    (node_groups/channel.py).
    """
    r, g = _rg(r, g)
    lo, hi = n_min(r), n_max(r)
    n = lo + (1.0 - g) * (hi - lo)
    span = np.log(hi / lo)
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.log(hi / n) / span
    return np.where(span > 0.0, np.clip(y, 0.0, 1.0), g)


def tint_from_coordinate(r, y):
    """Inverse of tint_coordinate: the edge tint g at table coordinate y (y where r = 0)."""
    r = np.clip(np.asarray(r, dtype=np.float64), 0.0, R_MAX)
    y = np.clip(np.asarray(y, dtype=np.float64), 0.0, 1.0)
    lo, hi = n_min(r), n_max(r)
    n = hi * (lo / hi) ** y
    span = hi - lo
    safe = span > 0.0
    g = np.where(safe, (hi - n) / np.where(safe, span, 1.0), y)
    return np.clip(g, 0.0, 1.0)


def fresnel_conductor_approx(c, n, k):
    """Approximate unpolarised conductor Fresnel ("olefresnel"; THEORY.md 3.3)."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    nk2 = n * n + k * k
    c2 = c * c
    rs = (nk2 - 2.0 * n * c + c2) / (nk2 + 2.0 * n * c + c2)
    rp = (nk2 * c2 - 2.0 * n * c + 1.0) / (nk2 * c2 + 2.0 * n * c + 1.0)
    return 0.5 * (rs + rp)


def fresnel_conductor_exact(c, n, k):
    """Exact unpolarised Fresnel for a complex IOR n + ik against vacuum (THEORY.md 3.4)."""
    c = np.clip(np.asarray(c, dtype=np.float64), 0.0, 1.0)
    eta = np.asarray(n, dtype=np.complex128) + 1j * np.asarray(k, dtype=np.float64)
    sin2 = 1.0 - c * c
    cos_t = np.sqrt(1.0 - sin2 / (eta * eta))
    # At grazing incidence with eta = 1 exactly (r = 0) both quotients are 0/0; the limit of
    # every other eta there is F = 1, which is also what the approximate form gives: use it.
    d_par = eta * c + cos_t
    d_perp = c + eta * cos_t
    bad = (np.abs(d_par) == 0.0) | (np.abs(d_perp) == 0.0)
    d_par = np.where(bad, 1.0, d_par)
    d_perp = np.where(bad, 1.0, d_perp)
    r_par = (eta * c - cos_t) / d_par
    r_perp = (c - eta * cos_t) / d_perp
    return np.where(bad, 1.0, 0.5 * (np.abs(r_par) ** 2 + np.abs(r_perp) ** 2))


def fresnel_artistic(c, r, g):
    """Gulbrandsen Fresnel F(c; r, g) through the approximate formula: the project's default."""
    n, k = rg_to_nk(r, g)
    return fresnel_conductor_approx(c, n, k)


def fresnel_artistic_exact(c, r, g):
    """Gulbrandsen (r, g) -> (n, k), then the exact complex-IOR Fresnel: for comparison."""
    n, k = rg_to_nk(r, g)
    return fresnel_conductor_exact(c, n, k)


#: Registry of Fresnel models over (c, r, g); "artistic" is the default everywhere.
FRESNEL_MODELS = {"artistic": fresnel_artistic, "exact": fresnel_artistic_exact}
