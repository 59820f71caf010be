"""Fit the lookup-mixture tables of issue 4's rungs 4 and 5 and measure them on held-out HDRIs.

    nice .venv/bin/python tools/fit_lookup_mix.py            # writes luts/lookup_mix.json

Training: the probe (SIZE px) under TRAIN (5 of Blender's 8 bundled HDRIs); test: TEST (the
three of docs/accuracy.md), never seen by the fit. Per roughness row (lookup_mix.ROUGH_NODES)
the exact single scatter with F = 1 (probe_reference.single_scatter) of the whole environment
is fitted by lookup_mix.K lookups (lookup_mix.fit_row): into the default bake's levels
("full", rung 4) and into the levels of the rung-5 bake, whose lights (scheduled by roughness,
env/bake.light_from_levels) each lookup's column carries with its gate ("residual", rung 5).
Then prints, per test HDRI and roughness (rows and points between rows), single-scatter relL2
/ MRE of: the plain lookup along R, the fitted mixture, lights + plain lookup, lights + fitted
mixture (all with the baked levels, so the bake's own error is included). About 10-15 min on
the 2-core machine; --eval-only about 2 min. The options --k, --lights, --wide-deg,
--wide-ratio, --compact-ratio, --rows, --beam and --exact-lights are for the experiments of
docs/beyond_split_sum.md; which compact regions are lights at every roughness and how they are
widened is measured by tools/light_sweep.py.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings
from types import SimpleNamespace

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

from addon.core import light_shading, lookup_mix, split_model  # noqa: E402
from addon.core import probe_reference as pr  # noqa: E402
from addon.core.albedo import albedo_ss  # noqa: E402
from addon.core.albedo import cosine_histogram as albedo_histogram  # noqa: E402
from addon.core.env import bake as env_bake  # noqa: E402
from tools.beyond_split_sum import prepared_hdri  # noqa: E402

TRAIN = ("courtyard", "interior", "night", "studio", "sunrise")
TEST = ("forest", "city", "sunset")
SIZE = 24
LIGHTS_MAX = env_bake.DEFAULT_LIGHTS
LIGHTS_K = 10.0
F1 = (1.0, 1.0, 1.0)  # r = g = 1: F = 1, a Fresnel-neutral fit
SHIPPED = os.path.join(ROOT, "luts", lookup_mix.FILE)
EVAL_ROUGH = (0.2, 0.25, 0.3, 0.45, 0.5, 0.7, 0.75, 1.0)


#: Training pixels below the probe's reach (rim_pixels): the sphere's pixels of mu_o in
#: [RIM_MU_MIN, RIM_MU) on a RIM_SIZE px probe, every RIM_STEP-th, added to each training scene.
RIM_SIZE = 96
RIM_MU = 0.5
RIM_MU_MIN = 0.15
RIM_STEP = 14


def rim_pixels():
    """Normals (P, 3) of grazing sphere pixels, which the 24 px probe never reaches (its
    outer ring left out, it sees mu_o >= 0.5) and a render of a few hundred pixels does: a
    quarter of a sphere's screen area has mu_o < 0.5. Every RIM_STEP-th pixel of mu_o in
    [RIM_MU_MIN, RIM_MU) of the RIM_SIZE px probe, about as many per unit of screen area as
    the 24 px probe has (so the figures of the fit weigh the rim as a render does)."""
    normals, _, _, interior = pr.probe_pixels(RIM_SIZE)
    _, _, mu = pr.local_frames(normals)
    keep = interior & (mu < RIM_MU) & (mu >= RIM_MU_MIN)
    return normals[keep][::RIM_STEP]


class Scene:
    """One HDRI: the working image, both bakes (whole / lights taken out) and the probe (with
    rim: and rim_pixels(), training only)."""

    def __init__(self, name, size=SIZE, config=None, rim=False, turn_deg=0.0):
        self.env = prepared_hdri(name, turn_deg)  # a path too: --eval-hdris build/sun_case.exr
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            self.full = env_bake.bake_environment(self.env)
            self.lit = env_bake.bake_environment(self.env, config or lights_config())
        self.lights = light_shading.as_array(self.lit.lights)
        self.name = name
        self.normals, _, _, self.interior = pr.probe_pixels(size)
        if rim:
            extra = rim_pixels()
            self.normals = np.vstack([self.normals, extra])
            self.interior = np.concatenate([self.interior, np.ones(len(extra), bool)])
        _, _, self.mu = pr.local_frames(self.normals)
        self.refl = 2.0 * self.mu[:, None] * self.normals - pr.VIEW[None, :]
        self.view = np.broadcast_to(pr.VIEW, self.normals.shape)
        self._ref = {}
        self._each = {}

    def each_light(self, rough):
        """(L, P, 3) every light's single scatter (F = 1) at the pixels' roughness, as shaded
        (light_shading.shade); with EXACT_LIGHTS the exact single scatter of each light's
        excess radiance (probe_reference.single_scatter), which no light model reaches."""
        if rough not in self._each:
            if EXACT_LIGHTS:
                self._each[rough] = self._exact_lights(rough)
            else:
                self._each[rough] = light_shading.shade(
                    self.lights, self.normals, self.view, rough, F1, F1, each=True
                )
        return self._each[rough]

    def _exact_lights(self, rough):
        ext = env_bake.extract_lights(self.env, lights_config())
        got = np.array([li.direction for li in ext.lights]).reshape(-1, 3)
        if not np.allclose(got, self.lights[: len(ext.lights), :3]):
            raise RuntimeError("the extraction's lights are not the bake's")
        out = np.zeros((self.lights.shape[0],) + self.normals.shape)
        for j, excess in enumerate(ext.excess):
            out[j] = pr.single_scatter(excess, self.normals, rough, F1, F1)
        return out

    def mix(self, which, rough=None):
        """level_mix(x, d) of the whole bake; for "residual" the lit bake's levels plus, over
        E, the lights those levels leave out (light_shading's gate per lookup), so a lookup
        column of the fit carries its own share of the lights."""
        if which == "full":
            full = self.full
            return lambda x, d: split_model.level_mix(full.specular, full.specular_rough, x, d)
        # A fit case is one table row: a row >= lights_free_rough reads the light-free levels.
        free = bool(lookup_mix.is_free(rough, split_model.free_rough_of(self.lit)))
        return residual_mix(self.lit, self.each(rough), free=free)

    def each(self, rough):
        return self.each_light(rough) / self.e(rough)[None, :, None]

    def ref(self, rough):
        if rough not in self._ref:
            self._ref[rough] = pr.single_scatter(self.env, self.normals, rough, *([F1] * 2))
        return self._ref[rough]

    def e(self, rough):
        p = self.mu.size
        return albedo_ss(self.mu, rough, np.ones((p, 3)), np.ones((p, 3)))[:, 0]

    def e_grazing(self, rough):
        """(P,) the grazing lobe's albedo int f_ss phi_G mu_i dw (lookup_mix.grazing_excess)."""
        hist, c = albedo_histogram(self.mu, rough)
        return hist @ lookup_mix.grazing_excess(c)

    def grazing_case(self, which, rough, table):
        """The fit case of the grazing lobe's weights of `table`'s row `rough` (its lookups and
        F = 1 weights as fitted): the target is the exact single scatter with F = phi_G, less
        (rung 5) the lights as the node group shades them (gated by the F = 1 weights, every
        gate open on the light-free rows); the columns read the levels alone."""
        key = ("grazing", rough)
        if key not in self._ref:
            self._ref[key] = pr.single_scatter(
                self.env, self.normals, rough, F1, F1, fresnel=lookup_mix.grazing_excess
            )
        y_all = self._ref[key]
        y, bake = y_all, self.full
        levels = self.full.specular
        if which == "residual":
            bake = self.lit
            free_rough = split_model.free_rough_of(bake)
            from_level = self.lights[:, light_shading.FROM_LEVEL]
            gates = lookup_mix.light_gates(
                table, self.mu, rough, bake.specular_rough, from_level, free_rough
            )
            y = y_all - light_shading.shade(
                self.lights,
                self.normals,
                self.view,
                rough,
                F1,
                F1,
                gates=gates,
                fresnel=lookup_mix.grazing_excess,
            )
            free = bool(lookup_mix.is_free(rough, free_rough))
            levels = split_model.free_levels(bake) if free else bake.specular
        nodes = bake.specular_rough
        return self._fit_case(
            self.e_grazing(rough),
            y,
            lambda x, d: split_model.level_mix(levels, nodes, x, d),
            weigh_by=y_all,
        )

    def case(self, which, rough, grazing=None):
        """The fit case of table `which`'s row `rough`; grazing: that table (fitted), for the
        case of its grazing lobe's weights (grazing_case)."""
        if grazing is not None:
            return self.grazing_case(which, rough, grazing)
        return self._fit_case(self.e(rough), self.ref(rough), self.mix(which, rough))

    def _fit_case(self, e, y, level_mix, weigh_by=None):
        """A case of lookup_mix's fits: the probe's pixels, the lobe's albedo e (P,), the
        target y (P, 3) over the interior pixels, weighted (fit_weights) by weigh_by (default
        y), and the levels' level_mix."""
        y = y[self.interior].ravel()
        weigh_by = y if weigh_by is None else weigh_by[self.interior].ravel()
        return SimpleNamespace(
            normals=self.normals,
            refl=self.refl,
            mu=self.mu,
            e=e,
            interior=self.interior,
            y=y,
            weigh_by=weigh_by,
            scale=lookup_mix.fit_weights(weigh_by),
            level_mix=level_mix,
        )

    def metrics(self, approx, rough):
        return figures(approx, self.ref(rough), self.interior)

    def rungs(self, tables, rough):
        e = self.e(rough)[:, None]
        rough_p = np.full(self.mu.shape, rough)
        plain = e * self.mix("full")(rough_p, self.refl)
        fit = e * lookup_mix.predict(
            self.mix("full"), self.normals, self.refl, self.mu, rough, tables["full"]
        )
        res_plain = e * residual_mix(self.lit, self.each(rough))(rough_p, self.refl)
        res_fit = e * residual_predict(
            self.lit, self.each(rough), self.normals, self.refl, self.mu, rough, tables["residual"]
        )
        return {
            "plain": self.metrics(plain, rough),
            "fit2": self.metrics(fit, rough),
            "lights+plain": self.metrics(res_plain, rough),
            "lights+fit2": self.metrics(res_fit, rough),
            **self.dielectric(tables["residual"], rough),
        }

    def dielectric(self, table, rough, r=lookup_mix.GRAZING_R):
        """Rung 5's single scatter of a dielectric (reflectivity r, edge tint 0) as the node group
        computes it, E_F M_1 (F = 1 weights alone) and r E M_1 + (E_F - r E) M_G (the grazing
        lobe), plus the lights with the exact Fresnel: {name: (relL2, MRE)} against the exact
        single scatter of that Fresnel."""
        p = self.mu.size
        rr, gg = np.full((p, 3), r), np.zeros((p, 3))
        ref = pr.single_scatter(self.env, self.normals, rough, rr[0], gg[0])
        e, e_f = self.e(rough)[:, None], albedo_ss(self.mu, rough, rr, gg)
        bake = self.lit
        free_rough = split_model.free_rough_of(bake)
        m1, m_g = split_model.fitted_mixtures(
            bake, self.normals, self.refl, self.mu, rough, table, free_rough
        )
        gates = lookup_mix.light_gates(
            table,
            self.mu,
            rough,
            bake.specular_rough,
            self.lights[:, light_shading.FROM_LEVEL],
            free_rough,
        )
        lit = light_shading.shade(self.lights, self.normals, self.view, rough, rr, gg, gates=gates)
        return {
            "dielectric, F=1 weights": self.figures_of(e_f * m1 + lit, ref),
            "dielectric, grazing lobe": self.figures_of(
                split_model.fresnel_split(m1, m_g, rr, e, e_f) + lit, ref
            ),
        }

    def figures_of(self, approx, ref):
        return figures(approx, ref, self.interior)


class TurnedScenes:
    """One training HDRI under several turns about +Z (Scene's turn_deg) as one fit case: the
    lamps land on other pixels of the probe, so a lookup that shows a lamp where the exact lobe
    does not (a ghost between the probe's pixels) is seen by the fit. One case, so the
    leave-one-HDRI-out score holds out every turn of an HDRI together. turn0_weight: the
    squared-residual weight of the first turn (the HDRI as Blender maps it by default) against
    all the other turns together (None: every turn weighs the same), so that the orientation a
    user sees first is not traded for the turned ones."""

    def __init__(self, name, size=SIZE, turns=(0.0,), rim=False, turn0_weight=None):
        self.scenes = [Scene(name, size, rim=rim, turn_deg=t) for t in turns]
        self.name = name
        self.turn0_weight = turn0_weight

    def case(self, which, rough, grazing=None):
        extra = {} if grazing is None else {"grazing": grazing}
        parts = [s.case(which, rough, **extra) for s in self.scenes]
        if len(parts) == 1:
            return parts[0]
        cut = np.cumsum([len(p.mu) for p in parts])[:-1]

        def level_mix(x, d):
            pieces = zip(np.split(x, cut), np.split(d, cut), parts, strict=True)
            return np.vstack([p.level_mix(xi, di) for xi, di, p in pieces])

        y = np.concatenate([p.y for p in parts])
        # the parts' own weigh_by (a grazing case of rung 5 weighs by its target with the lights in)
        weigh_by = np.concatenate([p.weigh_by for p in parts])
        scale = lookup_mix.fit_weights(weigh_by)
        if self.turn0_weight is not None:
            first = len(parts[0].y)
            scale[:first] *= np.sqrt(self.turn0_weight * (len(parts) - 1))
        cat = {
            k: np.concatenate([getattr(p, k) for p in parts])
            for k in ("normals", "refl", "mu", "e", "interior")
        }
        return SimpleNamespace(**cat, y=y, weigh_by=weigh_by, scale=scale, level_mix=level_mix)


def residual_mix(bake, each, free=False):
    """level_mix(x, d) of a bake with lights plus, per lookup, the lights its levels leave out:
    each (L, P, 3) is every light's exact single scatter over E, weighted by the lookup's share
    of levels without it (lookup_mix.level_share), so a lookup column carries its own share.
    free: the light-free levels with every light out (split_model.free_levels), what the table
    rows of roughness >= the bake's lights_free_rough read, as in the node group."""
    from_level = light_shading.as_array(bake.lights)[:, light_shading.FROM_LEVEL]
    levels_read = bake.specular
    if free:
        levels_read, from_level = split_model.free_levels(bake), np.zeros_like(from_level)

    def mixed(x, d):
        share = lookup_mix.level_share(x, bake.specular_rough, from_level)  # (P, L)
        levels = split_model.level_mix(levels_read, bake.specular_rough, x, d)
        return levels + np.einsum("pl,lpc->pc", share, each)

    return mixed


def residual_predict(bake, each, normals, refl, mu, rough, table):
    """lookup_mix.predict of rung 5's residual mixture: the rows of roughness >= the bake's
    lights_free_rough read the light-free levels (residual_mix free=True)."""
    free_rough = split_model.free_rough_of(bake)
    free = residual_mix(bake, each, free=True) if free_rough is not None else None
    mixed = residual_mix(bake, each)
    return lookup_mix.predict(mixed, normals, refl, mu, rough, table, free, free_rough)


def figures(a, b, interior):
    """(relL2, MRE) in percent of (P, 3) radiance a against b over the pixels `interior`."""
    a, b = a[interior], b[interior]
    rel = np.linalg.norm(a - b) / np.linalg.norm(b)
    mre = np.mean(np.abs(a - b) / (np.abs(b) + 1e-3 * np.mean(b)))
    return 100 * float(rel), 100 * float(mre)


#: EnvConfig fields the command line overrides (experiments: --wide-deg, --wide-ratio, ...).
LIGHTS_OVERRIDES = {}
#: --exact-lights: the lights' exact single scatter instead of their model (what the residual's
#: lookups leave when the lights are perfect).
EXACT_LIGHTS = False


def lights_config():
    """The bake of rung 5 (bake.DEFAULT_LIGHTS lights, EnvConfig's defaults otherwise)."""
    kw = {"lights_max": LIGHTS_MAX, "lights_k": LIGHTS_K, **LIGHTS_OVERRIDES}
    return env_bake.EnvConfig(**kw)


def set_candidate_widths(widths):
    """lookup_mix.CANDIDATE_S = widths (x rough, the search's), and S_BOUNDS reaching 1.25 x the
    widest, so that refine_row can widen it too (experiments: --candidate-s here and in
    tools/row_capacity.py)."""
    lookup_mix.CANDIDATE_S = tuple(widths)
    widest = 1.25 * max(lookup_mix.CANDIDATE_S)
    lookup_mix.S_BOUNDS = (lookup_mix.S_BOUNDS[0], max(lookup_mix.S_BOUNDS[1], widest))


def fit_tables(
    scenes,
    names=lookup_mix.NAMES,
    rows=None,
    start=None,
    k=lookup_mix.K,
    beam=lookup_mix.BEAM,
    refine=True,
    base_keys=None,
):
    """Fit tables `names` (rows: the roughness nodes to fit, None = all; the others come from
    `start`, default the plain lookup; beam: lookup_mix.fit_row's search width). refine: then
    lookup_mix.refine_row's keys per mu node. base_keys {"<name> <rough>": keys (K, 2)}: skip
    fit_row's search and refine from these (a shipped table's fit_report, --refine-only)."""
    tables = {}
    report = {}
    for which in names:
        table = lookup_mix.mirror_table(k) if start is None else start[which]
        for i, rough in enumerate(lookup_mix.ROUGH_NODES):
            if rough == 0.0 or (rows is not None and round(rough, 3) not in rows):
                continue  # a mirror: the plain lookup is exact
            cases = [s.case(which, rough) for s in scenes]
            name = f"{which} {rough:.1f}"
            if base_keys is None:
                keys, w, rss, yy = lookup_mix.fit_row(cases, rough, k, beam)
            else:
                keys, w, rss, yy = np.asarray(base_keys[name]["keys"], np.float64), None, None, None
            entry = {"keys": keys.tolist()}
            if rss is not None:
                entry["relative_rms"] = float(np.sqrt(rss / yy))
            elif "relative_rms" in base_keys[name]:
                entry["relative_rms"] = base_keys[name]["relative_rms"]
            if refine:
                # refine_row leaves a row of the plain lookup alone (lookup_mix.is_plain_row)
                table["keys"][i], table["weights"][i], rss, yy = lookup_mix.refine_row(
                    cases, rough, keys
                )
                if lookup_mix.is_plain_row(keys, table["weights"][i]):
                    entry["refined"] = "no: the plain lookup"
                else:
                    entry["relative_rms_refined"] = float(np.sqrt(rss / yy))
            else:
                if w is None:  # --refine-only --no-refine: the search's weights for its keys
                    _, w, _, _ = lookup_mix.refine_row(cases, rough, keys, steps=())
                table["keys"][i], table["weights"][i] = keys[:, None, :], w
            report[name] = entry
            print(f"  {name}: {entry}", file=sys.stderr, flush=True)
        tables[which] = table
    return tables, report


def fit_grazing(scenes, tables, names=lookup_mix.NAMES):
    """Add to each table its grazing lobe's weights (lookup_mix's docstring), row by row, for
    the row's lookups as fitted: non-negative, summing to 1 per mu node
    (lookup_mix.fit_lobe_weights). Row 0 (a mirror), a row of the plain lookup alone
    (is_plain_row: the small sun's row 0.1) and a row whose fit does not predict held-out HDRIs
    better than the F = 1 weights keep their F = 1 weights. Returns the report
    {"<name> <rough>": {leave-one-HDRI-out and F = 1 weights' relative rms, fitted}}."""
    report = {}
    for which in names:
        table = tables[which]
        w_g = np.array(table["weights"], np.float64)
        keys = lookup_mix.per_node_keys(table["keys"])
        for i, rough in enumerate(lookup_mix.ROUGH_NODES):
            if rough == 0.0 or lookup_mix.is_plain_row(keys[i], table["weights"][i]):
                continue
            cases = [s.case(which, rough, grazing=table) for s in scenes]
            w_g[i], fitted, loo, rss_f1, yy = lookup_mix.fit_lobe_weights(
                cases, rough, keys[i], table["weights"][i]
            )
            entry = {
                "held_out_relative_rms": float(np.sqrt(loo / yy)),
                "f1_weights_relative_rms": float(np.sqrt(rss_f1 / yy)),
                "fitted": fitted,
            }
            report[f"{which} {rough:.1f}"] = entry
            print(f"  grazing {which} {rough:.1f}: {entry}", file=sys.stderr, flush=True)
        table["weights_grazing"] = w_g
    return report


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=SHIPPED)
    ap.add_argument("--size", type=int, default=SIZE)
    ap.add_argument(
        "--eval-only", action="store_true", help="measure the shipped tables, fit nothing"
    )
    ap.add_argument("--wide-deg", type=float, help="EnvConfig.lights_wide_deg (experiments)")
    ap.add_argument("--wide-ratio", type=float, help="EnvConfig.lights_wide_ratio")
    ap.add_argument("--compact-ratio", type=float, help="EnvConfig.lights_compact_ratio")
    ap.add_argument(
        "--turns",
        help="train also on each HDRI turned by these azimuths (degrees), e.g. 137.5 "
        "(TurnedScenes; experiments)",
    )
    ap.add_argument(
        "--turn0-weight",
        type=float,
        help="with --turns: the unturned HDRI's weight against all its turns together "
        "(1: as much as all of them; default: each turn as much as the unturned one)",
    )
    ap.add_argument(
        "--tables", default="residual", help="with --rows: the tables refitted (full,residual)"
    )
    ap.add_argument(
        "--grow-k", help="EnvConfig.lights_grow_k, e.g. 1,2,5 (experiments; 'off': none)"
    )
    ap.add_argument("--rel-floor", type=float, help="lookup_mix.REL_FLOOR of the fit's weights")
    ap.add_argument(
        "--candidate-s",
        help="lookup_mix.CANDIDATE_S, the search's widths (x rough), e.g. 0.5,0.75,1,1.5,2,3,4; "
        "S_BOUNDS then reaches 1.25 x the widest",
    )
    ap.add_argument(
        "--rows",
        help="refit only these roughness rows of the residual table, "
        "e.g. 0.4,0.5 (experiments; the rest from the shipped table)",
    )
    ap.add_argument(
        "--grazing-only",
        action="store_true",
        help="fit only the grazing lobe's weights of the tables in --out for their lookups "
        "(fit_grazing), keeping everything else",
    )
    ap.add_argument("--k", type=int, default=lookup_mix.K, help="lookups per row")
    ap.add_argument(
        "--no-refine",
        action="store_true",
        help="one (t, s) per lookup and row, as before lookup_mix.refine_row (experiments)",
    )
    ap.add_argument(
        "--refine-only",
        action="store_true",
        help="skip fit_row's search: refine the keys --out's fit_report chose (--rows too)",
    )
    ap.add_argument(
        "--eval-size", type=int, help="probe size of the held-out table (default --size)"
    )
    ap.add_argument(
        "--rim",
        action="store_true",
        help="train also on grazing pixels the probe does not reach (rim_pixels)",
    )
    ap.add_argument(
        "--beam",
        type=int,
        default=lookup_mix.BEAM,
        help="subsets kept per size in the search (1: greedy, before the beam search)",
    )
    ap.add_argument("--lights", type=int, help="lights per bake (default env.bake.DEFAULT_LIGHTS)")
    ap.add_argument("--eval-rough", help="roughnesses of the held-out table (default EVAL_ROUGH)")
    ap.add_argument(
        "--exact-lights",
        action="store_true",
        help="shade the lights by the exact single scatter of their excess radiance (studies: "
        "what the residual's lookups leave when the light model is perfect)",
    )
    ap.add_argument(
        "--eval-hdris",
        help="HDRIs of the evaluation table (default TEST; a TRAIN one is in sample for the fit; "
        "or .exr paths, e.g. build/sun_case.exr written by tools/sun_case.py)",
    )
    args = ap.parse_args()
    global LIGHTS_OVERRIDES, EVAL_ROUGH, TEST, EXACT_LIGHTS
    EXACT_LIGHTS = args.exact_lights
    if args.eval_hdris:
        TEST = tuple(args.eval_hdris.split(","))
    if args.wide_deg is not None:
        LIGHTS_OVERRIDES["lights_wide_deg"] = args.wide_deg
    if args.wide_ratio is not None:
        LIGHTS_OVERRIDES["lights_wide_ratio"] = args.wide_ratio
    if args.compact_ratio is not None:
        LIGHTS_OVERRIDES["lights_compact_ratio"] = args.compact_ratio
    if args.grow_k is not None:
        grow = () if args.grow_k == "off" else tuple(float(g) for g in args.grow_k.split(","))
        LIGHTS_OVERRIDES["lights_grow_k"] = grow
    if args.rel_floor is not None:
        lookup_mix.REL_FLOOR = args.rel_floor
    if args.candidate_s:
        set_candidate_widths(float(x) for x in args.candidate_s.split(","))
    if args.lights is not None:
        LIGHTS_OVERRIDES["lights_max"] = args.lights
    if args.eval_rough:
        EVAL_ROUGH = tuple(float(x) for x in args.eval_rough.split(","))
    t0 = time.time()
    eval_size = args.eval_size or args.size
    if args.eval_only:
        evaluate(lookup_mix.load(path=args.out), eval_size)
        return
    turns = (0.0,) + tuple(float(t) for t in args.turns.split(",")) if args.turns else (0.0,)
    train = [
        TurnedScenes(n, args.size, turns, rim=args.rim, turn0_weight=args.turn0_weight)
        for n in TRAIN
    ]
    print(f"training scenes ready ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
    if args.grazing_only:
        with open(args.out) as f:
            doc = json.load(f)
        tables = lookup_mix.load(path=args.out)
        doc["grazing_report"] = fit_grazing(train, tables)
        doc["grazing"] = {
            "command": " ".join(["nice .venv/bin/python tools/fit_lookup_mix.py"] + sys.argv[1:]),
            "lobe": f"F(c; {lookup_mix.GRAZING_R}, 0) - {lookup_mix.GRAZING_R}",
        }
        for name, table in tables.items():  # the rest of the file byte for byte as it was
            w_g = np.asarray(table["weights_grazing"]).round(6).tolist()
            doc["tables"][name]["weights_grazing"] = w_g
        lookup_mix.write_doc(doc, args.out)
        print(f"wrote {args.out} ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
        evaluate(tables, eval_size)
        return
    if args.rows:
        rows = {round(float(x), 3) for x in args.rows.split(",")}
        shipped = lookup_mix.load()
        base = None
        if args.refine_only:  # refine the keys --out's fit_report names, no search
            with open(args.out) as f:
                base = json.load(f)["fit_report"]
        refit, report = fit_tables(
            train,
            tuple(args.tables.split(",")),
            rows,
            start=shipped,
            beam=args.beam,
            refine=not args.no_refine,
            base_keys=base,
        )
        tables = {**shipped, **refit}  # the tables not refitted as shipped
        fit_grazing(train, tables, tuple(args.tables.split(",")))
        if os.path.abspath(args.out) != os.path.abspath(SHIPPED):  # never half a shipped file
            lookup_mix.save(tables, args.out, {"command": " ".join(sys.argv), "fit_report": report})
            print(f"wrote {args.out}", file=sys.stderr, flush=True)
        evaluate(tables, eval_size)
        return
    base = None
    if args.refine_only:
        with open(args.out) as f:
            base = json.load(f)["fit_report"]
    tables, report = fit_tables(
        train, k=args.k, beam=args.beam, refine=not args.no_refine, base_keys=base
    )
    grazing_report = fit_grazing(train, tables)
    meta = {
        "grazing_report": grazing_report,
        "command": "nice .venv/bin/python tools/fit_lookup_mix.py"
        + (" --refine-only" if args.refine_only else "")
        + (f" --turns {args.turns}" if args.turns else "")
        + (f" --turn0-weight {args.turn0_weight:g}" if args.turn0_weight is not None else ""),
        "train_turns_deg": list(turns),
        "train_turn0_weight": args.turn0_weight,
        "what": "lookup mixtures per roughness row (addon/core/lookup_mix.py)",
        "train_hdris": list(TRAIN),
        "test_hdris": list(TEST),
        "probe_size": args.size,
        "rim": {"size": RIM_SIZE, "mu": [RIM_MU_MIN, RIM_MU], "step": RIM_STEP}
        if args.rim
        else None,
        "lights": {
            key: getattr(lights_config(), f"lights_{key}")
            for key in (
                "max",
                "k",
                "max_spread_deg",
                "wide_deg",
                "wide_ratio",
                "compact_ratio",
                "split_deg",
                "split_slots",
                "free_rough",
                "halo_kurtosis",
                "halo_min_deg",
            )
        }
        | {"schedule_size": env_bake.SCHEDULE_SIZE},
        "light_model": light_shading.shipped_model(),
        "k": args.k,
        "beam": args.beam,
        "refined": not args.no_refine,
        "refine_steps": [list(q) for q in lookup_mix.REFINE_STEPS],
        "candidates": {"t": list(lookup_mix.CANDIDATE_T), "s": list(lookup_mix.CANDIDATE_S)},
        "fit_report": report,
    }
    lookup_mix.save(tables, args.out, meta)
    print(f"wrote {args.out} ({time.time() - t0:.0f} s)", file=sys.stderr, flush=True)
    evaluate(tables, eval_size)


def evaluate(tables, size):
    """Print the held-out table (TEST HDRIs) of every rung."""
    print(f"\nlights: {light_shading.shipped_model()}")
    print("\nSingle scatter, held-out HDRIs, relL2 / MRE (%), baked levels:\n")
    names = (
        "plain",
        "fit2",
        "lights+plain",
        "lights+fit2",
        "dielectric, F=1 weights",
        "dielectric, grazing lobe",
    )
    print("| HDRI | rough | " + " | ".join(names) + " |")
    print("|---|---:|" + "---:|" * len(names))
    summary = {}
    for name in TEST:
        s = Scene(name, size)
        for rough in EVAL_ROUGH:
            row = s.rungs(tables, rough)
            for k, v in row.items():
                summary.setdefault((k, rough), []).append(v)
            cells = " | ".join(f"{row[k][0]:.1f} / {row[k][1]:.1f}" for k in names)
            print(f"| {name} | {rough:g} | {cells} |", flush=True)
    print("\n| rough | " + " | ".join(f"{k} median" for k in names) + " |")
    print("|---:|" + "---:|" * len(names))
    for rough in EVAL_ROUGH:
        cells = []
        for k in names:
            v = np.array(summary[(k, rough)])
            cells.append(f"{np.median(v[:, 0]):.1f} / {np.median(v[:, 1]):.1f}")
        print(f"| {rough:g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
