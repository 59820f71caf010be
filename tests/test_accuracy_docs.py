"""The accuracy pages' generated text (tools/make_accuracy_docs.py) says what their rows say.

Built from the rows of the shipped pages (docs/accuracy.md, docs/accuracy_training.md) and from
small made-up rows, without measuring anything: the page's goal counts, the list of cases above
1%, the changes against an earlier page, and which sections a page without images or Blender's
own BSDFs leaves out.
"""

import os
import types

import pytest

from tools import make_accuracy_docs as docs

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TRAINING = os.path.join(ROOT, "docs", "accuracy_training.md")
HELD_OUT = os.path.join(ROOT, "docs", "accuracy.md")


def _row(hdri, material, rough, lights, **fields):
    row = {"hdri": hdri, "material": material, "rough": rough, "lights": lights}
    for f in ("plain", "dominant", "fitted", "floor"):
        row[f] = fields.get(f, lights)
    row["eevee"] = row["lights"]
    return row


def _args(tmp_path, **kw):
    out = dict(out=str(tmp_path / "page.md"), img_dir=str(tmp_path / "elsewhere"))
    out.update(kw)
    return types.SimpleNamespace(**out)


def test_a_page_parses_into_every_case_it_prints():
    code, rows = docs.page_rows(TRAINING)
    assert code.startswith("commit ")
    hdris = {r["hdri"] for r in rows}
    assert hdris == {"courtyard", "interior", "night", "studio", "sunrise"}
    assert len(rows) == len(hdris) * 4 * 5  # four materials, five roughness values
    for r in rows:
        for f in ("plain", "dominant", "fitted", "lights", "floor"):
            assert len(r[f]) == 2 and all(0.0 <= v < 10.0 for v in r[f])


def test_a_rows_file_beside_the_page_is_read_at_full_precision(tmp_path):
    page = tmp_path / "p.md"
    page.write_text("no table here\n")
    rows = [_row("forest", "gold", 0.2, (0.01049, 0.0099))]
    docs.write_rows(str(page), rows, "commit abc")
    code, back = docs.page_rows(str(page))
    assert code == "commit abc"
    assert back[0]["lights"] == [0.01049, 0.0099]  # 1.0% as printed, above 1% in fact
    os.remove(docs.rows_path(str(page)))
    with pytest.raises(ValueError, match="no 'Every case' table"):
        docs.page_rows(str(page))


def test_cases_above_the_goal_are_listed_by_hdri_and_roughness():
    rows = [
        _row("forest", "gold", 0.2, (0.012, 0.019)),
        _row("forest", "copper", 0.2, (0.011, 0.014)),
        _row("forest", "plastic", 0.2, (0.004, 0.009)),
        _row("city", "gold", 0.5, (0.02, 0.001)),
        _row("city", "gold", 0.05, (0.09, 0.02)),  # below rough 0.2: not the goal's
    ]
    text = docs.above_goal(rows, "lights")
    assert "3 cases" in text
    assert "forest at 0.2: gold and copper (1.4-1.9%)" in text
    assert "city at 0.5: gold (2.0%)" in text
    assert "plastic" not in text and "0.05" not in text
    assert docs.above_goal(rows[2:3], "lights").endswith("none.")


def test_changes_against_an_earlier_page_count_and_list_what_moved():
    old = [_row("forest", "gold", 0.2, (0.012, 0.019)), _row("city", "gold", 0.5, (0.008, 0.009))]
    new = [_row("forest", "gold", 0.2, (0.009, 0.008)), _row("city", "gold", 0.5, (0.008, 0.0095))]
    out = docs.changes(new, old, "lights", "commit old")
    assert "against the page at commit old" in out[0]
    assert "within 3% 2 -> 2, within 1% 1 -> 2 of 2" in out[0]
    assert "forest gold 0.2: 1.2 / 1.9 -> 0.9 / 0.8" in out[1]
    assert "city" not in out[1]  # moved by 0.05 points only


def test_the_training_page_is_in_sample_and_counts_with_the_held_out_page(tmp_path):
    _, rows = docs.page_rows(TRAINING)
    _, held = docs.page_rows(HELD_OUT)
    for r in rows:
        r["eevee"] = r["lights"]
    hdris = sorted({r["hdri"] for r in rows})
    train = docs.table_meta()["train_hdris"]
    assert set(hdris) <= set(train)
    args = _args(tmp_path)
    others = [(os.path.relpath(HELD_OUT, ROOT), docs.page_rows(HELD_OUT))]
    lines = docs.page_lines(
        args, hdris, (), rows, [], True, False, 1.0, None, "commit x", None, others
    )
    text = "\n".join(lines)
    assert text.startswith("# Accuracy of the Eevee probe against ground truth: the training")
    assert "**in sample**" in text and "held out (" not in text
    every = [r for r in rows + held if r["rough"] >= 0.2]
    met1 = sum(max(r["lights"]) <= 0.01 for r in every)
    assert f"within 1% in {met1}." in text
    # no Blender BSDFs measured, images drawn outside docs/img: neither section nor links
    assert "## Blender's own BSDFs" not in text and "## Gallery" not in text
    assert "](img/" not in text


def test_the_held_out_page_keeps_its_sections_and_images(tmp_path):
    _, rows = docs.page_rows(HELD_OUT)
    for r in rows:
        r["eevee"] = r["lights"]
    native = [
        {
            "hdri": "forest",
            "bsdf": "metallic gold",
            "rough": 0.2,
            "eevee": (0.1, 0.1),
            "noise": (0.01, 0.01),
        }
    ]
    args = _args(tmp_path, img_dir=str(tmp_path / "img"))
    hdris = sorted({r["hdri"] for r in rows})
    lines = docs.page_lines(
        args, hdris, ("forest",), rows, native, True, True, 1.0, None, "c", None
    )
    text = "\n".join(lines)
    assert text.startswith("# Accuracy of the Eevee probe against ground truth (issue 4)")
    assert "held out (" in text and "**in sample**" not in text
    for link in ("img/accuracy_group.png", "img/accuracy_native.png", "img/gallery_forest.png"):
        assert f"]({link})" in text
    assert "## Blender's own BSDFs" in text


def test_a_wrong_page_fails_before_anything_is_measured(tmp_path, capsys):
    """--compare-with / --with-pages are read at the start: a missing page, or one without an
    "Every case" table, is a usage error, not a traceback after an hour of renders."""
    bare = tmp_path / "bare.md"
    bare.write_text("# no table\n")
    for argv in (
        ["--compare-with", str(tmp_path / "missing.md")],
        ["--with-pages", f"{HELD_OUT},{tmp_path / 'missing.md'}"],
        ["--with-pages", str(bare)],
    ):
        with pytest.raises(SystemExit) as e:
            docs.main(["--out", str(tmp_path / "page.md"), *argv])
        assert e.value.code == 2
    err = capsys.readouterr().err
    assert "missing.md: no such page" in err and "no 'Every case' table" in err
    assert not (tmp_path / "page.md").exists()
