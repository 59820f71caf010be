"""docs/accuracy_lobe.md's generated text (tools/lobe_accuracy.py) says what its rows say.

From small made-up rows and from the shipped page's rows file, without measuring anything.
"""

import json
import os
import types

from tools import lobe_accuracy as page

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHIPPED = os.path.join(ROOT, "docs", "accuracy_lobe.md")


def _row(hdri, material, rough, lights, lobe):
    return {"hdri": hdri, "material": material, "rough": rough, "lights": lights, "lobe": lobe}


ROWS = [
    _row("forest", "gold", 0.2, (0.019, 0.012), (0.007, 0.005)),
    _row("forest", "gold", 0.5, (0.004, 0.006), (0.0125, 0.004)),
    _row("night", "copper", 0.2, (0.008, 0.009), (0.006, 0.003)),
    _row("night", "copper", 1.0, (0.002, 0.002), (0.035, 0.001)),
]


def test_goal_counts_are_per_rung_and_per_roughness():
    lines = page.findings(ROWS)
    assert lines[0].startswith("- rung 5 (lights, default): within 1% on both figures in 3 of 4")
    assert "(0.2: 1, 0.5: 1, 0.8: 0, 1: 1), within 3% in 4" in lines[0]
    assert lines[1].startswith("- rung 6 (lobe levels): within 1% on both figures in 2 of 4")
    assert "within 3% in 3; worst night copper rough 1 (3.50 / 0.10%)" in lines[1]


def test_rung_6_cases_above_one_percent_are_listed_with_their_figures():
    above = page.findings(ROWS)[2]
    assert above.startswith("- Rung 6 above 1% (2 cases):")
    assert "forest gold 0.5 (1.25 / 0.40)" in above
    assert "night copper 1 (3.50 / 0.10)" in above
    assert "forest gold 0.2" not in above


def test_gain_and_loss_compare_the_larger_figures():
    last = page.findings(ROWS)[3]
    assert "below rung 5's in 2 of 4 cases" in last
    assert "-1.20 (forest gold 0.2)" in last  # 1.9 -> 0.7
    assert "+3.30 (night copper 1)" in last  # 0.2 -> 3.5


def test_the_page_bolds_what_is_above_one_percent():
    args = types.SimpleNamespace(hdris_given=False, materials="")
    text = "\n".join(page.page(args, ROWS, 12.0, "commit abc"))
    assert "| forest | gold | 0.2 | **1.90 / 1.20** | 0.70 / 0.50 |" in text
    assert "Code: commit abc." in text


def test_the_code_line_names_each_hdris_code_when_runs_differ():
    assert page.code_line("commit abc") == "Code: commit abc."
    assert page.code_line({"forest": "commit abc", "night": "commit abc"}) == "Code: commit abc."
    mixed = {"forest": "commit abc", "courtyard": "commit def", "night": "commit abc"}
    assert page.code_line(mixed) == "Code: forest, night: commit abc; courtyard: commit def."


def test_the_shipped_page_says_what_its_rows_say():
    with open(os.path.splitext(SHIPPED)[0] + ".rows.json") as f:
        rows = json.load(f)["rows"]
    for r in rows:
        r["lights"], r["lobe"] = tuple(r["lights"]), tuple(r["lobe"])
    text = open(SHIPPED).read()
    for line in page.findings(rows):
        assert line in text
    assert len(rows) == 8 * 4 * 4  # eight HDRIs, four materials, four roughness values
