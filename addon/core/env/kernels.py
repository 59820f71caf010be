"""The zonal kernels of the environment bake, as functions of x = sin^2(theta / 2) = (1 - t) / 2.

t = n.w is the cosine between the output direction and the source direction. Every kernel
here returns non-negative float32 weights *up to a constant factor*: the bake normalises
each output texel by the sum of its weights (``convolve.zonal_convolve``), so constants such
as 1 / pi or 1 / (1 - E_avg) cancel and a constant environment is reproduced exactly.

    GGX prefilter (Karis 2013, n = v = R; THEORY 5.4):
        K = D(h) (n.l)+,  D = alpha^2 / (pi ((n.h)^2 (alpha^2 - 1) + 1)^2),  n.h^2 = (1 + t) / 2
        so the denominator is alpha^2 + (1 - alpha^2) x, and (n.l)+ = (1 - 2 x)+.
    Multiple scattering M (THEORY 5.6):  K = (1 - E(t; rough)) t+ / (pi (1 - E_avg(rough)))
    Diffuse Q (THEORY 5.6):              K = (1 - D0(t; rough, r)) t+ / (pi (1 - D0_avg))

E and D0 come from the shipped tables (``addon.core.luts``): bilinear in (rough, r) between
table nodes, linear along mu, exactly as a shader reading those tables would see them.
Where the table lobe vanishes (1 - E or 1 - D0 below VANISHING at every mu node > 0, e.g.
M at rough 0 or Q at r = 1; the shader's factor (1 - E(mu_o)) or (1 - D0(mu_o)) is then as
small), the kernel falls back to the clamped cosine t+ (documented fallback,
``Curve.fallback``, tested).
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from .. import luts

#: Largest 1 - E (or 1 - D0) below which a table lobe counts as vanished: the float32 tables
#: step by 6e-8 near 1, so such a lobe's shape is mostly rounding (>= 6e-4 relative). Measured:
#: r = 1 gives max(1 - D0) = 1e-6 .. 2e-5 (mu > 0); M at rough 1/8 has 9e-2, at 1/16 1e-2.
VANISHING = 1e-4


#: Kernel weight a sharp GGX prefilter level leaves out of its full-size texel sum
#: (ggx_support); prefilter._with_far_tails adds it back from a coarse grid (ggx_far). Dropped and
#: renormalised over the core, a level was off by up to this fraction of the contrast between
#: the cut tail and the core (bright texels are exact point lights, bright.py).
GGX_TAIL = 1e-3


def ggx_support(alpha, tail=GGX_TAIL):
    """x_max = sin^2(theta_max / 2) beyond which the GGX prefilter kernel carries at most
    `tail` of its weight (dOmega = 4 pi dx); 0.5 (the whole hemisphere) when no cut is that
    small. Closed form: with a = alpha^2, c = 1 - a, K(x) = (1 - 2x) / (c x + a)^2 and
    int K dx = -(1 / c) / (c x + a) - (2 / c^2) (ln(c x + a) + a / (c x + a))."""
    a = float(alpha) ** 2
    if a >= 1.0 or tail <= 0.0:
        return 0.5
    c = 1.0 - a

    def prim(x):
        u = c * x + a
        return -1.0 / (c * u) - 2.0 / c**2 * (np.log(u) + a / u)

    x = np.concatenate([np.geomspace(1e-9, 0.5, 4000), [0.5]])
    total = prim(0.5) - prim(0.0)
    frac_beyond = (prim(0.5) - prim(x)) / total
    ok = np.nonzero(frac_beyond <= tail)[0]
    return float(min(0.5, x[ok[0]])) if ok.size else 0.5


def ggx(alpha, x_max=0.5):
    """GGX prefilter kernel D(h) (n.l)+ up to the factor alpha^2 / pi; needs alpha > 0.
    x_max < 0.5 cuts the tail (the kernel is 0 beyond it; see ggx_support)."""
    a2 = np.float32(float(alpha) ** 2)
    if not a2 > 0.0:
        raise ValueError("the GGX prefilter kernel needs alpha > 0 (level 0 is the source)")
    one_minus = np.float32(1.0) - a2
    cut = np.float32(x_max)

    def kernel(x):
        d = x * one_minus
        d += a2
        d *= d
        t = x * np.float32(-2.0)
        t += np.float32(1.0)
        np.maximum(t, np.float32(0.0), out=t)
        t /= d
        if cut < 0.5:
            t[x > cut] = 0.0
        return t

    kernel.x_max = float(x_max)
    return kernel


def ggx_far(alpha, x_min):
    """The far tail of the GGX prefilter kernel that ggx(alpha, x_min) leaves out: ggx(alpha)
    for x > x_min, 0 up to it (prefilter.prefilter adds it from a coarse grid)."""
    full = ggx(alpha)
    cut = np.float32(x_min)

    def kernel(x):
        t = full(x)
        t[x <= cut] = 0.0
        return t

    kernel.x_max = 0.5
    return kernel


@dataclasses.dataclass(frozen=True)
class Curve:
    """A zonal kernel tabulated along mu: K(t) = lobe(t) t+ with lobe piecewise linear."""

    mu: np.ndarray  # (N,) nodes on [0, 1]
    lobe: np.ndarray  # (N,) 1 - E or 1 - D0, clamped >= 0
    fallback: bool  # True: the table lobe vanished, lobe is 1 (clamped cosine)

    def __call__(self, x):
        return self.apply(prepare_curves(x, self.lobe.size))

    def apply(self, prep):
        """Weights from prepare_curves(x, N) output (shared by curves with N nodes)."""
        t, i, f = prep
        if self.fallback:
            return t.copy()
        lo = self.lobe.astype(np.float32)
        slope = np.append(np.diff(lo), np.float32(0.0))
        out = np.take(slope, i)
        out *= f
        out += np.take(lo, i)
        out *= t
        return out

    def integral(self, n=4097):
        """2 pi int_0^1 lobe(t) t dt (trapezoid on a fine grid): the kernel's normaliser."""
        t = np.linspace(0.0, 1.0, n)
        f = (np.ones_like(t) if self.fallback else np.interp(t, self.mu, self.lobe)) * t
        return float(2.0 * np.pi * np.sum(0.5 * (f[1:] + f[:-1])) * (t[1] - t[0]))


def prepare_curves(x, n_nodes):
    """(t, i, f) for x: t = (1 - 2x)+, node index i = floor(t (N - 1)) <= N - 2 and fraction f,
    for linear interpolation on the uniform nodes i / (N - 1)."""
    t = np.float32(1.0) - np.float32(2.0) * x
    np.maximum(t, np.float32(0.0), out=t)
    pos = t * np.float32(n_nodes - 1)
    i = np.minimum(pos.astype(np.int32), n_nodes - 2)
    f = pos - i
    return t, i, f


def evaluate(kernel_list, x):
    """Each kernel's weights at x, in order (a generator); curves on the same nodes share the
    interpolation set-up (prepare_curves), other kernels are called directly."""
    preps = {}
    for k in kernel_list:
        if isinstance(k, Curve):
            n = k.lobe.size
            if n not in preps:
                preps[n] = prepare_curves(x, n)
            yield k.apply(preps[n])
        else:
            yield np.asarray(k(x), dtype=np.float32)


@functools.lru_cache(maxsize=4)
def _tables(lut_dir):
    arrays, _ = luts.load_luts(lut_dir)
    n_rough, n_mu = arrays["ggx_E"].shape[:2]
    one_minus_e = 1.0 - arrays["ggx_E"][..., 0].astype(np.float64)  # [rough, mu]
    d0 = arrays["D0"][..., 0].astype(np.float64)
    n_r = d0.shape[1] // n_mu
    one_minus_d0 = 1.0 - d0.reshape(n_rough, n_r, n_mu)  # [rough, r, mu]
    return one_minus_e, one_minus_d0


def _lerp_axis(table, value, axis):
    """Linear interpolation of a table along `axis` whose nodes are i / (N - 1)."""
    n = table.shape[axis]
    pos = np.clip(float(value), 0.0, 1.0) * (n - 1)
    i0 = min(int(np.floor(pos)), n - 2)
    f = pos - i0
    a = np.take(table, i0, axis=axis)
    b = np.take(table, i0 + 1, axis=axis)
    return a + (b - a) * f


def _curve(lobe):
    lobe = np.maximum(np.asarray(lobe, dtype=np.float64), 0.0)
    mu = np.linspace(0.0, 1.0, lobe.size)
    # Node 0 (mu clamped to 1e-6 in the tables) is left out: its kernel weight t is 0 anyway,
    # and at rough 0 it holds the grazing value of the mirror Fresnel (0.32 at r = 1).
    fallback = not float(lobe[1:].max()) > VANISHING
    return Curve(mu=mu, lobe=lobe, fallback=fallback)


def multiple(rough, lut_dir=None):
    """M kernel (1 - E(t; rough)) t+ from the shipped ggx_E table."""
    one_minus_e, _ = _tables(lut_dir or luts.default_lut_dir())
    return _curve(_lerp_axis(one_minus_e, rough, 0))


def diffuse(rough, r, lut_dir=None):
    """Q kernel (1 - D0(t; rough, r)) t+ from the shipped D0 table."""
    _, one_minus_d0 = _tables(lut_dir or luts.default_lut_dir())
    row = _lerp_axis(one_minus_d0, rough, 0)  # [r, mu]
    return _curve(_lerp_axis(row, r, 0))
