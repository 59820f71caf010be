"""Bake only what the scene needs: a plan of environment terms from the materials' inputs.

Each material that uses the Imageworks node group contributes its inputs (``MaterialParams``):
albedo rho (RGB), reflectivity r (RGB), edge tint g (RGB) and roughness, each clamped to
[0, 1] like the node group clamps them; an input that is linked, driven or animated is
*unknown* (None) and counts as its whole range. ``plan_bake(materials, base)`` returns a
``BakePlan``; ``plan.config(base)`` is the ``EnvConfig`` for ``bake_environment``.

Rules (each term of the node group, node_groups/imageworks_ibl.py):
  * roughness range [lo, hi] = min/max roughness over the materials (unknown: [0, 1]).
  * specular levels (nodes rough_l = l / (N - 1)) and M levels (``multiple_rough``): keep the
    contiguous range from the last node <= lo to the first node >= hi, so every used roughness
    lies between two kept nodes (or at a clamped end) and interpolates as in the full bake;
    no levels below the smallest roughness used, none above the largest.
  * diffuse term Q (weight rho (1 - g) (1 - D0), Square Enix 2020): needed only if some
    material has a colour channel with rho > 0 and g < 1 (unknown counts as needed). Without
    such a material the plan has no diffuse rows (an all-metal scene bakes no Q, stores no
    env:Q image, and the node group is built without its Q branch: ``node_arrays``).
  * Q grid: roughness rows bracket the roughness range of the diffuse materials, reflectivity
    columns bracket the reflectivity range of their diffuse channels (same bracketing rule);
    subsets of a uniform axis stay uniform, so the node group addresses them the same way.
  * no Imageworks material at all: the full default bake (the scene may get materials later).

A material changed after the bake (a diffuse albedo on a scene baked all-metal, a roughness
outside the baked levels) is not covered by that bake: ``uncovered(plan, materials)`` says
what is missing, and the world and material panels show it as "rebake the world".

Pure Python/numpy, no bpy (the Blender side is addon/blender/bake_world.py).
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from .env import bake as env_bake
from .env import prefilter

#: The default bake layout the plan indexes into.
DEFAULT = env_bake.EnvConfig()
#: Tolerance when comparing a roughness / reflectivity with a grid node.
NODE_TOL = 1e-9


@dataclasses.dataclass(frozen=True)
class MaterialParams:
    """The Imageworks inputs of one material; None = unknown (linked, driven, animated)."""

    name: str
    albedo: tuple | None = (0.8, 0.8, 0.8)
    reflectivity: tuple | None = (0.04, 0.04, 0.04)
    edgetint: tuple | None = (0.0, 0.0, 0.0)
    roughness: float | None = 0.5


def _clamp01(x):
    """Clamp to [0, 1]; NaN -> None (unknown)."""
    x = float(x)
    if math.isnan(x):
        return None
    return min(max(x, 0.0), 1.0)


def _rgb(value, what, name):
    """A clamped RGB triple, or None when unknown (or any component NaN)."""
    if value is None:
        return None
    if isinstance(value, (int, float)):
        value = (value, value, value)
    vals = tuple(value)[:3]
    if len(vals) != 3:
        raise ValueError(f"material {name!r}: {what} needs 3 components, got {value!r}")
    out = tuple(_clamp01(v) for v in vals)
    return None if any(v is None for v in out) else out


def normalise(m):
    """MaterialParams with every input clamped to [0, 1] (NaN -> unknown)."""
    rough = None if m.roughness is None else _clamp01(m.roughness)
    return MaterialParams(
        name=str(m.name),
        albedo=_rgb(m.albedo, "albedo", m.name),
        reflectivity=_rgb(m.reflectivity, "reflectivity", m.name),
        edgetint=_rgb(m.edgetint, "edgetint", m.name),
        roughness=rough,
    )


def bracket(nodes, lo, hi):
    """Indices (contiguous range) of the nodes covering [lo, hi]: last node <= lo .. first >= hi."""
    nodes = [float(n) for n in nodes]
    if not nodes:
        return ()
    if lo > hi:
        raise ValueError(f"empty range [{lo}, {hi}]")
    below = [i for i, n in enumerate(nodes) if n <= lo + NODE_TOL]
    above = [i for i, n in enumerate(nodes) if n >= hi - NODE_TOL]
    i0 = below[-1] if below else 0
    i1 = above[0] if above else len(nodes) - 1
    return tuple(range(i0, i1 + 1))


def diffuse_channels(m):
    """Channel indices whose diffuse weight rho_c (1 - g_c) can be non-zero (unknown: all)."""
    if m.albedo is None or m.edgetint is None:
        return (0, 1, 2)
    return tuple(c for c in range(3) if m.albedo[c] > 0.0 and m.edgetint[c] < 1.0)


@dataclasses.dataclass(frozen=True)
class BakePlan:
    """Which environment terms to bake (indices into the base EnvConfig's grids)."""

    specular_keep: tuple
    multiple_keep: tuple
    diffuse_rough_keep: tuple
    diffuse_r_keep: tuple
    rough_range: tuple
    materials: tuple
    reasons: tuple
    #: Rung 6's rows (EnvConfig.lobe_rough; lookup "lobe" only, lobe_rows).
    lobe_rough: tuple = ()

    @property
    def needs_diffuse(self):
        return bool(self.diffuse_rough_keep) and bool(self.diffuse_r_keep)

    def config(self, base=DEFAULT):
        """The EnvConfig that bakes exactly this plan (other settings from `base`)."""
        n_spec = len(prefilter.level_roughness(base.specular_levels))
        keep = None if self.specular_keep == tuple(range(n_spec)) else self.specular_keep
        # Light-free copies (rung 5) serve only pixels that read a table row >= them.
        free = base.lights_free_rough
        if free is not None and self.materials and self.rough_range[1] <= free_pixels_above(free):
            free = None
        return dataclasses.replace(
            base,
            specular_keep=keep,
            lights_free_rough=free,
            multiple_rough=tuple(base.multiple_rough[i] for i in self.multiple_keep),
            diffuse_rough=tuple(base.diffuse_rough[i] for i in self.diffuse_rough_keep),
            diffuse_r=tuple(base.diffuse_r[i] for i in self.diffuse_r_keep),
            lobe_rough=tuple(self.lobe_rough),
        )

    def to_json(self):
        return {
            "specular_keep": list(self.specular_keep),
            "multiple_keep": list(self.multiple_keep),
            "diffuse_rough_keep": list(self.diffuse_rough_keep),
            "diffuse_r_keep": list(self.diffuse_r_keep),
            "rough_range": list(self.rough_range),
            "materials": list(self.materials),
            "reasons": list(self.reasons),
            **({"lobe_rough": list(self.lobe_rough)} if self.lobe_rough else {}),
        }

    @classmethod
    def from_json(cls, data):
        """The plan stored by the world bake (to_json), e.g. world.imageworks_ibl.plan_json."""
        return cls(
            specular_keep=tuple(int(i) for i in data["specular_keep"]),
            multiple_keep=tuple(int(i) for i in data["multiple_keep"]),
            diffuse_rough_keep=tuple(int(i) for i in data["diffuse_rough_keep"]),
            diffuse_r_keep=tuple(int(i) for i in data["diffuse_r_keep"]),
            rough_range=tuple(float(x) for x in data.get("rough_range", (0.0, 1.0))),
            materials=tuple(data.get("materials", ())),
            reasons=tuple(data.get("reasons", ())),
            lobe_rough=tuple(float(r) for r in data.get("lobe_rough", ())),
        )

    def summary(self, base=DEFAULT):
        """One line: what is baked."""
        cfg = self.config(base)
        spec = ", ".join(f"{r:.3g}" for r in _kept_rough(base, self.specular_keep))
        if self.needs_diffuse:
            diff = (
                f"diffuse {len(cfg.diffuse_rough)}x{len(cfg.diffuse_r)} "
                f"(rough {_span(cfg.diffuse_rough)}, r {_span(cfg.diffuse_r)})"
            )
        else:
            diff = "no diffuse"
        lobe = ""
        if self.lobe_rough:
            lobe = ", lobe levels at rough " + ", ".join(f"{r:g}" for r in self.lobe_rough)
        return (
            f"specular rough [{spec}], multiple {len(cfg.multiple_rough)} levels "
            f"(rough {_span(cfg.multiple_rough)}), {diff}{lobe}"
        )


def _span(values):
    return f"{min(values):.3g}..{max(values):.3g}" if values else "-"


def _kept_rough(base, keep):
    rough = prefilter.level_roughness(base.specular_levels)
    return [rough[i] for i in keep]


def _range(values):
    """(lo, hi) over values where None means the whole [0, 1]."""
    lo, hi = 1.0, 0.0
    for v in values:
        if v is None:
            return 0.0, 1.0
        lo, hi = min(lo, v), max(hi, v)
    return lo, hi


#: The node group's default rung (node_groups/imageworks_ibl.DEFAULT_LOOKUP; a test checks).
DEFAULT_LOOKUP = "lights"


#: What the plan needs from the shipped luts/lookup_mix.json, keyed by the file's (path,
#: mtime, size): the panels ask on every draw, and parsing the file takes about a millisecond.
_TABLE_FACTS = {}


def _table_facts():
    """{"widths": lookup_mix.width_range(), "residual_rough": the residual table's row
    roughnesses} of the shipped tables, parsed again only when the file changes."""
    from . import lookup_mix
    from .luts import default_lut_dir

    path = os.path.join(default_lut_dir(), lookup_mix.FILE)
    st = os.stat(path)
    key = (path, st.st_mtime_ns, st.st_size)
    if key not in _TABLE_FACTS:
        tables = lookup_mix.load(path=path)
        _TABLE_FACTS.clear()
        _TABLE_FACTS[key] = {
            "widths": lookup_mix.width_range(tables),
            "residual_rough": tuple(float(r) for r in tables["residual"]["rough"]),
        }
    return _TABLE_FACTS[key]


def free_pixels_above(free_rough):
    """Pixels of roughness above this read rung 5's light-free levels (lookup_mix)."""
    from . import lookup_mix

    rows = {"rough": _table_facts()["residual_rough"]}
    return lookup_mix.free_pixels_above(rows, free_rough)


#: Rung 6 bakes one row per roughness value the materials use, at most this many. Between
#: rows the lobe levels blend linearly in roughness, which is far from the lobe at the pixel's
#: roughness: rough 0.4 read from rows 0.3 and 0.5 measured 3.15 / 3.63% relL2 / MRE on forest
#: gold and 4.75 / 6.69% on courtyard, against 0.22 / 0.35% and 1.79 / 0.85% from a row at 0.4
#: (docs/beyond_split_sum.md "Lobe levels (rung 6)"). So a scene whose roughness is unknown (a
#: texture, a driver) or takes more values gets no rows, and its group uses rung 5.
LOBE_MAX_ROWS = 4


def lobe_rows(mats):
    """Rung 6's rows for the materials: their roughness values (rounded to 1e-3, clamped to
    env_bake.LOBE_MIN_ROUGH) when all are known and at most LOBE_MAX_ROWS, else none (the
    group falls back to rung 5: specs.group_lookup); (rows, reasons)."""
    floor = env_bake.LOBE_MIN_ROUGH
    values = [m.roughness for m in mats]
    reasons = []
    low = sorted({m.name for m in mats if m.roughness is not None and m.roughness < floor})
    if low:
        reasons.append(
            f"rung 6 reads rough < {floor:g} ({', '.join(low[:3])}) at its row {floor:g}: the "
            "Lights quality serves sharper materials"
        )
    known = sorted({round(max(v, floor), 3) for v in values if v is not None})
    if None in values or len(known) > LOBE_MAX_ROWS:
        why = "a roughness is unknown" if None in values else f"{len(known)} roughness values"
        reasons.append(
            f"rung 6 needs one lobe row per roughness ({why}; at most {LOBE_MAX_ROWS}): no "
            "lobe levels, the group uses Lights + Fitted (rung 5)"
        )
        return (), reasons
    reasons.append("rung 6: lobe levels at rough " + ", ".join(f"{r:g}" for r in known))
    return tuple(known), reasons


def lookup_widths(lookup=DEFAULT_LOOKUP):
    """(s_min, s_max): the widths, relative to the material's roughness, at which a rung reads
    the specular levels: 1 for the one-lookup rungs, the fitted tables' range for "fitted"
    and "lights" (lookup_mix: a lookup at s rough)."""
    if lookup in ("fitted", "lights"):
        return _table_facts()["widths"]
    return (1.0, 1.0)


def plan_bake(materials, base=DEFAULT, lookup=DEFAULT_LOOKUP):
    """The BakePlan for an iterable of MaterialParams (see the module docstring); `lookup` is
    the node group's rung: the fitted rungs read levels at s x rough (lookup_widths), so the
    kept specular levels cover [s_min lo, s_max hi]."""
    mats = [normalise(m) for m in materials]
    spec_nodes = prefilter.level_roughness(base.specular_levels)
    names = tuple(m.name for m in mats)
    if not mats:
        return BakePlan(
            specular_keep=tuple(range(len(spec_nodes))),
            multiple_keep=tuple(range(len(base.multiple_rough))),
            diffuse_rough_keep=tuple(range(len(base.diffuse_rough))),
            diffuse_r_keep=tuple(range(len(base.diffuse_r))),
            rough_range=(0.0, 1.0),
            materials=(),
            reasons=("no Imageworks material in the scene: full bake",),
        )
    reasons = []
    lo, hi = _range(m.roughness for m in mats)
    reasons.append(f"roughness used: {lo:.3g}..{hi:.3g}")
    s_min, s_max = lookup_widths(lookup)
    spec = bracket(spec_nodes, lo * s_min, hi * s_max)  # bracket clamps to the last level
    if (s_min, s_max) != (1.0, 1.0):
        reasons.append(f"{lookup} lookups read levels at {s_min:g}..{s_max:g} x roughness")
    mult = bracket(base.multiple_rough, lo, hi)

    diff_mats = [(m, diffuse_channels(m)) for m in mats]
    diff_mats = [(m, ch) for m, ch in diff_mats if ch]
    if not diff_mats:
        reasons.append("no material has diffuse albedo with edge tint < 1: no diffuse term")
        d_rough, d_r = (), ()
    else:
        dlo, dhi = _range(m.roughness for m, _ in diff_mats)
        r_vals = []
        for m, ch in diff_mats:
            r_vals.extend([None] if m.reflectivity is None else [m.reflectivity[c] for c in ch])
        rlo, rhi = _range(r_vals)
        d_rough = bracket(base.diffuse_rough, dlo, dhi)
        d_r = bracket(base.diffuse_r, rlo, rhi)
        who = ", ".join(m.name for m, _ in diff_mats[:4]) + (" ..." if len(diff_mats) > 4 else "")
        reasons.append(
            f"diffuse needed by {who}: rough {dlo:.3g}..{dhi:.3g}, "
            f"reflectivity {rlo:.3g}..{rhi:.3g}"
        )
    lobe = ()
    if lookup == "lobe":
        lobe, why = lobe_rows(mats)
        reasons.extend(why)
    return BakePlan(
        specular_keep=spec,
        multiple_keep=mult,
        diffuse_rough_keep=d_rough,
        diffuse_r_keep=d_r,
        rough_range=(lo, hi),
        materials=names,
        reasons=tuple(reasons),
        lobe_rough=lobe,
    )


def _names(mats):
    names = [m.name for m in mats]
    return ", ".join(names[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")


def uncovered(baked, materials, base=DEFAULT, lights=False, lookup=DEFAULT_LOOKUP):
    """What the current materials need that the bake `baked` (a BakePlan) lacks: a list of
    messages, empty when the bake covers them (then the node group's lookups are the full
    bake's). Used by the world and material panels when an artist changes a material after
    the bake: e.g. a diffuse albedo on a scene baked all-metal (no Q) renders without its
    diffuse term until the world is baked again. `lookup`: the group's rung, whose lookups read
    the specular levels at s x roughness (lookup_widths), so a material needs the levels that
    plan_bake would keep for it: a bake made before the levels above rough 1 existed, or one
    planned for smoother materials, lacks the wide levels a rough material's fitted lookups
    read (the node group would clamp them to the last kept level).

    No Imageworks material: nothing is needed (an empty list).
    """
    mats = [normalise(m) for m in materials]
    if not mats:
        return []
    need = plan_bake(mats, base)
    out = []
    spec_nodes = prefilter.level_roughness(base.specular_levels)
    lo, hi = need.rough_range
    widths = lookup_widths(lookup)
    who = [m for m in mats if not _inside(m, baked, base, widths)]
    if who:
        have = _span([spec_nodes[i] for i in baked.specular_keep])
        reads = (
            ""
            if widths == (1.0, 1.0)
            else (
                f" (the {lookup!r} rung's lookups read levels at {widths[0]:g}..{widths[1]:g} x "
                "roughness)"
            )
        )
        out.append(
            f"roughness {lo:.3g}..{hi:.3g} used ({_names(who)}), the bake covers "
            f"{have}{reads}: rebake the world"
        )
    free = base.lights_free_rough
    above = free_pixels_above(free) if free is not None else 1.0
    if lights and hi > above >= baked.rough_range[1]:
        rough_ones = [m for m in mats if _range([m.roughness])[1] > above]
        out.append(
            f"roughness {hi:.3g} used ({_names(rough_ones)}), the bake was planned for "
            f"<= {baked.rough_range[1]:.3g} and has no light-free levels for rough > "
            f"{above:g} (rung 5): rebake the world"
        )
    if lookup == "lobe":
        have = set(getattr(baked, "lobe_rough", ()))
        want, _ = lobe_rows(mats)
        if not set(want) <= have:
            baked_at = ", ".join(f"{r:g}" for r in sorted(have)) or "none"
            needed = ", ".join(f"{r:g}" for r in want)
            out.append(
                f"rung 6's lobe levels are baked at rough {baked_at}, the materials need "
                f"{needed}: rebake the world"
            )
    diff = [m for m in mats if diffuse_channels(m)]
    if diff and not baked.needs_diffuse:
        out.append(
            f"the bake has no diffuse term, but {_names(diff)} has diffuse albedo (renders "
            "without it): rebake the world"
        )
    elif diff and not (
        set(need.diffuse_rough_keep) <= set(baked.diffuse_rough_keep)
        and set(need.diffuse_r_keep) <= set(baked.diffuse_r_keep)
    ):
        out.append(
            f"the bake's diffuse grid does not cover {_names(diff)} (roughness or "
            "reflectivity): rebake the world"
        )
    return out


def _inside(m, baked, base, widths=(1.0, 1.0)):
    """Whether the specular levels material m's lookups read (at widths (s_min, s_max) x its
    roughness, as plan_bake keeps them) and the M levels of its roughness are kept in
    `baked`."""
    lo, hi = _range([m.roughness])
    spec = bracket(prefilter.level_roughness(base.specular_levels), lo * widths[0], hi * widths[1])
    mult = bracket(base.multiple_rough, lo, hi)
    return set(spec) <= set(baked.specular_keep) and set(mult) <= set(baked.multiple_keep)


def _with_q_stand_in(result):
    """`result` with a one-tile zero Q the size of one M level (what older bakes stored)."""
    h, w = np.asarray(result.multiple[0]).shape[:2]
    zero = np.zeros((h, w, 3), np.float32)
    return dataclasses.replace(result, diffuse=[[zero]], diffuse_rough=[0.0], diffuse_r=[0.0])


def has_diffuse(result):
    """Whether an EnvBake holds the diffuse term Q."""
    return bool(result.diffuse and result.diffuse[0])


def node_arrays(result, q_stand_in=False):
    """The node group's environment images for a (possibly pruned) EnvBake.

    Returns ({key: (H, W, 4) float32, row 0 = bottom}, layout, baked) from
    ``addon.core.node_images.env_images`` (its default specular sampling), so keys and layout
    are exactly what the node group's builder takes. `baked` names the computed terms;
    layout["terms"] lists the node group's terms the images provide.

    A bake without the diffuse term (no material of the scene has rho (1 - g) > 0) stores no
    env:Q: layout["diffuse"] is None, layout["diffuse_baked"] False, layout["terms"]
    ["single", "multiple"], and the node group is built without its Q branch
    (addon/blender/specs.imageworks_graph). q_stand_in=True gives the layout of earlier
    versions instead: a one-tile zero Q the size of one M level, for the full group (the
    bench's "before").
    """
    from . import node_images

    baked = [f"specular rough {r:g}" for r in result.specular_rough]
    baked += [f"M rough {r:g}" for r in result.multiple_rough]
    has_q = has_diffuse(result)
    if has_q:
        baked += [f"Q rough {a:g} r {b:g}" for a in result.diffuse_rough for b in result.diffuse_r]
        arrays, layout = node_images.env_images(result)
    else:
        # env_images always lays out a Q grid: give it the stand-in, then drop it.
        arrays, layout = node_images.env_images(_with_q_stand_in(result))
        if not q_stand_in:
            del arrays["env:Q"]
            layout["diffuse"] = None
    layout["diffuse_baked"] = has_q
    with_q = has_q or q_stand_in
    layout["terms"] = ["single", "multiple", "diffuse"] if with_q else ["single", "multiple"]
    return arrays, layout, baked
