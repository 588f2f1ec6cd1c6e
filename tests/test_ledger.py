"""The reproduction ledger: schema of book/ledger/*, completeness, and the Ledger API."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from etmpc.ledger import ENTRY_KEYS, STATUSES, Ledger, find_ledger_dir, load_thesis_entries

LEDGER_DIR = Path(__file__).resolve().parents[1] / "book" / "ledger"
RESULT_FILES = sorted(LEDGER_DIR.glob("ch*.json"))


def _results() -> dict[str, dict]:
    out = {}
    for f in RESULT_FILES:
        for entry in json.loads(f.read_text(encoding="utf-8")):
            assert entry["id"] not in out, f"{entry['id']} appears twice"
            out[entry["id"]] = entry
    return out


def test_result_files_exist():
    assert RESULT_FILES, "no book/ledger/chNN.json: the chapter notebooks write them when executed"


@pytest.mark.parametrize("path", RESULT_FILES, ids=lambda p: p.name)
def test_result_schema(path):
    rows = json.loads(path.read_text(encoding="utf-8"))
    assert isinstance(rows, list) and rows
    chapter = int(path.stem[2:])
    for e in rows:
        assert set(ENTRY_KEYS) <= set(e), f"{e.get('id')}: missing {set(ENTRY_KEYS) - set(e)}"
        assert e["status"] in STATUSES, f"{e['id']}: status {e['status']!r}"
        assert e["chapter"] == chapter, f"{e['id']} is in {path.name} but says chapter {e['chapter']}"
        assert e["id"].startswith(f"ch{chapter:02d}.")
        assert isinstance(e["claim"], str) and e["claim"].strip()
        assert isinstance(e["source"], str) and e["source"].strip()
        if e["status"] != "reproduced":
            assert isinstance(e["note"], str) and e["note"].strip(), f"{e['id']} is {e['status']} without a note"
        if e["status"] == "not-given-in-thesis":
            assert e["thesis"] is None


def test_every_thesis_entry_has_a_result():
    results = _results()
    missing = [t["id"] for t in load_thesis_entries(LEDGER_DIR) if t["id"] not in results]
    assert not missing, f"thesis entries without a result: {missing}"


def test_results_match_thesis_side():
    """The thesis side of every result is the hand-typed one (nothing re-typed in notebooks)."""
    results = _results()
    for t in load_thesis_entries(LEDGER_DIR):
        r = results[t["id"]]
        for key in ("claim", "source", "thesis", "chapter"):
            assert r[key] == t[key], f"{t['id']}: {key} differs from thesis.yaml"


def test_results_are_written_deterministically():
    for f in RESULT_FILES:
        rows = json.loads(f.read_text(encoding="utf-8"))
        text = json.dumps(rows, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
        assert f.read_text(encoding="utf-8") == text, f"{f.name} is not in the Ledger.write format"


# ---------------------------------------------------------------- the API


@pytest.fixture
def tmp_ledger(tmp_path):
    (tmp_path / "thesis.yaml").write_text(
        "- id: ch09.x\n  chapter: 9\n  claim: c\n  source: s\n  thesis: 0.2934\n"
        "- id: ch09.y\n  chapter: 9\n  claim: c2\n  source: s2\n  thesis: 'every three steps'\n",
        encoding="utf-8",
    )
    return tmp_path


def test_numeric_status_uses_printed_precision(tmp_ledger):
    led = Ledger(9, tmp_ledger)
    assert led.record("ch09.x", ours=0.29336).status == "reproduced"
    assert led.record("ch09.x", ours=0.2935, note="n").status == "differs"
    with pytest.raises(ValueError, match="needs a note"):
        led.record("ch09.x", ours=0.3)


def test_write_requires_all_entries(tmp_ledger):
    led = Ledger(9, tmp_ledger)
    led.record("ch09.x", ours=0.2934)
    with pytest.raises(ValueError, match="ch09.y"):
        led.write()
    led.record("ch09.y", ours="every step", status="qualitative-mismatch", note="checked")
    path = led.write()
    rows = json.loads(path.read_text())
    assert [r["id"] for r in rows] == ["ch09.x", "ch09.y"]


def test_extra_entry_needs_claim_and_source(tmp_ledger):
    led = Ledger(9, tmp_ledger)
    with pytest.raises(ValueError, match="claim= and source="):
        led.record("ch09.z", ours=1.0)
    e = led.record("ch09.z", ours=1.0, claim="K", source="(9.1)", note="not printed")
    assert e.status == "not-given-in-thesis" and e.thesis is None


def test_bad_input(tmp_ledger):
    import numpy as np

    led = Ledger(9, tmp_ledger)
    with pytest.raises(ValueError, match="status must be one of"):
        led.record("ch09.y", ours="x", status="ok", note="n")
    with pytest.raises(ValueError, match="JSON"):
        led.record("ch09.x", ours=np.array([1.0]), status="differs", note="n")
    with pytest.raises(ValueError, match="finite"):
        led.record("ch09.x", ours=float("nan"), status="differs", note="n")
    with pytest.raises(ValueError, match="must start with"):
        Ledger(8, tmp_ledger).record("ch09.q", ours=1, claim="c", source="s", note="n")
    with pytest.raises(ValueError, match="chapter"):
        Ledger(0, tmp_ledger)


def test_find_ledger_dir_from_book_and_root(monkeypatch):
    root = LEDGER_DIR.parents[1]
    monkeypatch.delenv("ETMPC_LEDGER_DIR", raising=False)
    assert find_ledger_dir(root) == LEDGER_DIR
    assert find_ledger_dir(root / "book") == LEDGER_DIR
    monkeypatch.setenv("ETMPC_LEDGER_DIR", str(root))
    with pytest.raises(FileNotFoundError):
        find_ledger_dir()


def test_fmt_small():
    from etmpc import fmt_small

    assert fmt_small(3.2e-5) == "3.2e-05"
    assert fmt_small(-8.5e-20) == "< 1e-12"
    assert fmt_small(0.5, spec=".3f") == "0.500"
