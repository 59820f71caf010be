"""Beyond the split sum: mixtures of prefiltered lookups fitted offline against the exact lobe.

The split sum approximates the single-scatter integral by one prefiltered lookup along the
mirror direction R (Karis 2013, n = v = R). The exact lobe is not that: it leans towards the
normal and stretches at grazing angles. Here the lookup is replaced by a small mixture

    L_ss(px) ~= E_F(mu_o) sum_k w_k(mu_o) P(d_k; rough s_k),   d_k = normalize(lerp(n, R, t_k)),

whose candidates (t_k, s_k) sit on the n..R arc (t = 0 is n, t = 1 is R, t > 1 past R) with
widths s_k x rough, and whose non-negative weights w_k are fitted per mu_o bin by least squares
on the probe under a set of HDRIs (each HDRI's pixels scaled by 1 / ||reference||, so every
environment counts the same). P is the exact prefiltered radiance (probe_reference.prefiltered_at),
so every figure is the floor of the scheme before any texture-sampling error, as in
../shared/docs/BEYOND_SPLIT_SUM.md. Tested on HDRIs left out of the fit.

Rungs (issue 4): (1) plain lookup along R; (2) the dominant direction of Frostbite / Filament,
R' = normalize(lerp(n, R, s (sqrt s + alpha))), s = 1 - alpha; (3) one fitted lookup; (4) two
or three fitted lookups (greedy forward selection over the candidates), all free per mu_o bin.
"""

from __future__ import annotations

import numpy as np

from . import probe_reference as pr
from .albedo import albedo_ss
from .bases.lsq import nnls_gram
from .lookup_mix import lerp_dirs

CANDIDATE_T = (-0.25, 0.0, 0.25, 0.5, 0.75, 1.0, 1.25)
CANDIDATE_S = (0.5, 1.0, 2.0)
MU_EDGES = np.array([0.0, 0.2, 0.35, 0.5, 0.65, 0.8, 1.0 + 1e-9])


def reflection(normals, mu_o):
    return 2.0 * mu_o[:, None] * normals - pr.VIEW[None, :]


def dominant_direction(normals, refl, rough):
    """Frostbite listing 22 (Eevee bxdf_ggx_dominant_direction_reflection): alpha = rough^2."""
    a = rough * rough
    s = 1.0 - a
    return lerp_dirs(normals, refl, s * (np.sqrt(s) + a))


class ProbeCase:
    """One probe (size px) under one environment: exact single scatter and candidate lookups."""

    def __init__(self, env, size, rough, r, g, k=24):
        self.normals, self.rows, self.cols, self.interior = pr.probe_pixels(size)
        _, _, self.mu_o = pr.local_frames(self.normals)
        self.refl = reflection(self.normals, self.mu_o)
        self.rough = float(rough)
        p = self.mu_o.size
        rr, gg = (
            np.broadcast_to(np.asarray(r, float), (p, 3)),
            np.broadcast_to(np.asarray(g, float), (p, 3)),
        )
        self.e_f = albedo_ss(self.mu_o, rough, rr, gg)
        self.ref = pr.single_scatter(env, self.normals, rough, r, g)
        self.env = env
        self.k = k
        self.cand = {}
        for t in CANDIDATE_T:
            d = lerp_dirs(self.normals, self.refl, t)
            for s in CANDIDATE_S:
                self.cand[(t, s)] = pr.prefiltered_at(env, d, min(1.0, rough * s), k=k)
        self.plain = self.cand[(1.0, 1.0)]
        self.dominant = pr.prefiltered_at(
            env, dominant_direction(self.normals, self.refl, rough), rough, k=k
        )

    def metrics(self, approx_ss):
        a, b = approx_ss[self.interior], self.ref[self.interior]
        rel = np.linalg.norm(a - b) / np.linalg.norm(b)
        mre = np.mean(np.abs(a - b) / (np.abs(b) + 1e-3 * np.mean(b)))
        return float(rel), float(mre)


def _bins(mu):
    return np.clip(np.searchsorted(MU_EDGES, mu, side="right") - 1, 0, MU_EDGES.size - 2)


def _bin_system(cases, keys, b):
    """Normal equations of bin b for candidate keys (each HDRI scaled by 1 / ||reference||)."""
    g = np.zeros((len(keys), len(keys)))
    rhs = np.zeros(len(keys))
    yy = 0.0
    for case in cases:
        sel = (_bins(case.mu_o) == b) & case.interior
        if not sel.any():
            continue
        scale = 1.0 / max(np.linalg.norm(case.ref[case.interior]), 1e-300)
        cols = np.stack([(case.e_f * case.cand[k])[sel].ravel() for k in keys], 1) * scale
        y = case.ref[sel].ravel() * scale
        g += cols.T @ cols
        rhs += cols.T @ y
        yy += y @ y
    return g, rhs, yy


def fit_bin(cases, keys, b):
    """Non-negative weights of keys in bin b and the bin's residual sum of squares."""
    g, rhs, yy = _bin_system(cases, keys, b)
    w = nnls_gram(g + 1e-12 * np.eye(len(keys)), rhs)
    return w, yy - 2 * w @ rhs + w @ g @ w


def fit(cases, k_max):
    """Per mu_o bin: up to k_max lookups chosen by greedy forward selection, and their weights.

    Returns a list over bins of (keys, weights): the direction (t) and width (s) of each lookup
    and its weight are free per bin, i.e. per (mu_o, rough) as issue 4's rungs 3 and 4 ask.
    """
    out = []
    for b in range(MU_EDGES.size - 1):
        chosen = []
        for _ in range(k_max):
            best = None
            for key in candidate_keys():
                if key in chosen:
                    continue
                w, rss = fit_bin(cases, chosen + [key], b)
                if best is None or rss < best[0]:
                    best = (rss, key)
            chosen.append(best[1])
        out.append((chosen, fit_bin(cases, chosen, b)[0]))
    return out


def predict(case, model):
    """E_F x sum_k w_k P_k with the bin's own lookups (model from fit)."""
    bins = _bins(case.mu_o)
    out = np.zeros_like(case.ref)
    for b, (keys, w) in enumerate(model):
        sel = bins == b
        for key, wk in zip(keys, w, strict=True):
            out[sel] += wk * case.cand[key][sel]
    return case.e_f * out


def candidate_keys():
    return [(t, s) for t in CANDIDATE_T for s in CANDIDATE_S]


def leave_one_out(cases, names, k_values=(1, 2, 3)):
    """Per held-out HDRI: metrics of plain, dominant and fitted K-lookup mixtures."""
    rows = []
    for i, held in enumerate(cases):
        train = [c for j, c in enumerate(cases) if j != i]
        row = {
            "hdri": names[i],
            "plain": held.metrics(held.e_f * held.plain),
            "dominant": held.metrics(held.e_f * held.dominant),
        }
        for k in k_values:
            model = fit(train, k)
            row[f"fit{k}"] = held.metrics(predict(held, model))
            row[f"keys{k}"] = [keys for keys, _ in model]
        rows.append(row)
    return rows
