"""Environment-independent tables of the Imageworks model, baked deterministically.

Every table is a float32 array in *Blender orientation*: array row 0 is the BOTTOM image row
(Blender's Image.pixels order, v = 0), so array[y, x] is texel (x, y). EXR files store row 0 at
the top, so write_luts flips rows. Axis nodes sit on texel centres and include both ends:
    value_i = i / (N - 1),   i = 0 .. N - 1,
so a shader reads node i at texture coordinate (i + 0.5) / N, i.e. uv = x (N - 1) / N + 0.5 / N.

Tables (N_mu = N_rough = N_r = 32 by default; see LutConfig):
  ggx_E     (N_rough, N_mu, 3)   R: E(mu, rough) (the talk's D), G: int (1 - c)^5 dE,
                                 B: int c (1 - c)^6 dE   (c = o.h; Schlick/F82 split-sum basis,
                                 so E_F = F0 (E - G) + F90 G - b B for an F82-style Fresnel)
  ggx_E_avg (1, N_rough, 3)      E_avg(rough) = 2 int E mu dmu (the talk's D_avg), all channels
  F_avg     (N_g, N_r, 3)        F_avg(r, g) = 2 int F mu dmu, Gulbrandsen approximate Fresnel,
                                 rows at the edge-tint coordinate y = fresnel.tint_coordinate(r, g)
                                 (node y_j at g = fresnel.tint_from_coordinate(r_i, y_j))
  D0        (N_rough, N_r N_mu, 3)  D0(mu, rough, r) = D'(g = 0); texel x = k N_mu + i for r_k, mu_i
  D0_avg    (N_rough, N_r, 3)    2 int D0 mu dmu
  edgetint_factor (1, N_k, 3)    shipped diffuse factor k(g) = min(1 - g, f(g)), never above f
                                 under linear interpolation (energy.py); measured: = 1 - g

The 4D D'(mu, rough, r, g) is a report-only reference (bake_reference), not shipped.
"""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np

from . import albedo as alb
from . import energy
from . import kulla_conty as kc
from .exr import array_sha256, file_sha256, read_exr, write_exr
from .fresnel import fresnel_artistic, tint_from_coordinate

GENERATOR = "addon.core.luts"
GENERATOR_VERSION = 3  # 3: F_avg's rows at the edge-tint coordinate y, not g
MANIFEST = "manifest.json"


@dataclasses.dataclass(frozen=True)
class LutConfig:
    """Table sizes and quadrature (defaults are the shipped tables)."""

    n_mu: int = 32
    n_rough: int = 32
    n_r: int = 32
    n_g: int = 32
    n_factor: int = 65
    n_u1: int = alb.NODES_U1
    n_u2: int = alb.NODES_U2
    n_avg: int = 64


def axis(n):
    """Nodes i / (n - 1) of an axis on [0, 1]."""
    return np.linspace(0.0, 1.0, int(n))


def _axis_meta(name, n, note=""):
    meta = {
        "name": name,
        "count": int(n),
        "min": 0.0,
        "max": 1.0,
        "nodes": "value_i = i / (N - 1) at texel centre i (both ends included)",
        "uv": "u = value (N - 1) / N + 0.5 / N",
    }
    if note:
        meta["note"] = note
    return meta


def _rgb(a):
    a = np.asarray(a, dtype=np.float32)
    return np.repeat(a[..., None], 3, axis=-1) if a.ndim == 2 else a


class Baker:
    """Computes the tables; each method returns (array, metadata)."""

    def __init__(self, config=LutConfig(), progress=None):
        self.cfg = config
        self.progress = progress or (lambda msg: None)
        c = config
        self.mu, self.rough, self.r = axis(c.n_mu), axis(c.n_rough), axis(c.n_r)
        self.tint_y = axis(c.n_g)  # F_avg's rows: the edge-tint coordinate (fresnel.py)
        mu_g, rough_g = np.meshgrid(self.mu, self.rough, indexing="ij")
        self.progress("histogram of the table grid")
        rule = {"n_u1": c.n_u1, "n_u2": c.n_u2}
        hist, self.c_nodes = alb.cosine_histogram(mu_g.ravel(), rough_g.ravel(), **rule)
        n_c = self.c_nodes.size
        self.hist = hist.reshape(c.n_mu, c.n_rough, n_c)  # [mu, rough, c]
        self.E = self.hist.sum(-1)  # [mu, rough]
        # Gauss-Legendre nodes in mu for the cosine-weighted averages.
        self.progress("histogram of the averaging nodes")
        self.avg_mu, avg_w = alb.gauss_legendre(c.n_avg, 0.0, 1.0)
        self.avg_w = 2.0 * avg_w * self.avg_mu
        am, ar = np.meshgrid(self.avg_mu, self.rough, indexing="ij")
        ahist, _ = alb.cosine_histogram(am.ravel(), ar.ravel(), **rule)
        self.avg_hist = ahist.reshape(c.n_avg, c.n_rough, n_c)
        self.E_avg = np.tensordot(self.avg_w, self.avg_hist.sum(-1), axes=(0, 0))  # [rough]
        self.samples = {
            "rule": f"Gauss-Legendre {c.n_u1} x {c.n_u2} over VNDF (u1 graded, u2 half-range)",
            "per_cell": c.n_u1 * c.n_u2,
            "fresnel_cosine_nodes": int(n_c),
            "average_mu_nodes": c.n_avg,
        }

    def fresnel_nodes(self, r, g):
        """F(c_k; r, g) for all cosine nodes: shape (n_c,) + broadcast(r, g).shape."""
        r, g = np.broadcast_arrays(np.asarray(r, np.float64), np.asarray(g, np.float64))
        c = self.c_nodes.reshape((-1,) + (1,) * r.ndim)
        return fresnel_artistic(c, r, g)

    def ggx_e(self):
        c = self.c_nodes
        s5 = self.hist @ (1.0 - c) ** 5
        s6 = self.hist @ (c * (1.0 - c) ** 6)
        arr = np.stack([self.E, s5, s6], axis=-1).transpose(1, 0, 2)  # [rough, mu, ch]
        meta = {
            "what": "single-scatter directional albedo (F = 1) and its Schlick/F82 moments",
            "channels": ["E", "int (1 - c)^5 dE", "int c (1 - c)^6 dE"],
            "x": _axis_meta("mu_o", self.cfg.n_mu, "mu clamped to 1e-6 at node 0"),
            "y": _axis_meta("rough", self.cfg.n_rough, "alpha = rough^2"),
        }
        return arr, meta

    def ggx_e_avg(self):
        arr = _rgb(self.E_avg[None, :])
        meta = {
            "what": "E_avg(rough) = 2 int E(mu) mu dmu",
            "x": _axis_meta("rough", self.cfg.n_rough),
        }
        return arr, meta

    def f_avg_grid(self):
        """F_avg at the table's nodes (r_i, y_j): [r, y]."""
        return alb.f_avg(*self.f_avg_nodes(), n_mu=self.cfg.n_avg)

    def f_avg_nodes(self):
        """(r, g) at the nodes (r_i, y_j) of F_avg, each [r, y]."""
        rr, yy = np.meshgrid(self.r, self.tint_y, indexing="ij")
        return rr, tint_from_coordinate(rr, yy)

    def f_avg(self):
        arr = _rgb(self.f_avg_grid().T)  # [g, r]
        meta = {
            "what": "F_avg(r, g) = 2 int F(mu) mu dmu, Gulbrandsen approximate Fresnel",
            "x": _axis_meta("reflectivity", self.cfg.n_r, "r clamped to 1 - 1e-6"),
            "y": _axis_meta(
                "edgetint coordinate",
                self.cfg.n_g,
                "y = ln(n_max / n) / ln(n_max / n_min), n = Gulbrandsen's n(r, g) "
                "(addon.core.fresnel.tint_coordinate; y = g at r = 0)",
            ),
        }
        return arr, meta

    def specular_albedo(self, g):
        """D'(mu, rough, r; g) on the table grid for each edgetint in g: [mu, rough, r, len(g)]."""
        g = np.atleast_1d(np.asarray(g, np.float64))
        rg, gg = np.meshgrid(self.r, g, indexing="ij")
        f = self.fresnel_nodes(rg, gg)  # [c, r, g]
        e_f = np.tensordot(self.hist, f, axes=(2, 0))  # [mu, rough, r, g]
        f_avg = alb.f_avg(rg, gg, n_mu=self.cfg.n_avg)  # [r, g]
        f_ms = kc.fms_factor(f_avg[None, :, :], self.E_avg[:, None, None])  # [rough, r, g]
        return kc.specular_albedo(e_f, self.E[:, :, None, None], f_ms[None])

    def d0_grid(self):
        """D0 on the table grid [mu, rough, r] and its average over mu [rough, r]."""
        d0 = self.specular_albedo([0.0])[..., 0]
        f = self.fresnel_nodes(self.r, 0.0)  # [c, r]
        e_f = np.tensordot(self.avg_hist, f, axes=(2, 0))  # [avg_mu, rough, r]
        f_ms = kc.fms_factor(alb.f_avg(self.r, 0.0, n_mu=self.cfg.n_avg)[None], self.E_avg[:, None])
        e_avg_mu = self.avg_hist.sum(-1)  # [avg_mu, rough]
        d0_mu = kc.specular_albedo(e_f, e_avg_mu[:, :, None], f_ms[None])
        d0_avg = np.tensordot(self.avg_w, d0_mu, axes=(0, 0))  # [rough, r]
        return d0, d0_avg

    def d0(self):
        d0, d0_avg = self.d0_grid()
        c = self.cfg
        tiled = d0.transpose(1, 2, 0).reshape(c.n_rough, c.n_r * c.n_mu)  # x = k n_mu + i
        meta_d0 = {
            "what": "D0(mu, rough, r) = D'(g = 0): albedo of single + multiple scattering",
            "x": _axis_meta("r_slice * N_mu + mu", c.n_r * c.n_mu, "r_k slices of N_mu texels"),
            "slices": {"axis": _axis_meta("reflectivity", c.n_r), "width": c.n_mu},
            "slice_x": _axis_meta("mu_o", c.n_mu),
            "y": _axis_meta("rough", c.n_rough),
        }
        meta_avg = {
            "what": "D0_avg(rough, r) = 2 int D0(mu) mu dmu",
            "x": _axis_meta("reflectivity", c.n_r),
            "y": _axis_meta("rough", c.n_rough),
        }
        return (_rgb(tiled), meta_d0), (_rgb(d0_avg), meta_avg)

    def edgetint_factor(self):
        table = energy.shipped_factor_table(self, self.cfg.n_factor)
        meta = {
            "what": "diffuse edgetint factor k(g) = min(1 - g, f(g)); f = exact bound",
            "x": _axis_meta("edgetint", self.cfg.n_factor),
            "note": "node values are lowered wherever their linear interpolant would exceed f "
            "on a 4x finer g grid",
        }
        return _rgb(table[None, :]), meta

    def all_tables(self):
        self.progress("ggx_E")
        out = {"ggx_E": self.ggx_e(), "ggx_E_avg": self.ggx_e_avg()}
        self.progress("F_avg")
        out["F_avg"] = self.f_avg()
        self.progress("D0")
        out["D0"], out["D0_avg"] = self.d0()
        self.progress("edgetint_factor")
        out["edgetint_factor"] = self.edgetint_factor()
        return out


def write_luts(out_dir, tables, baker):
    """Write each table as <name>.exr plus manifest.json; returns the manifest dict."""
    os.makedirs(out_dir, exist_ok=True)
    entries = {}
    for name, (arr, meta) in tables.items():
        path = os.path.join(out_dir, f"{name}.exr")
        write_exr(path, arr[::-1])  # EXR row 0 is the top image row
        entries[name] = dict(
            meta,
            file=f"{name}.exr",
            shape=list(arr.shape),
            orientation="array row 0 = bottom image row (Blender pixels); EXR file flipped",
            sha256_data=array_sha256(arr),
            sha256_file=file_sha256(path),
        )
    manifest = {
        "generator": GENERATOR,
        "generator_version": GENERATOR_VERSION,
        "command": "python -m addon bake-luts",
        "config": dataclasses.asdict(baker.cfg),
        "samples": baker.samples,
        "fresnel": "Gulbrandsen 2014 approximate unpolarised conductor Fresnel",
        "tables": entries,
    }
    with open(os.path.join(out_dir, MANIFEST), "w") as f:
        json.dump(manifest, f, indent=2, sort_keys=True)
        f.write("\n")
    return manifest


def bake_luts(out_dir, config=LutConfig(), progress=None):
    """Bake every shipped table into out_dir; returns the manifest."""
    baker = Baker(config, progress)
    return write_luts(out_dir, baker.all_tables(), baker)


def load_luts(lut_dir):
    """Read the tables back: {name: array in Blender orientation}, plus the manifest."""
    with open(os.path.join(lut_dir, MANIFEST)) as f:
        manifest = json.load(f)
    arrays = {}
    for name, entry in manifest["tables"].items():
        arrays[name] = read_exr(os.path.join(lut_dir, entry["file"]))[::-1]
    return arrays, manifest


def default_lut_dir():
    """The shipped tables: <repository>/luts."""
    return os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(__file__))), "luts")
