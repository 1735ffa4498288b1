"""The main job's numbers in docs/acww1000-study.md come from its results file, not from a hand:
the generated block equals what `identify/acww1000_assumptions.py` renders from the committed
identify/results/acww1000_assumptions.json, and the file holds every variant the script runs."""

import importlib.util
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("acww1000_assumptions", ROOT / "identify" / "acww1000_assumptions.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_docs_block_is_rendered_from_the_results_file():
    mod = _script()
    doc = json.loads((ROOT / "identify" / "results" / "acww1000_assumptions.json").read_text())
    text = (ROOT / "docs" / "acww1000-study.md").read_text()
    assert text.count(mod.BEGIN) == 1 and text.count(mod.END) == 1
    block = text.split(mod.BEGIN, 1)[1].split(mod.END, 1)[0].strip("\n")
    assert block == mod.docs_block(doc), "re-render with: python3 identify/acww1000_assumptions.py --docs"


def test_results_file_holds_every_variant_with_its_verdict():
    mod = _script()
    doc = json.loads((ROOT / "identify" / "results" / "acww1000_assumptions.json").read_text())
    assert [r["name"] for r in doc["runs"]] == list(mod.VARIANTS)
    for r in doc["runs"]:
        assert isinstance(r["converged"], bool) and r["message"]
    base = doc["runs"][0]
    assert "family" in base  # the study as written is reported as a family
    assert base["family"]["free_directions"] >= 1
