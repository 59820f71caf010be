"""Generate docs/accuracy.md and docs/img/accuracy_*.png from `bench accuracy`'s measurements.

    nice .venv/bin/python tools/make_accuracy_docs.py [--hdris forest,city,sunset]
                                                      [--native-hdris forest]

Runs addon/cli/_bench_accuracy.measure (Eevee node-group probe vs the exact model, split-sum
floor, Blender's Metallic/Principled BSDFs Eevee vs Cycles), checks the reference's zonal
resolution on each HDRI (zonal_check), draws a few Eevee / reference / error images
(tone-mapped for viewing only: radiance / 99th percentile of the reference, clipped, sRGB), and
writes the Markdown with the command that produced it, and the rows at full precision beside it
(<page>.rows.json). matplotlib is used here only (tools/ is not part of the extension).

Everything the page says is generated: which of its HDRIs the fitted tables saw (from
luts/lookup_mix.json's train_hdris), the goal counts per rung and the default rung's cases above
1%; --compare-with PAGE (an earlier page, read before --out is written) adds the default rung's
changes against it, --with-pages PAGES the goal counts over those pages' cases too. A page with
no Blender BSDFs measured (--native-hdris "") has no section for them and no gallery; images
are linked only when drawn into the img/ folder beside the page. The training page:

    nice .venv/bin/python tools/make_accuracy_docs.py --hdris \
        courtyard,interior,night,studio,sunrise --native-hdris "" \
        --out docs/accuracy_training.md --img-dir /tmp/img_b \
        --compare-with docs/accuracy_training.md --with-pages docs/accuracy.md
"""

from __future__ import annotations

import argparse
import os
import re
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
    turns = [t for t in table_meta().get("train_turns_deg", [0.0]) if t]
    if not turns:
        return ""
    return f" (each also turned about +Z by {_names(f'{t:g}' for t in turns)} degrees)"


def table_meta():
    """The shipped lookup table's metadata (luts/lookup_mix.json without its tables)."""
    import json

    from addon.core import lookup_mix
    from addon.core.luts import default_lut_dir

    with open(os.path.join(default_lut_dir(), lookup_mix.FILE)) as f:
        meta = json.load(f)
    meta.pop("tables", None)
    return meta


def _names(items):
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def sample_note(hdris, train):
    """Which of the page's HDRIs the fitted tables saw (in sample) and which they did not (held
    out), as a sentence."""
    seen = [h for h in hdris if h in train]
    unseen = [h for h in hdris if h not in train]
    out = []
    if unseen:
        verb = "is" if len(unseen) == 1 else "are"
        out.append(f"{_names(unseen)} here {verb} held out")
    if seen:
        verb = "is" if len(seen) == 1 else "are"
        out.append(
            f"{_names(seen)} here {verb} **in sample**: rungs 4 and 5's figures on them "
            "are not a test of the fit"
        )
    return "; ".join(out) + " (`tools/fit_lookup_mix.py`)."


def rows_path(page):
    """The JSON file beside a page that holds its rows at full precision (page_rows)."""
    return os.path.splitext(page)[0] + ".rows.json"


def write_rows(page, rows, code):
    import json

    keep = ("hdri", "material", "rough", "floor") + tuple(f for f, *_ in _rungs())
    with open(rows_path(page), "w") as f:
        json.dump(
            {"code": code, "rows": [{k: r[k] for k in keep if k in r} for r in rows]}, f, indent=0
        )
        f.write("\n")


def _rungs():
    from addon.cli._bench_accuracy import RUNGS

    return RUNGS


def page_rows(page):
    """(code, rows) of an earlier page: from its rows file (write_rows) when there is one, else
    parsed from its "Every case" table (figures rounded to 0.1 points as printed; code None when
    the page names none)."""
    import json

    if os.path.exists(rows_path(page)):
        with open(rows_path(page)) as f:
            d = json.load(f)
        return d["code"], d["rows"]
    text = open(page).read()
    m = re.search(r"^Code: (.*?)\.$", text, re.M)
    head = re.search(r"^\| HDRI \| material \| rough \| (.*) \|$", text, re.M)
    if head is None:
        raise ValueError(f"{page}: no 'Every case' table")
    titles = [c.strip() for c in head.group(1).split("|")]
    by_title = {f"Eevee, {h}": f for f, _, h in _rungs()}
    by_title["split-sum floor (exact, along R)"] = "floor"
    fields = [by_title.get(t) for t in titles]
    rows = []
    for line in text[head.end() :].splitlines()[2:]:
        if not line.startswith("| "):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        row = {"hdri": cells[0], "material": cells[1], "rough": float(cells[2])}
        for field, cell in zip(fields, cells[3:], strict=True):
            if field:
                row[field] = tuple(float(v) / 100 for v in cell.split("/"))
        rows.append(row)
    return (m.group(1) if m else None), rows


def _key(r):
    return (r["hdri"], r["material"], round(float(r["rough"]), 4))


def above_goal(rows, field, goal=0.01):
    """Generated bullet: the cases of rows (rough >= 0.2) whose larger figure in `field` exceeds
    `goal`, grouped by HDRI and roughness."""
    out = {}
    for r in rows:
        if r["rough"] >= 0.2 and max(r[field]) > goal:
            out.setdefault((r["hdri"], r["rough"]), []).append(r)
    parts = []
    for (hdri, rough), sel in out.items():
        lo = min(max(r[field]) for r in sel)
        hi = max(max(r[field]) for r in sel)
        span = (
            f"{100 * lo:.1f}%"
            if round(100 * lo, 1) == round(100 * hi, 1)
            else (f"{100 * lo:.1f}-{100 * hi:.1f}%")
        )
        mats = _names([r["material"] for r in sel])
        parts.append(f"{hdri} at {rough:g}: {mats} ({span})")
    n = sum(len(v) for v in out.values())
    if not n:
        return f"- Above {100 * goal:g}% (the larger figure): none."
    return f"- Above {100 * goal:g}% (the larger figure, {n} cases): " + "; ".join(parts) + "."


def changes(rows, old_rows, field, old_code, min_points=0.15):
    """Generated bullets: the cases of `field` whose figures moved by more than min_points
    (percentage points) against an earlier page's rows, and the counts within 3% and 1%."""
    old = {_key(r): r for r in old_rows if field in r}
    moved = []
    for r in rows:
        o = old.get(_key(r))
        if o is None:
            continue
        a, b = 100 * np.asarray(o[field]), 100 * np.asarray(r[field])
        if np.max(np.abs(a - b)) > min_points:
            moved.append(
                f"{r['hdri']} {r['material']} {r['rough']:g}: {a[0]:.1f} / {a[1]:.1f} -> "
                f"{b[0]:.1f} / {b[1]:.1f}"
            )
    both = [r for r in rows if _key(r) in old and r["rough"] >= 0.2]

    def count(rs, goal):
        return sum(max(r[field]) <= goal for r in rs)

    olds = [old[_key(r)] for r in both]
    since = f" (against the page at {old_code})" if old_code else ""
    out = [
        f"- The default rung{since}, rough >= 0.2: within 3% {count(olds, 0.03)} -> "
        f"{count(both, 0.03)}, within 1% {count(olds, 0.01)} -> {count(both, 0.01)} of {len(both)}."
    ]
    if moved:
        out.append(
            f"- Moved by more than {min_points:g} points (relL2 / MRE, %): "
            + "; ".join(moved)
            + "."
        )
    else:
        out.append(f"- No figure moved by more than {min_points:g} points.")
    return out


def with_other_pages(rows, pages, field):
    """Generated bullet: the counts within 3% and 1% over this page's rows and other pages'
    (pages: [(name, rows)], as read_pages returns them)."""
    every = [r for r in rows if r["rough"] >= 0.2]
    for _, other in pages:
        every += [r for r in other if r["rough"] >= 0.2 and field in r]
    names = [name for name, _ in pages]
    met3 = sum(max(r[field]) <= 0.03 for r in every)
    met1 = sum(max(r[field]) <= 0.01 for r in every)
    hdris = sorted({r["hdri"] for r in every})
    return (
        f"- With {_names(names)}, over {len(hdris)} HDRIs at rough >= 0.2: within 3% in "
        f"{met3} of {len(every)} cases, within 1% in {met1}."
    )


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
        from addon.cli._bench_accuracy import default_field

        head = next(h for f, _, h in RUNGS if f == default_field())
        out.append(f"- The default, {head}, by case:")
        out.append("  " + above_goal(sel, default_field()))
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


def read_pages(ap, paths):
    """[(name relative to the repository, (code, rows))] of the pages at `paths` (page_rows),
    read once, before anything is measured: a missing page, or one without a table, is a usage
    error of `ap` rather than a traceback after the renders."""
    out = []
    for path in filter(None, (p.strip() for p in paths)):
        path = os.path.abspath(path)
        if not os.path.isfile(path):
            ap.error(f"{path}: no such page")
        try:
            out.append((os.path.relpath(path, ROOT), page_rows(path)))
        except ValueError as e:
            ap.error(str(e))
    return out


def page_lines(
    args,
    hdris,
    native,
    group_rows,
    native_rows,
    g_img,
    n_img,
    seconds,
    zonal,
    code,
    old_page,
    other_pages=(),
):
    """The page's Markdown lines from the measured rows (main; tests/test_accuracy_docs.py
    builds one from a page's rows). g_img / n_img: whether the images were drawn. old_page:
    (name, (code, rows)) of --compare-with or None; other_pages: [(name, (code, rows))] of
    --with-pages (read_pages)."""
    from addon.cli import _bench_accuracy as acc

    cmd = "nice .venv/bin/python tools/make_accuracy_docs.py"
    native_arg = ",".join(native) or '""'
    cmd += f" --hdris {','.join(hdris)} --native-hdris {native_arg}"
    if os.path.abspath(args.out) != os.path.join(ROOT, "docs", "accuracy.md"):
        cmd += f" --out {os.path.relpath(args.out, ROOT)}"
    if os.path.abspath(args.img_dir) != os.path.join(ROOT, "docs", "img"):
        cmd += f" --img-dir {args.img_dir}"
    if old_page is not None:
        cmd += f" --compare-with {old_page[0]}"
    if other_pages:
        cmd += f" --with-pages {','.join(name for name, _ in other_pages)}"
    meta = table_meta()
    train = meta.get("train_hdris", [])
    in_sample = [h for h in hdris if h in train]
    title = "# Accuracy of the Eevee probe against ground truth"
    if in_sample and len(in_sample) == len(hdris):
        title += ": the training HDRIs"
    lines = [
        title + " (issue 4)",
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
        f"on {_names(train)} only{turns_note()}: {sample_note(hdris, train)}",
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
    from addon.cli._bench_accuracy import default_field

    if old_page is not None or other_pages:
        lines += ["### Against other pages (generated)", ""]
        if old_page is not None:
            old_code, old_rows = old_page[1]
            lines += changes(group_rows, old_rows, default_field(), old_code)
        if other_pages:
            rows_of = [(name, rows) for name, (_, rows) in other_pages]
            lines.append(with_other_pages(group_rows, rows_of, default_field()))
        lines.append("")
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
    ]
    # images only where the page can link them: drawn into docs/img, which the page sits beside
    linked = os.path.abspath(args.img_dir) == os.path.join(
        os.path.dirname(os.path.abspath(args.out)), "img"
    )
    if g_img and linked:
        lines += [
            "![Eevee / exact / floor / error](img/accuracy_group.png)",
            "",
            "Images: tone-mapped for viewing only (radiance / 99th percentile of the reference,",
            "clipped, sRGB); the error map is the per-pixel relative error of the Eevee probe.",
            "",
        ]
    if native_rows:
        lines += [
            "## Blender's own BSDFs: Eevee against Cycles",
            "",
            f"Probe {acc.NATIVE_SIZE} px. Metallic BSDF: physical conductor with the preset's n, k",
            "(650/550/450 nm), multiscatter GGX (Blender's default); Principled BSDF: dielectric,",
            "IOR 1.5, base colour (0.8, 0.3, 0.2). Eevee at its default "
            f"{acc.EEVEE_DEFAULT_SAMPLES} TAA samples; Cycles",
            f"CPU, SVM, {acc.CYCLES_SAMPLES} samples, no adaptive sampling, no denoising, 0.01 px",
            "box filter (point-sampled pixels like the probe's). The Cycles render is the",
            "reference, so its Monte Carlo noise is part of these figures; the last column",
            "compares two Cycles renders with different seeds (about sqrt(2) times the noise of",
            "one). Issue 4 quotes, from its author's measurement at 48 px, 6-19% rel L2 for the",
            "Metallic BSDF at rough 0.2-0.5 and 22% for a Principled dielectric at rough 0.6 (HDRI",
            "not stated).",
            "",
            acc.native_table(native_rows),
            "",
        ]
        if n_img and linked:
            lines += ["![Eevee / Cycles / error](img/accuracy_native.png)", ""]
        lines += [
            "## Gallery",
            "",
            "Every preset (rows, in `materials.json` order; legend in",
            "`img/gallery_forest.txt`) over roughness 0, 0.2, ..., 1 (columns), forest.exr, 48 px",
            "tiles, one Eevee frame: `.venv/bin/python -m addon gallery --hdri <bpy datafiles>/"
            "studiolights/world/forest.exr --out docs/img/gallery_forest.png`.",
            "",
            "![gallery](img/gallery_forest.png)",
            "",
        ]
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hdris", default="forest,city,sunset")
    ap.add_argument("--native-hdris", default="forest")
    ap.add_argument("--out", default=os.path.join(ROOT, "docs", "accuracy.md"))
    ap.add_argument("--img-dir", default=os.path.join(ROOT, "docs", "img"))
    ap.add_argument("--no-zonal-check", action="store_true")
    ap.add_argument(
        "--compare-with",
        default=None,
        help="an earlier page (read before --out is written): the default rung's changes",
    )
    ap.add_argument(
        "--with-pages",
        default="",
        help="other pages (comma-separated) whose cases the goal counts include",
    )
    args = ap.parse_args(argv)
    compared = read_pages(ap, [args.compare_with or ""])
    old_page = compared[0] if compared else None
    other_pages = read_pages(ap, args.with_pages.split(","))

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

    lines = page_lines(
        args,
        hdris,
        native,
        group_rows,
        native_rows,
        bool(g_img),
        bool(n_img),
        seconds,
        zonal,
        code,
        old_page,
        other_pages,
    )
    write_rows(args.out, group_rows, code)
    with open(args.out, "w") as f:
        f.write("\n".join(lines))
    print(f"wrote {args.out} ({seconds:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
