"""A separable rank-4 basis of the Fresnel-weighted single-scatter albedo E_F (node-group table).

    E_F(mu, rough; r, g) = int f_ss F(o.h; r, g) mu_i dw_i  ~=  sum_k U_k(mu, rough) V_k(r, g)

The split-integral single-scatter term needs E_F for any (r, g) per colour channel. Shipping the
4D function is too big, and the F82-style reconstruction from the (E, S5, S6) moments of
luts/ggx_E (F ~ F0 (1 - (1-c)^5) + (1-c)^5 - b c (1-c)^6, F0 = F(1), b from F(1/7)) cannot follow
Gulbrandsen's Fresnel, whose p-polarised dip sits at c = 1/n (measured: mean relative error 6 %,
up to 7e-2 absolute; `python -m addon bench fresnel`). E_F is linear in F, so on a grid of cells
(mu_i, rough_j) and materials (r_a, g_b) it is a matrix whose singular values fall fast
(1, 0.157, 0.028, 0.010, 0.0044, ...). Its truncated SVD, weighted so that every material counts
by its own scale (column weights 1 / rms_cells E_F), is the best rank-K separable fit in that norm
(Eckart-Young). K = 4 fills one RGBA texel per table: 4 Closest taps for U at (mu, rough) shared by
the three colour channels, 4 taps for V at (r, g) per channel (the same addressing as F_avg).

Tables (float64 here, float32 in the files; Blender orientation: array row 0 = bottom):
  EF_basis (N_rough, N_mu, 4)  U_k(mu_i, rough_j) = left singular vector times singular value
  EF_coeff (N_g, N_r, 4)       V_k(r_a, y_b): relative-error least-squares coefficients on U
                               (64 x 128 nodes; project()); rows at the edge-tint coordinate
                               y = fresnel.tint_coordinate(r, g), as luts/F_avg
Axis nodes value_i = i / (N - 1) on texel centres, as every table in luts/ (see luts.py).
The Fresnel is the project default (Gulbrandsen approximate, fresnel.fresnel_artistic); cells use
albedo.cosine_histogram, so E_F on the grid is the same quadrature as luts/ggx_E and luts/D0.

Reference: Eckart & Young 1936 (best low-rank approximation); Karis 2013 (split integral).
"""

from __future__ import annotations

import json
import os

import numpy as np

from . import albedo as alb
from .exr import array_sha256, file_sha256, read_exr, write_exr
from .fresnel import fresnel_artistic, tint_coordinate, tint_from_coordinate

RANK = 4
N_NODES = 32
#: Nodes of the coefficient table V(r, g) (denser than the fit grid; see project()).
N_COEFF_R = 128
N_COEFF_G = 64
FILES = {"EF_basis": "EF_basis.exr", "EF_coeff": "EF_coeff.exr"}
MANIFEST = "ef_basis.json"


def grid_ef(n=N_NODES):
    """E_F on the node grid: (n_mu n_rough cells, n_r n_g materials), plus the axes.

    Cell index = i_mu * n + j_rough, material index = a_r * n + b_g.
    """
    ax = np.linspace(0.0, 1.0, n)
    mu, rough = np.meshgrid(ax, ax, indexing="ij")
    hist, c = alb.cosine_histogram(mu.ravel(), rough.ravel())
    r, g = np.meshgrid(ax, ax, indexing="ij")
    f = fresnel_artistic(c[:, None], r.ravel()[None, :], g.ravel()[None, :])
    return hist @ f, ax


def fit(ef, rank=RANK):
    """Column-weighted truncated SVD: (U (cells, rank), V (rank, materials), singular values)."""
    w = 1.0 / np.maximum(np.sqrt(np.mean(ef * ef, axis=0)), 1e-6)
    u, s, vt = np.linalg.svd(ef * w[None, :], full_matrices=False)
    sign = np.where(u[np.argmax(np.abs(u), axis=0), np.arange(u.shape[1])] < 0, -1.0, 1.0)
    u, vt = u * sign[None, :], vt * sign[:, None]
    return u[:, :rank] * s[:rank], vt[:rank] / w[None, :], s / s[0]


#: Cells at mu below this get 1 % weight in the coefficient fit (grazing, where E_F -> 0 and a
#: relative weight would dominate; the node group clamps mu_o >= 0 and such pixels are rims).
GRAZING_MU = 0.02


def project(u, n, n_r, n_g):
    """V on a finer (r, g) grid: per material, the coefficients on U that minimise the relative
    error of E_F over the (mu, rough) cells (weights 1 / max(E_F, 1e-3)^2).

    Against the plain least-squares projection (`python -m addon bench fresnel`, 2000 random
    points) this lowered the max relative error from 1.38 % to 0.82 % and the mean from 0.14 %
    to 0.056 %. V is only n_r x n_g RGBA texels, so it is tabulated densely.
    """
    ax = np.linspace(0.0, 1.0, n)
    mu, rough = np.meshgrid(ax, ax, indexing="ij")
    hist, c = alb.cosine_histogram(mu.ravel(), rough.ravel())
    r, y = np.meshgrid(np.linspace(0, 1, n_r), np.linspace(0, 1, n_g), indexing="ij")
    g = tint_from_coordinate(r, y)  # rows at the edge-tint coordinate (fresnel.py)
    f = fresnel_artistic(c[:, None], r.ravel()[None, :], g.ravel()[None, :])
    ef = hist @ f  # [cells, materials]
    w = 1.0 / np.maximum(ef, 1e-3) ** 2
    w[mu.ravel() < GRAZING_MU] *= 0.01
    normal = np.einsum("ck,cj,cl->jkl", u, w, u)
    rhs = np.einsum("ck,cj,cj->jk", u, w, ef)
    coeff = np.linalg.solve(normal, rhs[..., None])[..., 0]  # [materials, rank]
    return coeff.reshape(n_r, n_g, -1).transpose(1, 0, 2)  # [g, r, k]


def bake_tables(n=N_NODES, rank=RANK, n_r=N_COEFF_R, n_g=N_COEFF_G):
    """The two tables in Blender orientation: {"EF_basis": (n, n, rank), "EF_coeff": ...}."""
    ef, _ = grid_ef(n)
    u, _, sv = fit(ef, rank)
    basis = u.reshape(n, n, rank).transpose(1, 0, 2)  # [rough, mu, k]
    return {"EF_basis": basis, "EF_coeff": project(u, n, n_r, n_g)}, sv


def evaluate(tables, mu, rough, r, g):
    """sum_k U_k V_k with bilinear interpolation of both tables (numpy reference of the nodes);
    V is read at (r, tint_coordinate(r, g))."""
    u = bilinear_nodes(tables["EF_basis"], mu, rough)
    v = bilinear_nodes(tables["EF_coeff"], r, tint_coordinate(r, g))
    return np.sum(u * v, axis=-1)


def bilinear_nodes(table, x, y):
    """Bilinear lookup of a node table (H, W, C) (row = y, col = x, nodes i / (N - 1)), clamped."""
    table = np.asarray(table, np.float64)
    h, w = table.shape[:2]
    x, y = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
    tx = np.clip(x, 0.0, 1.0) * (w - 1)
    ty = np.clip(y, 0.0, 1.0) * (h - 1)
    i0 = np.clip(np.floor(tx), 0, max(w - 2, 0)).astype(np.int64)
    j0 = np.clip(np.floor(ty), 0, max(h - 2, 0)).astype(np.int64)
    i1, j1 = np.minimum(i0 + 1, w - 1), np.minimum(j0 + 1, h - 1)
    fx, fy = (tx - i0)[..., None], (ty - j0)[..., None]
    top = table[j0, i0] * (1 - fx) + table[j0, i1] * fx
    bot = table[j1, i0] * (1 - fx) + table[j1, i1] * fx
    return top * (1 - fy) + bot * fy


def write(out_dir, tables, singular_values):
    """Write EF_basis.exr, EF_coeff.exr (RGBA float32, EXR row 0 = top) and ef_basis.json."""
    os.makedirs(out_dir, exist_ok=True)
    entries = {}
    for name, arr in tables.items():
        path = os.path.join(out_dir, FILES[name])
        write_exr(path, arr[::-1].astype(np.float32))
        entries[name] = {
            "file": FILES[name],
            "shape": list(arr.shape),
            "sha256_data": array_sha256(arr),
            "sha256_file": file_sha256(path),
        }
    entries["EF_basis"]["axes"] = {"x": "mu_o", "y": "rough", "channels": "U_0..U_3"}
    entries["EF_coeff"]["axes"] = {
        "x": "reflectivity",
        "y": "edgetint coordinate y = ln(n_max / n) / ln(n_max / n_min) "
        "(addon.core.fresnel.tint_coordinate)",
        "channels": "V_0..V_3",
    }
    manifest = {
        "generator": "addon.core.ef_basis",
        "command": "python -m addon bake-ef-basis",
        "what": "E_F(mu, rough; r, g) ~= sum_k U_k(mu, rough) V_k(r, g), rank-4 weighted SVD",
        "nodes": "value_i = i / (N - 1) at texel centre i (both ends included)",
        "orientation": "array row 0 = bottom image row (Blender pixels); EXR file flipped",
        "fresnel": "Gulbrandsen 2014 approximate unpolarised conductor Fresnel",
        "singular_values_relative": [float(x) for x in singular_values[:8]],
        "tables": entries,
    }
    with open(os.path.join(out_dir, MANIFEST), "w") as f:
        json.dump(manifest, f, indent=2, sort_keys=True)
        f.write("\n")
    return manifest


def load(lut_dir):
    """Read the tables back in Blender orientation (float32 -> float64)."""
    with open(os.path.join(lut_dir, MANIFEST)) as f:
        manifest = json.load(f)
    out = {}
    for name, entry in manifest["tables"].items():
        out[name] = read_exr(os.path.join(lut_dir, entry["file"]))[::-1].astype(np.float64)
    return out
