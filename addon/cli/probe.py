"""Render the standard probe sphere with the Imageworks node group, headless (bpy in-process).

Scene (issue 4): smooth unit sphere at the origin, orthographic camera at (0, -5, 0) looking
along +Y with Z up and ortho scale 2 (the sphere fills the frame), world = the HDRI with
Blender's default mapping, film transparent, view transform Standard, narrowest pixel filter
(Eevee filter_size 0, Cycles filter_width 0.01), linear float32 EXR output.
"""

from __future__ import annotations

NAME = "probe"
#: Material when neither --preset nor the explicit flag gives a value (a gold-like metal).
DEFAULTS = {
    "reflectivity": (0.944, 0.776, 0.373),
    "edgetint": (0.998, 0.981, 0.751),
    "albedo": (0.0, 0.0, 0.0),
    "roughness": 0.3,
}
#: env/bake.LOBE_MIN_ROUGH (kept here so that validation runs before numpy and bpy; a test
#: checks they agree).
LOBE_MIN_ROUGH = 0.15
HELP = "render the standard probe sphere with the node group (Eevee or Cycles) to an EXR"


def add_arguments(p):
    p.add_argument("--hdri", required=True, help="equirect HDRI (EXR or .hdr)")
    p.add_argument(
        "--preset",
        help="material preset (`python -m addon presets`): its reflectivity, edge tint, albedo "
        "and roughness; explicit options override it",
    )
    p.add_argument(
        "--reflectivity",
        type=float,
        nargs=3,
        default=None,
        metavar="X",
        help="Gulbrandsen reflectivity r per channel (default: a gold-like 0.944 0.776 0.373)",
    )
    p.add_argument(
        "--edgetint",
        type=float,
        nargs=3,
        default=None,
        metavar="X",
        help="Gulbrandsen edge tint g per channel (default 0.998 0.981 0.751)",
    )
    p.add_argument(
        "--albedo",
        type=float,
        nargs=3,
        default=None,
        metavar="X",
        help="diffuse albedo (base colour) per channel (default 0 0 0)",
    )
    p.add_argument("--roughness", type=float, default=None, help="roughness (default 0.3)")
    p.add_argument(
        "--lookup",
        choices=("lobe", "lights", "fitted", "dominant", "reflection"),
        default=None,
        help="issue 4's quality ladder, how the single-scatter term reads the environment: "
        "lobe levels, the environment prefiltered with the exact lobe per view angle and "
        "orientation, baked at --roughness (rung 6, the most accurate, slower to bake), "
        "extracted lights shaded with the exact BRDF plus six fitted lookups of the residual "
        "(rung 5, the default), six fitted lookups (rung 4), the dominant direction (rung 2), "
        "the mirror direction R (rung 1, the talk); measured: docs/accuracy.md, "
        "docs/beyond_split_sum.md",
    )
    p.add_argument("--size", type=int, default=64, help="image width and height in pixels")
    p.add_argument("--engine", choices=("eevee", "cycles"), default="eevee")
    p.add_argument("--variant", choices=("improved", "conventional"), default="improved")
    p.add_argument("--samples", type=int, default=1, help="Eevee TAA / Cycles samples (1)")
    p.add_argument("--out", required=True, help="output EXR path")


def resolve_material(args):
    """Fill reflectivity, edge tint, albedo and roughness: explicit option > preset > default."""
    preset = None
    if args.preset is not None:
        from ..presets import load_presets

        presets = load_presets()
        if args.preset not in presets:
            raise ValueError(f"unknown preset {args.preset!r}; known: {', '.join(sorted(presets))}")
        preset = presets[args.preset]
    for name, default in DEFAULTS.items():
        if getattr(args, name) is None:
            value = getattr(preset, name) if preset is not None else default
            setattr(args, name, tuple(value) if isinstance(value, (tuple, list)) else value)
    return args


def validate(args):
    """Clear errors for bad arguments, before bpy is imported."""
    import os

    resolve_material(args)
    if not os.path.isfile(args.hdri):
        raise FileNotFoundError(f"HDRI not found: {args.hdri}")
    for name in ("reflectivity", "edgetint", "albedo"):
        vals = getattr(args, name)
        if any(not (0.0 <= v <= 1.0) for v in vals):
            raise ValueError(f"--{name} values must lie in [0, 1], got {list(vals)}")
    if not 0.0 <= args.roughness <= 1.0:
        raise ValueError(f"--roughness must lie in [0, 1], got {args.roughness}")
    if args.lookup == "lobe" and args.roughness < LOBE_MIN_ROUGH:
        raise ValueError(
            f"--lookup lobe needs --roughness >= {LOBE_MIN_ROUGH} (its lobe levels would be "
            f"coarser than the lobe), got {args.roughness}; use --lookup lights"
        )
    if args.size < 1 or args.size > 8192:
        raise ValueError(f"--size must be between 1 and 8192 pixels, got {args.size}")
    if args.samples < 1:
        raise ValueError(f"--samples must be at least 1, got {args.samples}")
    if not args.out.lower().endswith(".exr"):
        raise ValueError(f"--out must name an .exr file, got {args.out}")


def run(args):
    validate(args)
    from ..blender import probe

    return probe.run_cli(args)
