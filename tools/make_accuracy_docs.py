"""Generate docs/accuracy.md and docs/img/accuracy_*.png from `bench accuracy`'s measurements.

    nice .venv/bin/python tools/make_accuracy_docs.py [--hdris forest,city,sunset]
                                                      [--native-hdris forest]

Runs addon/cli/_bench_accuracy.measure (Eevee node-group probe vs the exact model, split-sum
floor, Blender's Metallic/Principled BSDFs Eevee vs Cycles), checks the reference's zonal
resolution on each HDRI (zonal_check), draws a few Eevee / reference / error images
(tone-mapped for viewing only: radiance / 99th percentile of the reference, clipped, sRGB), and
writes the Markdown with the command that produced it. matplotlib is used here only (tools/ is
not part of the extension).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

KEEP_GROUP = (
    ("forest", "gold", 0.2),
    ("forest", "copper", 0.5),
    ("forest", "plastic", 0.8),
    ("forest", "semiconductor", 0.05),
)
KEEP_NATIVE = (("forest", "metallic gold", 0.2), ("forest", "principled plastic", 0.6))


def turns_note():
    """The shipped table's training turns besides 0 (lookup_mix.json's train_turns_deg) as a
    parenthesis: " (each also turned about +Z by 60, 180 and 300 degrees)"; "" for a table
    fitted at turn 0 only."""
    import json

    from addon.core import lookup_mix
    from addon.core.luts import default_lut_dir

    with open(os.path.join(default_lut_dir(), lookup_mix.FILE)) as f:
        turns = [t for t in json.load(f).get("train_turns_deg", [0.0]) if t]
    if not turns:
        return ""
    words = [f"{t:g}" for t in turns]
    text = words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]
    return f" (each also turned about +Z by {text} degrees)"


def tone(x, scale):
    from addon.cli.gallery import to_srgb8

    return to_srgb8(np.asarray(x) / scale)


def draw_group(images, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from addon.core import probe_reference as ref

    n = len(images)
    fig, axes = plt.subplots(n, 4, figsize=(8.4, 2.2 * n), squeeze=False)
    for row, ((hdri, mat, rough), (eevee, exact, floor)) in zip(axes, images.items(), strict=True):
        scale = max(float(np.percentile(exact[exact > 0], 99)), 1e-6)
        err = np.abs(eevee - exact).mean(-1) / (np.abs(exact).mean(-1) + 1e-3 * exact.mean())
        err[exact.max(-1) <= 0] = np.nan
        rl2, mre = ref.metrics(eevee, exact)
        panels = (
            (tone(eevee, scale), f"Eevee group {mat} r={rough}"),
            (tone(exact, scale), f"exact model ({hdri})"),
            (tone(floor, scale), "split-sum floor"),
        )
        for ax, (img, title) in zip(row, panels, strict=False):
            ax.imshow(img, interpolation="nearest")
            ax.set_title(title, fontsize=7)
        im = row[3].imshow(err, cmap="magma", vmin=0, vmax=0.3, interpolation="nearest")
        row[3].set_title(
            f"|Eevee-exact|/exact: relL2 {100 * rl2:.1f}%, MRE {100 * mre:.1f}%", fontsize=7
        )
        fig.colorbar(im, ax=row[3], fraction=0.046)
        for ax in row:
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_native(images, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from addon.core import probe_reference as ref

    n = len(images)
    fig, axes = plt.subplots(n, 3, figsize=(6.4, 2.2 * n), squeeze=False)
    for row, ((hdri, bsdf, rough), (eevee, cycles)) in zip(axes, images.items(), strict=True):
        scale = max(float(np.percentile(cycles[cycles > 0], 99)), 1e-6)
        err = np.abs(eevee - cycles).mean(-1) / (np.abs(cycles).mean(-1) + 1e-3 * cycles.mean())
        err[cycles.max(-1) <= 0] = np.nan
        rl2, mre = ref.metrics(eevee, cycles)
        row[0].imshow(tone(eevee, scale), interpolation="nearest")
        row[0].set_title(f"Eevee {bsdf} r={rough}", fontsize=7)
        row[1].imshow(tone(cycles, scale), interpolation="nearest")
        row[1].set_title(f"Cycles ({hdri})", fontsize=7)
        im = row[2].imshow(err, cmap="magma", vmin=0, vmax=0.3, interpolation="nearest")
        row[2].set_title(f"relL2 {100 * rl2:.1f}%, MRE {100 * mre:.1f}%", fontsize=7)
        fig.colorbar(im, ax=row[2], fraction=0.046)
        for ax in row:
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def default_lookup():
    from node_groups import imageworks_ibl

    return imageworks_ibl.DEFAULT_LOOKUP


def code_state():
    """ "commit <HEAD>", plus a note when addon/ or node_groups/ hold uncommitted changes: the
    code a page measures. Read before measuring, since a commit made during an hour's run is
    not the code that was measured."""
    import subprocess

    def git(*a):
        return subprocess.run(["git", *a], cwd=ROOT, capture_output=True, text=True).stdout.strip()

    commit = git("rev-parse", "--short", "HEAD")
    dirty = git("status", "--porcelain", "--untracked-files=no", "addon", "node_groups")
    return f"commit {commit}" + (
        " with uncommitted changes in addon/ or node_groups/" if dirty else ""
    )


def worst(rows, field):
    """The case of rows whose larger figure in `field` is largest, as a phrase."""
    r = max(rows, key=lambda r: max(r[field]))
    return f"{r['material']} rough {r['rough']:.2f} on {r['hdri']} ({_pct(r[field])})"


def rung_findings(rows, rungs, scope=""):
    """One generated sentence per rung of `rungs` (_bench_accuracy.RUNGS entries): the cases of
    rows with both figures at most 3% and at most 1% (issue 4's goals), and the worst one."""
    out = []
    for field, _, head in rungs:
        met3 = [r for r in rows if max(r[field]) <= 0.03]
        met1 = [r for r in rows if max(r[field]) <= 0.01]
        out.append(
            f"- {head}: both figures at most 3%{scope} in {len(met3)} of "
            f"{len(rows)} cases, at most 1% in {len(met1)}; worst {worst(rows, field)}."
        )
    return out


def findings(group_rows, native_rows):
    """Generated sentences: issue 4's goal (default at most 3% on both figures, rough >= 0.2)."""
    sel = [r for r in group_rows if r["rough"] >= 0.2]
    out = ["### Findings (generated from the tables below)", ""]
    if sel:
        from addon.cli._bench_accuracy import RUNGS

        met_floor = [r for r in sel if max(r["floor"]) <= 0.03]
        out += rung_findings(sel, RUNGS, " for rough >= 0.2")
        out.append(
            f"- The split-sum floor (exact, along R) meets 3% in {len(met_floor)} of {len(sel)} "
            f"cases (worst {worst(sel, 'floor')}): a case it misses is out of reach of any "
            "implementation of the talk's lookup along R; rungs 2, 4 and 5 can go below it."
        )
    if native_rows:
        out.append(
            f"- Blender's own BSDFs, Eevee against Cycles: worst {worst_native(native_rows)}."
        )
    return out + [""]


def worst_native(rows):
    r = max(rows, key=lambda r: max(r["eevee"]))
    return f"{r['bsdf']} rough {r['rough']:.2f} on {r['hdri']} ({_pct(r['eevee'])})"


def _pct(pair):
    return f"{100 * pair[0]:.1f}% / {100 * pair[1]:.1f}%"


#: The zonal check compares the reference's zonal sums with ones this many times finer.
ZONAL_CHECK_FACTOR = 4


def zonal_check(hdris, progress):
    """Per HDRI, (rel_l2, mre) of the reference (zonal_height acc.ZONAL_HEIGHT) against one with
    ZONAL_CHECK_FACTOR x that height, for the plastic at rough 0.5 (its diffuse sees the whole
    sphere) and gold at rough 1.0 (its multiple scattering): the larger of the two each. A check
    on forest alone (0.11%) missed sunrise, whose horizon sun the plain downsampling moved by
    1.1% (probe_reference.zonal_sources)."""
    from addon.cli import _bench_accuracy as acc
    from addon.core import probe_reference as ref

    out = {}
    mats = acc.materials()
    for name in hdris:
        env, _ = acc.env_of(os.path.join(acc.world_dir(), f"{name}.exr"))
        worst = np.zeros(2)
        for mat, rough in (("plastic", 0.5), ("gold", 1.0)):
            r, g, rho = mats[mat]
            a, _ = ref.render_exact(env, acc.SIZE, rough, r, g, rho, zonal_height=acc.ZONAL_HEIGHT)
            fine = ZONAL_CHECK_FACTOR * acc.ZONAL_HEIGHT
            b, _ = ref.render_exact(env, acc.SIZE, rough, r, g, rho, zonal_height=fine)
            worst = np.maximum(worst, ref.metrics(a, b))
        out[name] = worst
        progress(f"zonal check {name}: {100 * worst[0]:.3f}% / {100 * worst[1]:.3f}%")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdris", default="forest,city,sunset")
    ap.add_argument("--native-hdris", default="forest")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "accuracy.md"))
    ap.add_argument("--img-dir", default=os.path.join(ROOT, "docs", "img"))
    ap.add_argument("--no-zonal-check", action="store_true")
    args = ap.parse_args(argv)

    from addon.cli import _bench_accuracy as acc
    from addon.cli import progress

    os.chdir(ROOT)  # the reference cache lives in build/accuracy_cache
    hdris = [h.strip() for h in args.hdris.split(",") if h.strip()]
    native = tuple(h.strip() for h in args.native_hdris.split(",") if h.strip())
    code = code_state()
    t0 = time.perf_counter()
    group_rows, native_rows, images = acc.measure(
        hdris, acc.ROUGH, native=native, progress=progress, keep=KEEP_GROUP + KEEP_NATIVE
    )
    seconds = time.perf_counter() - t0
    zonal = None if args.no_zonal_check else zonal_check(hdris, progress)

    os.makedirs(args.img_dir, exist_ok=True)
    g_img = {k: v for k, v in images.items() if len(v) == 3}
    n_img = {k: v for k, v in images.items() if len(v) == 2}
    if g_img:
        draw_group(g_img, os.path.join(args.img_dir, "accuracy_group.png"))
    if n_img:
        draw_native(n_img, os.path.join(args.img_dir, "accuracy_native.png"))

    cmd = "nice .venv/bin/python tools/make_accuracy_docs.py"
    cmd += f" --hdris {','.join(hdris)} --native-hdris {','.join(native)}"
    lines = [
        "# Accuracy of the Eevee probe against ground truth (issue 4)",
        "",
        f"Generated by `{cmd}` ({seconds:.0f} s on the 2-core dev machine, bpy 5.0.1, Eevee on",
        f"llvmpipe; {acc.CACHE_STATS['hit']} of {acc.CACHE_STATS['hit'] + acc.CACHE_STATS['miss']}"
        " reference images came from the cache build/accuracy_cache/, Cycles renders too when",
        "cached). The same figures print with",
        "`.venv/bin/python -m addon bench accuracy`",
        "(forest, city, sunset; `--quick`: forest, gold and plastic, rough 0.2 and 1.0).",
        f"Code: {code}.",
        "",
        "Figures over the probe sphere's pixels without the outermost ring (issue 4):",
        "rel L2 = ||a - b|| / ||b|| and MRE = mean |a - b| / (|b| + 1e-3 mean b), in percent.",
        "",
        "## Imageworks node group (Eevee) against the exact model",
        "",
        f"Probe {acc.SIZE} px, 1 TAA sample, variant improved, environment bake at its defaults",
        "(`addon/core/env/bake.py`). Reference: `addon/core/probe_reference.render_exact`",
        "(the exact model: single scattering by visible-normal quadrature plus hot-texel",
        "quadrature, multiple",
        "scattering and diffuse by exact texel sums at zonal height "
        f"{acc.ZONAL_HEIGHT} plus the hot texels' excess at full resolution,",
        "`probe_reference.zonal_sources`). The",
        "split-sum floor is the talk's method with exact ingredients (Karis prefilter at the",
        "pixel's R with n = v = R, times the exact E_F, plus the reference's own multiple and",
        "diffuse terms): what any table-based implementation of the method leaves at best with",
        "the lookup along R. Eevee columns, one per rung of issue 4's quality ladder",
        "(`node_groups/imageworks_ibl.LOOKUPS`; `probe --lookup`): rung 1 (`reflection`, the",
        "talk), rung 2 (`dominant`), rung 4 (`fitted`: six lookups per table row fitted",
        "offline, `addon/core/lookup_mix.py`) and rung 5 (`lights`: up to 4 bright regions",
        "extracted by the bake, the strongest wide ones split into sub-lights and wide ones",
        "with a dim halo into core and halo (`addon/core/env/halos.py`; 8 lights at most),",
        "shaded with the exact BRDF, each gated by roughness, plus the residual's",
        "fitted lookups; docs/beyond_split_sum.md); the default",
        f'is `DEFAULT_LOOKUP = "{default_lookup()}"`. Rung 1 minus the floor is the',
        "implementation's own error (tables, texture precision, the bake's resolution). The",
        "fitted tables were fitted",
        f"on courtyard, interior, night, studio and sunrise only{turns_note()}: forest, city",
        "and sunset here",
        "are held out (`tools/fit_lookup_mix.py`).",
        "",
        "Materials: gold and copper are the presets (`addon/presets/materials.json`), plastic is",
        "r 0.04, g 0, albedo (0.8, 0.3, 0.2), semiconductor is the talk's r 0.5, g 1, albedo 1.",
        "",
    ]
    if zonal is not None:
        worst = max(zonal, key=lambda k: zonal[k][0] + zonal[k][1])
        lines += [
            f"Reference resolution check (plastic at rough 0.5 and gold at 1.0 on each HDRI):"
            f" zonal height {acc.ZONAL_HEIGHT} against {ZONAL_CHECK_FACTOR * acc.ZONAL_HEIGHT}"
            f" differs by at most rel L2 {100 * zonal[worst][0]:.3f}%, MRE"
            f" {100 * zonal[worst][1]:.3f}% ({worst}); "
            + ", ".join(f"{k} {100 * v[0]:.3f} / {100 * v[1]:.3f}%" for k, v in zonal.items())
            + ".",
            "",
        ]
    lines += findings(group_rows, native_rows)
    lines += [
        "### Summary over the HDRIs",
        "",
        "Each cell: median rel L2 / median MRE over the HDRIs (in brackets the largest figure).",
        "",
        acc.summary_table(group_rows),
        "",
        "### Every case",
        "",
        acc.group_table(group_rows),
        "",
        "![Eevee / exact / floor / error](img/accuracy_group.png)",
        "",
        "Images: tone-mapped for viewing only (radiance / 99th percentile of the reference,",
        "clipped, sRGB); the error map is the per-pixel relative error of the Eevee probe.",
        "",
        "## Blender's own BSDFs: Eevee against Cycles",
        "",
        f"Probe {acc.NATIVE_SIZE} px. Metallic BSDF: physical conductor with the preset's n, k",
        "(650/550/450 nm), multiscatter GGX (Blender's default); Principled BSDF: dielectric,",
        "IOR 1.5, base colour (0.8, 0.3, 0.2). Eevee at its default "
        f"{acc.EEVEE_DEFAULT_SAMPLES} TAA samples; Cycles",
        f"CPU, SVM, {acc.CYCLES_SAMPLES} samples, no adaptive sampling, no denoising, 0.01 px box",
        "filter (point-sampled pixels like the probe's). The Cycles render is the reference, so",
        "its Monte Carlo noise is part of these figures; the last column compares two Cycles",
        "renders with different seeds (about sqrt(2) times the noise of one). Issue 4 quotes,",
        "from its author's measurement at 48 px, 6-19% rel L2 for the Metallic BSDF at rough",
        "0.2-0.5 and 22% for a Principled dielectric at rough 0.6 (HDRI not stated).",
        "",
        acc.native_table(native_rows),
        "",
        "![Eevee / Cycles / error](img/accuracy_native.png)",
        "",
        "## Gallery",
        "",
        "Every preset (rows, in `materials.json` order; legend in `img/gallery_forest.txt`) over",
        "roughness 0, 0.2, ..., 1 (columns), forest.exr, 48 px tiles, one Eevee frame:",
        "`.venv/bin/python -m addon gallery --hdri <bpy datafiles>/studiolights/world/forest.exr"
        " --out docs/img/gallery_forest.png`.",
        "",
        "![gallery](img/gallery_forest.png)",
        "",
    ]
    with open(args.out, "w") as f:
        f.write("\n".join(lines))
    print(f"wrote {args.out} ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
