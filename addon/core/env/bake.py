"""The environment bake: prefiltered specular levels, M (multiple scattering) and Q (diffuse).

``bake_environment(hdri, config)`` returns an ``EnvBake`` (see the environment-bake contract in
docs/environment.md):

  specular[l]  (H_l, 2 H_l, 3) GGX-prefiltered radiance, rough = specular_rough[l] (prefilter.py)
  multiple[i]  (H_m, 2 H_m, 3) M(n; rough = multiple_rough[i])                (THEORY 5.6)
  diffuse[i][j] (H_d, 2 H_d, 3) Q(n; rough = diffuse_rough[i], r = diffuse_r[j]) (THEORY 5.6)

All images are equirect in Blender's world mapping (equirect.py), row 0 = top (+Z), float32,
in the units of the input radiance. ``EnvBake.write(dir)`` stores one float32 ZIP EXR per image
and ``manifest.json``; the bake is deterministic (no random numbers), so two bakes of the
same input are byte-identical.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os

import numpy as np

from .. import exr, light_shading
from . import bright as bright_mod
from . import halos, kernels, prefilter
from . import hdri as hdri_mod
from . import lights as lights_mod

#: Lights a bake with extraction keeps (rung 5), as BEYOND_SPLIT_SUM.md: 4 against 3 measured
#: 2.1 / 3.1% against 3.0 / 3.6% at rough 0.45 (single scatter, held out; docs/
#: beyond_split_sum.md). Rung 5 renders with OSL in Cycles (compat.OSL_LOOKUPS), whose SVM
#: stack 4 lights overflowed already before the gates.
DEFAULT_LIGHTS = 4
#: Rows of a bake's lights array at most (lights_max plus the sub-lights of splitting): the
#: most the residual table was fitted with (4 + 4) and the frame-time bench measured
#: (`python -m addon bench nodegroup --hdri courtyard.exr`). Eevee links more: with the
#: groups' constants compiled in (blender/nodes._constant_inputs) 16 lights render; before
#: that 5 overflowed its 64 KiB uniform block (66752 bytes; docs/node_group.md).
MAX_LIGHT_ROWS = 8
#: What the schedule compares the lobe with (schedule_size, light_from_levels).
#: luts/lookup_mix.json records the one its residual table was fitted with, and a test compares
#: them.
SCHEDULE_SIZE = "area spread of a wider light, spread of a compact one"
GENERATOR = "addon.core.env.bake"
#: 2: bright texels as exact point lights (bright.py); M at rough > 1/4 from a 2x source.
#: 3: rung 6's rows of height 128 sum the texels near each texel's latitude at 512 (lobe_near).
#: 4: rung 6's rows keep lights at least LOBE_SPREAD_DEG wide in their levels.
GENERATOR_VERSION = 4
MANIFEST = "manifest.json"
LAYOUT = "equirect"
MAPPING = (
    "Blender world: u = 0.5 - atan2(y, x) / (2 pi), v = 0.5 + asin(z) / pi; "
    "EXR row 0 = top (+Z); pixel (row j, col i) centre u = (i + 0.5) / W, v = 1 - (j + 0.5) / H"
)


@dataclasses.dataclass(frozen=True)
class EnvConfig:
    """Sizes and roughness grids of the bake (defaults: the shipped layout)."""

    max_width: int = hdri_mod.MAX_WIDTH
    specular_levels: int = prefilter.LEVELS
    specular_heights: tuple = prefilter.HEIGHTS
    source_factor: int = prefilter.SOURCE_FACTOR
    #: Kernel weight a sharp specular level leaves to the far-tail grid (kernels.ggx_support;
    #: 0 = the whole kernel at full size).
    specular_tail: float = kernels.GGX_TAIL
    #: Rows of the coarse grid that puts the cut tail back (prefilter.FAR_HEIGHT; 0 = off).
    specular_far_height: int = prefilter.FAR_HEIGHT
    multiple_rough: tuple = tuple((i + 1) / 8 for i in range(8))
    multiple_height: int = 32
    #: The M kernel at low roughness is a thin band near the horizon: levels with rough at or
    #: below multiple_fine_below read a source multiple_source_factor times their height.
    multiple_source_factor: int = 4
    multiple_fine_below: float = 0.25
    #: The diffuse Q maps' roughness nodes (the node group blends two, linearly): 1/6 steps,
    #: since 1/3 steps left sunrise's plastic at rough 0.2 with 0.99 / 1.36% relL2 / MRE of the
    #: diffuse term (0.39 / 0.54% with 1/6, 0.40 / 0.58% with 1/8; tools/term_errors.py
    #: --diffuse-rough; docs/beyond_split_sum.md "The diffuse term's roughness nodes"). No
    #: extra taps: the nodes are rows of one atlas.
    diffuse_rough: tuple = tuple(i / 6 for i in range(7))
    diffuse_r: tuple = (0.0, 1 / 3, 2 / 3, 1.0)
    diffuse_height: int = 32
    bright_tau: float = bright_mod.TAU
    bright_max: int = bright_mod.MAX_COUNT
    lut_dir: str | None = None
    #: Light extraction (issue 4 rung 5, lights.py): up to lights_max compact regions above
    #: lights_k x the mean luminance become lights (EnvBake.lights) and the specular levels are
    #: baked from the clamped residual; M and Q always see the whole environment. 0: off.
    lights_max: int = 0
    lights_k: float = 10.0
    #: Regions whose power spread is at most this (degrees) are compact lights (scheduled with
    #: lights_compact_ratio); wider ones with lights_wide_ratio (tools/light_sweep.py: lights at
    #: every level + the exact residual at rough 0.1 / 0.2 / 0.3, median over 5 HDRIs, relL2
    #: 2.15 / 0.40 / 0.11% with 1 degree, 5.61 / 0.92 / 0.17% without a limit, with the
    #: anisotropic widening and the tail cap; docs/beyond_split_sum.md).
    lights_max_spread_deg: float = 1.0
    #: Roughness schedule for wider regions (light_shading): a region of spread up to
    #: lights_wide_deg (degrees; 0 = off) may be a light too, taken out of the levels from the
    #: first one whose alpha = rough^2 is at least lights_wide_ratio x sigma, sigma its
    #: area_spread (schedule_size; the spread for a round light, less for an elongated one:
    #: studio's 3.97 x 0.41 degree strip 1.80, not 3.99; docs/beyond_split_sum.md "Scheduling
    #: lights by their area"); below it the levels keep it and the node group gates its exact
    #: shading off by the same level weights.
    #: Ratio 0.5 since the ellipse model and the keys per mu node (0.75 with the tail cap, 1 with
    #: the anisotropic widening alone, 2 with the isotropic one), measured against 0.75 by
    #: refitting the residual table with each (tools/fit_lookup_mix.py --wide-ratio;
    #: docs/beyond_split_sum.md "Which ratio, with the ellipse model").
    lights_wide_deg: float = 30.0
    lights_wide_ratio: float = 0.5
    #: A compact light leaves the levels whose alpha is at least lights_compact_ratio x its
    #: spread: sharper lobes see the light's shape, which its level keeps and a (widened)
    #: point light does not (sunset's sun at rough 0.05: 26.4% single-scatter relL2 as a light
    #: against 6.0% in the levels; docs/beyond_split_sum.md "Sharp lobes").
    lights_compact_ratio: float = 0.75
    #: Growing (lights.py step 6): the factors g of the mean luminance a light's region may grow
    #: down to, lowest first, so the residual keeps no plateau of luminance lights_k x the mean
    #: where a light was cut out (empty: off; lights.GROW_SPREAD limits the growth). Off: with
    #: (1, 2, 5) and the residual table refitted, rung 5 gains from rough 0.45 up but loses at
    #: 0.2-0.25 (docs/beyond_split_sum.md "Growing the lights' regions").
    lights_grow_k: tuple = ()
    #: Splitting (lights.py step 7): up to lights_split_slots more lights (and at most
    #: MAX_LIGHT_ROWS in all), handed to the
    #: strongest wide lights as sub-lights (a light of area spread s into up to
    #: ceil((s / lights_split_deg)^2) power-weighted k-means clusters of its texels), so that a
    #: wide region that is not an ellipse (courtyard's archway of sky) is shaded as several.
    #: With lights_free_rough 0.3 and the residual table refitted, courtyard's gold at rough
    #: 0.25 / 0.3 / 0.35 went 3.12 / 4.04 / 4.56 -> 2.43 / 2.47 / 2.60% relL2 and held-out
    #: forest's at 0.25 3.11 -> 2.03% (tools/term_errors.py; docs/beyond_split_sum.md "Wide
    #: lights as sub-lights"). lights_split_slots 0: off.
    lights_split_deg: float = 4.0
    lights_split_slots: int = 4
    #: Core and halo (halos.py): a wider light (spread above lights_max_spread_deg) whose
    #: whitened kurtosis is above this is shaded as its core and its halo, two lights, in the
    #: rows the split left (0: off).
    lights_halo_kurtosis: float = halos.HALO_KURTOSIS
    #: The spread (degrees) a light must exceed to be split into core and halo; None: the
    #: compact lights' bound, lights_max_spread_deg (studies: 0 splits compact lights too).
    lights_halo_min_deg: float | None = None
    #: Roughness from which rung 5's table rows read light-free copies of the levels and shade
    #: every light exactly (EnvBake.specular_free; None: off). The schedule above serves a
    #: level's own roughness, but a rough pixel's narrow lookups read sharp levels that keep
    #: wide lights. Per table row, so pixels between rows 0.3 and 0.4 blend both and the
    #: radiance stays continuous (tools/fit_lookup_mix.py --eval-only; docs/beyond_split_sum.md
    #: "Light-free levels for rough pixels"). 0.3 since the wide lights are split (above): 0.4
    #: left row 0.3 reading sharp levels that keep courtyard's sky patches (4.16% relL2 at
    #: rough 0.3 with the split, 2.89% with 0.3, before the table's refit).
    lights_free_rough: float | None = 0.3
    #: Indices of the specular levels to bake (None: all). A scene that uses only part of the
    #: roughness range keeps a contiguous subset (addon.core.scene_needs); EnvBake.specular_rough
    #: then lists the kept levels' roughness. Empty diffuse_rough/diffuse_r skip the Q term.
    specular_keep: tuple | None = None
    #: Rung 6 (lobe levels, lobe_levels.py): the roughness values to bake lobe levels at
    #: (empty: none). Needs lights_max > 0: at each row, the lights the schedule above keeps in
    #: the levels (light_from_levels) go into its lobe levels, the others are shaded exactly
    #: (docs/beyond_split_sum.md "Lobe levels"). Sizes: lobe_height(rough), lobe_orients
    #: orientations, lobe_mu nodes in theta_o.
    lobe_rough: tuple = ()
    lobe_orients: int = 16
    lobe_mu: int = 8

    def to_json(self):
        d = dataclasses.asdict(self)
        d["specular_heights"] = list(self.specular_heights)
        d["multiple_rough"] = list(self.multiple_rough)
        d["diffuse_rough"] = list(self.diffuse_rough)
        d["diffuse_r"] = list(self.diffuse_r)
        if self.lights_grow_k:
            d["lights_grow_k"] = [float(g) for g in self.lights_grow_k]
        else:
            del d["lights_grow_k"]  # off: config hashes of earlier bakes stay valid
        if not self.lights_halo_kurtosis:
            del d["lights_halo_kurtosis"]  # off: config hashes of earlier bakes stay valid
        if self.lights_halo_min_deg is None:
            del d["lights_halo_min_deg"]  # the default: the hashes of the default stay
        if not (self.lights_split_deg and self.lights_split_slots):
            del d["lights_split_deg"], d["lights_split_slots"]  # off: earlier hashes stay valid
        if self.specular_keep is not None:
            d["specular_keep"] = [int(i) for i in self.specular_keep]
        else:
            del d["specular_keep"]  # the default: config hashes of earlier bakes stay valid
        if self.lobe_rough:
            d["lobe_rough"] = [float(r) for r in self.lobe_rough]
        else:
            del d["lobe_rough"], d["lobe_orients"], d["lobe_mu"]  # off: earlier hashes stay
        return d


@dataclasses.dataclass
class EnvBake:
    """Baked environment terms; images are (H, 2H, 3) float32, row 0 = top."""

    specular: list
    specular_rough: list
    multiple: list
    multiple_rough: list
    diffuse: list  # [i_rough][j_r]
    diffuse_rough: list
    diffuse_r: list
    info: dict = dataclasses.field(default_factory=dict)
    #: (lights_max, light_shading.COLUMNS) extracted lights (light_shading.lights_array) or None
    #: (no extraction):
    #: the specular levels are then the residual's.
    lights: np.ndarray | None = None
    #: Per specular level, a copy with every light taken out, or None where the level has them
    #: all out already or no pixel >= lights_free_rough reads it (EnvConfig.lights_free_rough);
    #: None: no copies (no lights, or the option off).
    specular_free: list | None = None
    lights_free_rough: float | None = None
    #: Rung 6's rows (EnvConfig.lobe_rough): LobeRow per roughness, ascending; None: none.
    lobe: list | None = None

    def images(self):
        """(name, kind, params, image) for every stored image, in file order."""
        out = []
        for i, (img, rough) in enumerate(zip(self.specular, self.specular_rough, strict=True)):
            out.append((f"specular_{i}", "specular", {"level": i, "rough": rough}, img))
        for i, img in enumerate(self.specular_free or []):
            if img is not None:
                params = {"level": i, "rough": self.specular_rough[i]}
                out.append((f"specular_free_{i}", "specular_free", params, img))
        for i, (img, rough) in enumerate(zip(self.multiple, self.multiple_rough, strict=True)):
            out.append((f"multiple_{i}", "multiple", {"level": i, "rough": rough}, img))
        for i, rough in enumerate(self.diffuse_rough):
            for j, r in enumerate(self.diffuse_r):
                params = {"i_rough": i, "j_r": j, "rough": rough, "r": r}
                out.append((f"diffuse_{i}_{j}", "diffuse", params, self.diffuse[i][j]))
        for i, row in enumerate(self.lobe or []):
            params = {"row": i, "rough": row.rough, "gates": [float(x) for x in row.gates]}
            params["mu"] = [float(x) for x in row.plain.mu]
            params["source_height"] = row.plain.source_height
            if row.plain.near is not None:
                params["near"] = [int(row.plain.near[0]), float(row.plain.near[1])]
            for which in ("plain", "grazing"):
                tiles = getattr(row, which).values  # (M, J, H, 2H, 3) -> (M H, J 2H, 3)
                m, j, h, w, _ = tiles.shape
                flat = tiles.transpose(0, 2, 1, 3, 4).reshape(m * h, j * w, 3)
                out.append((f"lobe_{i}_{which}", f"lobe_{which}", dict(params), flat))
        return out

    def nbytes(self):
        """Bytes of the float32 RGB data (what a float32 texture of each image holds)."""
        return int(sum(img.nbytes for *_, img in self.images()))

    def write(self, out_dir):
        """Write <name>.exr per image and manifest.json; returns the manifest dict."""
        os.makedirs(out_dir, exist_ok=True)
        entries = []
        for name, kind, params, img in self.images():
            fname = f"{name}.exr"
            exr.write_exr(os.path.join(out_dir, fname), img)
            entries.append(
                {
                    "name": name,
                    "file": fname,
                    "kind": kind,
                    **params,
                    "shape": list(img.shape),
                    "sha256_data": exr.array_sha256(img),
                }
            )
        manifest = {
            "generator": GENERATOR,
            "generator_version": GENERATOR_VERSION,
            "layout": LAYOUT,
            "mapping": MAPPING,
            "units": "input radiance (each image is a weighted average of it)",
            "terms": {
                "specular": "GGX-prefiltered radiance, Karis 2013 n = v = R, kernel D(h) (n.l)+ "
                "normalised by its texel sum; level l: rough = specular_rough[l], alpha = rough^2",
                "multiple": "M(n; rough): kernel (1 - E(n.w)) (n.w)+ / (pi (1 - E_avg))",
                "diffuse": "Q(n; rough, r): kernel (1 - D0(n.w)) (n.w)+ / (pi (1 - D0_avg))",
            },
            "roughness_mapping": {
                "specular": "level = rough * (N - 1), linear blend between neighbours",
                "multiple": "level = rough * 8 - 1 clamped to [0, 7] (rough < 1/8: level 0)",
                "diffuse": "bilinear in (rough, r) over the diffuse_rough x diffuse_r grid",
            },
            "specular_rough": list(map(float, self.specular_rough)),
            "multiple_rough": list(map(float, self.multiple_rough)),
            "diffuse_rough": list(map(float, self.diffuse_rough)),
            "diffuse_r": list(map(float, self.diffuse_r)),
            "images": entries,
            "lights": None if self.lights is None else np.asarray(self.lights).tolist(),
            "lights_free_rough": self.lights_free_rough,
            **self.info,
        }
        with open(os.path.join(out_dir, MANIFEST), "w") as f:
            json.dump(manifest, f, indent=2, sort_keys=True)
            f.write("\n")
        return manifest

    @classmethod
    def load(cls, in_dir):
        """Read a directory written by write(); raises hdri.HdriError if it is incomplete."""
        path = os.path.join(in_dir, MANIFEST)
        if not os.path.isfile(path):
            raise hdri_mod.HdriError(f"no {MANIFEST} in {in_dir}")
        with open(path) as f:
            man = json.load(f)
        if man.get("layout") != LAYOUT:
            raise hdri_mod.HdriError(f"{path}: unknown layout {man.get('layout')!r}")
        imgs = {}
        for e in man["images"]:
            try:
                imgs[e["name"]] = exr.read_exr(os.path.join(in_dir, e["file"]))[..., :3]
            except exr.ExrError as exc:
                raise hdri_mod.HdriError(str(exc)) from exc
        n_s, n_m = len(man["specular_rough"]), len(man["multiple_rough"])
        dr, dg = man["diffuse_rough"], man["diffuse_r"]
        info = {k: man[k] for k in ("source", "config", "bright_texels") if k in man}
        free = [imgs.get(f"specular_free_{i}") for i in range(n_s)]
        free = free if any(f is not None for f in free) else None
        lobe = _load_lobe_rows(man, imgs)
        return cls(
            specular=[imgs[f"specular_{i}"] for i in range(n_s)],
            specular_rough=man["specular_rough"],
            multiple=[imgs[f"multiple_{i}"] for i in range(n_m)],
            multiple_rough=man["multiple_rough"],
            diffuse=[[imgs[f"diffuse_{i}_{j}"] for j in range(len(dg))] for i in range(len(dr))],
            diffuse_rough=dr,
            diffuse_r=dg,
            info=info,
            lights=None if man.get("lights") is None else np.asarray(man["lights"], np.float64),
            specular_free=free,
            lights_free_rough=man.get("lights_free_rough") if free else None,
            lobe=lobe,
        )


@dataclasses.dataclass
class LobeRow:
    """One roughness row of rung 6: lobe levels of the environment with the lights that the
    schedule keeps in the levels at `rough` (gates[j] = 0: light j in the levels, 1: shaded
    exactly), F = 1 (plain) and the grazing lobe's Fresnel (grazing)."""

    rough: float
    gates: np.ndarray
    plain: object
    grazing: object


def _load_lobe_rows(man, imgs):
    from .lobe_levels import LobeLevels

    entries = sorted(
        (e for e in man["images"] if e["kind"] == "lobe_plain"), key=lambda e: e["row"]
    )
    rows = []
    for e in entries:
        mu = np.asarray(e["mu"], np.float64)
        sets = []
        for which in ("plain", "grazing"):
            flat = imgs[f"lobe_{e['row']}_{which}"]
            m = len(mu)
            h = flat.shape[0] // m
            j = flat.shape[1] // (2 * h)
            tiles = flat.reshape(m, h, j, 2 * h, 3).transpose(0, 2, 1, 3, 4)
            near = tuple(e["near"]) if e.get("near") else None
            values = np.ascontiguousarray(tiles)
            sets.append(LobeLevels(values, e["rough"], mu, e["source_height"], near))
        rows.append(LobeRow(float(e["rough"]), np.asarray(e["gates"], np.float64), *sets))
    return rows or None


#: Rung 6's lobe levels need a lobe a few texels wide: below this roughness (alpha 0.0225, a
#: lobe of about 2.6 degrees against 128 rows' 1.4-degree texels) they are refused (rung 5
#: serves sharper materials).
LOBE_MIN_ROUGH = 0.15


def lobe_height(rough):
    """Height of rung 6's lobe levels at `rough`: 128 below rough 0.35 (alpha < 0.12), else 64
    (tools/lobe_levels.py --residual on forest: rough 0.2's residual 2.04 / 1.84% relL2 / MRE
    at 64, 0.65 / 0.67% at 128; rough 0.5's 0.38 / 0.51% at 32, 0.27 / 0.38% at 64)."""
    return 128 if rough < 0.35 else 64


#: Rung 6's rows of height 128 sum the source rows within LOBE_NEAR_BAND_DEG of each texel's
#: latitude at LOBE_NEAR_HEIGHT (the working image's own height where it is lower), the rest at
#: 128 (lobe_levels.bake's near). On the residual (tools/lobe_levels.py --residual 128:16:8
#: --source 128 [--near 512:10]) relL2 / MRE %, at rough 0.2: night 4.00 / 0.55 -> 1.05 /
#: 0.34, forest 0.65 / 0.67 -> 0.45 / 0.44, courtyard -> 0.59 / 0.55 (sums at 256 everywhere:
#: night 1.63 / 0.38, forest 0.49 / 0.47, at 4 times the cost); at rough 0.3: night 0.81 / 0.43
#: -> 0.51 / 0.36, forest, courtyard and studio within 0.03. The bake of a row takes about 2.3
#: times as long (22 -> 51 s). Rows of height 64 gain nothing from it (rough 0.5, --source 64
#: --near 256:20: courtyard 0.65 / 0.83 -> 0.64 / 0.81, forest 0.27 / 0.38 -> 0.28 / 0.38).
LOBE_NEAR_HEIGHT = 512
LOBE_NEAR_BAND_DEG = 10.0


def lobe_near(height, image_height):
    """near (lobe_levels.bake) of a rung-6 row of `height` over a working image of image_height
    rows: (near height, band radians), or None (rows of 64, or an image no finer than 128)."""
    near = min(LOBE_NEAR_HEIGHT, int(image_height))
    if height < 128 or near <= height:
        return None
    return (near, float(np.radians(LOBE_NEAR_BAND_DEG)))


#: Rung 6 keeps in its levels every light at least LOBE_SPREAD_DEG wide (its spread), whatever
#: rung 5's schedule does with it: the levels hold such a light's own shape, its model (a
#: uniform ellipse of its moments) does not. Measured in numpy on the eight bundled HDRIs
#: (tools/lobe_levels.py --modes rung5,spread:k; docs/beyond_split_sum.md "A light rule of rung
#: 6's own"): courtyard's lights of 6.95 and 9.49 degrees in the levels take its metals at rough
#: 0.5 from 1.42-1.48 to 0.90-0.93% relL2, no case worse by more than 0.02 points. Lights of
#: 4.2-5.5 degrees cost up to 0.04 points at rough 0.5-1.0 (forest, studio); at rough 0.2 those
#: of 2.8-4.2 degrees take forest's metals 0.68-0.70 -> 0.41-0.47% but studio's MRE 1.20-1.23 ->
#: 1.46-1.60%. No bundled light lies between 5.5 and 6.95 degrees.
LOBE_SPREAD_DEG = 6.0


def lobe_gates(rough, level_rough, from_level, spreads=None):
    """Per light, the gate rung 6's row at `rough` shades it with: clamp(c - m_j + 1, 0, 1), c
    the level coordinate of rough among the levels' roughness, m_j the light's first level
    without it (light_from_levels); 0: the light stays in the row's levels, 1: shaded. With the
    lights' spreads (radians), a light at least LOBE_SPREAD_DEG wide stays in the levels."""
    c = float(np.interp(rough, level_rough, np.arange(len(level_rough))))
    gates = np.clip(c - np.asarray(from_level, np.float64) + 1.0, 0.0, 1.0)
    if spreads is None:
        return gates
    wide = np.asarray(spreads, np.float64) >= np.radians(LOBE_SPREAD_DEG)
    return np.where(wide, 0.0, gates)


def lobe_source(residual, excess, gates):
    """What a row's lobe levels are baked from: the extraction's residual plus (1 - gate) of
    each light's excess (excess and gates in the same order; lights without excess, the
    lights array's unlit rows, are ignored)."""
    src = np.array(residual, np.float32)
    for gate, light in zip(gates[: len(excess)], excess, strict=True):
        if gate < 1.0:
            src += np.float32(1.0 - gate) * light
    return src


def bake_lobe_rows(image, ext, from_level, level_rough, config, progress=None):
    """Rung 6's LobeRow per config.lobe_rough (lobe_levels.bake_sets): the residual of the
    extraction plus the lights kept in the levels at that roughness (lobe_gates with the
    lights' spreads: rung 5's schedule and the wide lights, lobe_source);
    summed at the rows' height, and near each texel's latitude at a finer one (lobe_near)."""
    from .. import lookup_mix
    from . import lobe_levels

    rows = []
    image_height = int(np.asarray(image).shape[0])
    spreads = [light.spread for light in ext.lights]
    for rough in sorted(float(r) for r in config.lobe_rough):
        if not LOBE_MIN_ROUGH <= rough <= 1.0:
            raise ValueError(
                f"lobe levels (rung 6) need a roughness in [{LOBE_MIN_ROUGH}, 1], got {rough}: "
                "below it use rung 5 (lookup 'lights')"
            )
        height = min(lobe_height(rough), image_height)  # small worlds
        gates = lobe_gates(rough, level_rough, from_level, spreads)
        src = lobe_source(ext.residual, ext.excess, gates)
        if progress:
            progress(f"lobe levels at rough {rough:g}: {height} x {2 * height}")
        plain, grazing = lobe_levels.bake_sets(
            src,
            rough,
            height,
            config.lobe_orients,
            lobe_levels.mu_nodes(config.lobe_mu),
            height,
            (None, lookup_mix.grazing_excess),
            lobe_near(height, image_height),
        )
        rows.append(LobeRow(rough, gates, plain, grazing))
    return rows


def source_sha256(source):
    """sha256 of the file's bytes (a path) or of the array's float32 data (an array)."""
    if isinstance(source, (str, os.PathLike)):
        return exr.file_sha256(os.fspath(source))
    return exr.array_sha256(np.asarray(source, dtype=np.float32))


def extract_lights(image, config):
    """The light extraction (lights.extract_lights) a bake with ``config`` makes of a prepared
    image: up to lights_max regions above lights_k x the mean, of spread up to the larger of
    lights_max_spread_deg and lights_wide_deg, grown by lights_grow_k, split into sub-lights
    (lights_split_deg, lights_split_slots) and into cores and halos (lights_halo_kurtosis)."""
    widest = max(config.lights_max_spread_deg, config.lights_wide_deg)
    if config.lights_max > MAX_LIGHT_ROWS:
        raise ValueError(
            f"lights_max must be at most {MAX_LIGHT_ROWS} (the most lights the residual table "
            f"was fitted with and the frame-time bench measured), got {config.lights_max}"
        )
    slots = min(int(config.lights_split_slots), MAX_LIGHT_ROWS - int(config.lights_max))
    ext = lights_mod.extract_lights(
        image,
        config.lights_k,
        config.lights_max,
        max_spread=np.radians(widest),
        grow_k=config.lights_grow_k,
        split_deg=config.lights_split_deg,
        split_slots=slots,
    )
    rows = int(config.lights_max) + slots
    least = config.lights_halo_min_deg
    least = np.radians(config.lights_max_spread_deg if least is None else least)
    return halos.split_halos(ext, rows, config.lights_halo_kurtosis, min_spread=least)


def light_from_levels(spreads, level_rough, config=EnvConfig(), sizes=None):
    """From level m_j of each light (light_shading): the first level whose alpha = rough^2 is
    at least ratio x size, ratio = lights_compact_ratio for a compact light (spread at most
    lights_max_spread_deg) and lights_wide_ratio for a wider one (len(level_rough) if none: the
    light stays in every level). sizes (radians; None: the spreads): what the lobe is compared
    with, the bake's schedule_size of each light."""
    compact = np.radians(config.lights_max_spread_deg)
    alphas = np.square(np.asarray(level_rough, np.float64))
    out = []
    for spread, size in zip(spreads, spreads if sizes is None else sizes, strict=True):
        ratio = config.lights_compact_ratio if spread <= compact else config.lights_wide_ratio
        hits = np.nonzero(alphas >= ratio * size - 1e-12)[0]
        out.append(int(hits[0]) if hits.size else len(alphas))
    return out


def scheduled_light(light):
    """The light the schedule reads for ``light``: the whole light a sub-light was split from
    (lights.py step 7), else the light itself."""
    return light.whole if light.whole is not None else light


def schedule_size(light, config=EnvConfig()):
    """What the schedule compares the lobe with (light_from_levels, radians): a wider light's
    area spread (lights.Light.area_spread: an elongated light by its area, not its length), a
    compact light's spread (at most lights_max_spread_deg: a few texels across, its texel-centre
    moments are narrower than its bilinear footprint, so its aspect says little about its area:
    night's 0.2-degree light, sunrise's one-texel line). A sub-light (lights.py step 7) is
    scheduled as the light it was split from: the levels keep its part of a wide region as long
    as they keep the region (sub-lights out of the levels from their own smaller size took
    forest at rough 0.2 from 1.40 to 3.40% relL2, gold; docs/beyond_split_sum.md)."""
    light = scheduled_light(light)
    if light.spread <= np.radians(config.lights_max_spread_deg):
        return float(light.spread)
    return light.area_spread


def _free_level_indices(level_rough, from_level, config):
    """Levels that get a light-free copy: those a pixel >= lights_free_rough reads
    (lookup_mix.free_first_level on) that keep at least one light (index < max m_j)."""
    if config.lights_free_rough is None or not from_level:
        return []
    from .. import lookup_mix

    table = lookup_mix.load(config.lut_dir)["residual"]
    first = lookup_mix.free_first_level(level_rough, config.lights_free_rough, table)
    return [i for i in range(first, len(level_rough)) if i < max(from_level)]


def levels_of(image, config=EnvConfig()):
    """The specular levels (rough, height, source height) a bake of the prepared image bakes:
    prefilter.plan for its height, then config.specular_keep's subset."""
    cfg = config
    levels = prefilter.plan(
        image.shape[0], cfg.specular_levels, cfg.specular_heights, cfg.source_factor
    )
    if cfg.specular_keep is not None:
        keep = [int(i) for i in cfg.specular_keep]
        if not keep or min(keep) < 0 or max(keep) >= len(levels) or keep != sorted(set(keep)):
            raise ValueError(
                f"specular_keep must be increasing level indices in 0..{len(levels) - 1}, "
                f"got {cfg.specular_keep}"
            )
        levels = [levels[i] for i in keep]
    return levels


def bake_terms(image, config=EnvConfig(), progress=None):
    """Bake every term from a prepared working image (2:1, power-of-two width, sanitised)."""
    cfg = config
    residual, lights = bright_mod.split(image, cfg.bright_tau, cfg.bright_max)
    if progress:
        progress(f"{lights.count} bright texels handled as exact point lights")
    pyr = hdri_mod.pyramid(residual)
    work_h = image.shape[0]
    levels = levels_of(image, cfg)
    extracted, free_idx, lobe = None, [], None
    sources = [(list(range(len(levels))), image, pyr, lights)]  # (level indices, source...)
    if cfg.lights_max > 0:
        ext = extract_lights(image, cfg)
        from_level = light_from_levels(
            [scheduled_light(light).spread for light in ext.lights],
            [lv[0] for lv in levels],
            cfg,
            sizes=[schedule_size(light, cfg) for light in ext.lights],
        )
        rows = max(int(cfg.lights_max), len(ext.lights))  # sub-lights take rows only if made
        extracted = light_shading.lights_array(ext.lights, rows, from_level)
        groups = {}  # the lights taken out -> the levels that take out exactly those
        for lev in range(len(levels)):
            out_of = tuple(j for j, m in enumerate(from_level) if m <= lev)
            groups.setdefault(out_of, []).append(lev)
        free_idx = _free_level_indices([lv[0] for lv in levels], from_level, cfg)
        if free_idx:
            everything = tuple(range(len(ext.lights)))
            groups.setdefault(everything, [])
        sources = []
        for out_of, idx in groups.items():
            if not out_of:  # no light taken out: the whole image, split and pyramid above
                sources.append((idx, image, pyr, lights))
                continue
            kept = [j for j in range(len(ext.lights)) if j not in out_of]
            src = ext.residual_keeping(kept)
            src_res, src_bright = bright_mod.split(src, cfg.bright_tau, cfg.bright_max)
            src_pyr = hdri_mod.pyramid(src_res)
            if idx:
                sources.append((idx, src, src_pyr, src_bright))
            if free_idx and not kept:  # every light out: the free copies read this source
                sources.append(([("free", i) for i in free_idx], src, src_pyr, src_bright))
        if progress:
            share = ext.lights_energy / max(ext.total_energy, 1e-300)
            progress(f"{len(ext.lights)} lights extracted ({100 * share:.1f}% of the energy)")
        if cfg.lobe_rough:
            lobe = bake_lobe_rows(image, ext, from_level, [lv[0] for lv in levels], cfg, progress)
    elif cfg.lobe_rough:
        raise ValueError("lobe levels (lobe_rough) need light extraction (lights_max > 0)")
    specular = [None] * len(levels)
    specular_free = [None] * len(levels) if free_idx else None
    for idx, src, src_pyr, src_bright in sources:
        targets = [(specular_free, i[1]) if isinstance(i, tuple) else (specular, i) for i in idx]
        imgs = prefilter.prefilter(
            src_pyr,
            [levels[i] for _, i in targets],
            progress,
            bright=src_bright,
            level0=src,
            tail=cfg.specular_tail,
            far_height=cfg.specular_far_height,
        )
        for (target, i), img in zip(targets, imgs, strict=True):
            target[i] = img

    def zonal(kernel_list, out_h, factor):
        out_h = min(int(out_h), work_h)
        src_h = min(out_h * factor, work_h)
        return bright_mod.convolve_split_many(pyr[src_h], lights, out_h, 2 * out_h, kernel_list)

    if progress:
        progress(f"multiple scattering: {len(cfg.multiple_rough)} levels")
    # Low roughness: the M kernel is a thin band near the horizon, read from a finer source.
    fine = [i for i, r in enumerate(cfg.multiple_rough) if r <= cfg.multiple_fine_below]
    coarse = [i for i in range(len(cfg.multiple_rough)) if i not in fine]
    multiple = [None] * len(cfg.multiple_rough)
    for idx, factor in ((fine, cfg.multiple_source_factor), (coarse, cfg.source_factor)):
        if idx:
            imgs = zonal(
                [kernels.multiple(cfg.multiple_rough[i], cfg.lut_dir) for i in idx],
                cfg.multiple_height,
                factor,
            )
            for i, img in zip(idx, imgs, strict=True):
                multiple[i] = img
    if progress:
        progress(f"diffuse: {len(cfg.diffuse_rough)} x {len(cfg.diffuse_r)}")
    n_r = len(cfg.diffuse_r)
    flat = zonal(
        [
            kernels.diffuse(rough, r, cfg.lut_dir)
            for rough in cfg.diffuse_rough
            for r in cfg.diffuse_r
        ],
        cfg.diffuse_height,
        cfg.source_factor,
    )
    diffuse = [flat[i * n_r : (i + 1) * n_r] for i in range(len(cfg.diffuse_rough))]
    return EnvBake(
        specular=specular,
        specular_rough=[lv[0] for lv in levels],
        lights=extracted,
        lobe=lobe,
        specular_free=specular_free,
        lights_free_rough=cfg.lights_free_rough if specular_free is not None else None,
        multiple=multiple,
        multiple_rough=list(cfg.multiple_rough),
        diffuse=diffuse,
        diffuse_rough=list(cfg.diffuse_rough),
        diffuse_r=list(cfg.diffuse_r),
        info={
            "bright_texels": {
                "what": "texels above tau x mean luminance, convolved as exact point lights "
                "(bright.py); the rest from the area-averaged residual",
                "tau": float(cfg.bright_tau),
                "count": lights.count,
                "max_count": int(cfg.bright_max),
            }
        },
    )


def bake_environment(hdri, config=EnvConfig(), progress=None):
    """Load (path or array), sanitise and bake; see the module docstring. Returns EnvBake."""
    image, info = hdri_mod.prepare(hdri, config.max_width)
    out = bake_terms(image, config, progress)
    src = {"sha256": source_sha256(hdri), **info}
    if isinstance(hdri, (str, os.PathLike)):
        src["path"] = os.path.basename(os.fspath(hdri))
    out.info = {**out.info, "source": src, "config": config.to_json()}
    return out


def config_hash(config):
    """Short stable hash of a config (for caches)."""
    return hashlib.sha256(json.dumps(config.to_json(), sort_keys=True).encode()).hexdigest()[:16]
