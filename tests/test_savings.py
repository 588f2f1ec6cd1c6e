"""The savings files (etmpc.ledger.Savings): spreads, validation, and the committed files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from etmpc.ledger import Savings, validate_savings

RESULTS = Path(__file__).resolve().parents[1] / "book" / "results"


def test_rows_store_median_min_max_and_refuse_bad_input(tmp_path):
    (tmp_path / "ledger" / "thesis").mkdir(parents=True)
    (tmp_path / "ledger" / "thesis" / "ch09.yaml").write_text("[]\n", encoding="utf-8")
    s = Savings(9, tmp_path / "ledger")
    row = s.add("ex", "event", steps=10, solves=[4, 6, 5], cost_ratio=[1.0, 1.2, 1.1])
    assert row.solves == [5.0, 4.0, 6.0] and row.baseline_solves == [10.0, 10.0, 10.0]
    assert row.saved == pytest.approx(0.5)
    with pytest.raises(ValueError, match="already recorded"):
        s.add("ex", "event", steps=10, solves=[1], cost_ratio=[1])
    with pytest.raises(ValueError, match="one value per seed"):
        s.add("ex", "other", steps=10, solves=[1, 2], cost_ratio=[1])
    with pytest.raises(ValueError, match="finite"):
        s.add("ex", "nan", steps=10, solves=[float("nan")], cost_ratio=[1])
    with pytest.raises(ValueError, match="steps"):
        s.add("ex", "zero", steps=0, solves=[1], cost_ratio=[1])
    path = s.write()
    rows, problems = validate_savings(path.parent)
    assert problems == [] and rows[0].scheme == "event"
    data = json.loads(path.read_text())
    data[0]["chapter"] = 3
    path.write_text(json.dumps(data))
    assert any("does not match" in p for p in validate_savings(path.parent)[1])


def test_committed_savings_files_are_valid():
    rows, problems = validate_savings(RESULTS)
    assert problems == []
    assert rows, "no book/results/chNN.json: the chapter notebooks write them"


def test_rows_are_collected_outside_the_repository(tmp_path, monkeypatch):
    """The results folder is looked up at write(), so a user's own project can collect rows."""
    from etmpc.ledger import Savings
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("ETMPC_LEDGER_DIR", raising=False)
    s = Savings(3)
    row = s.add("example", "event-triggered", steps=10, solves=[4, 6], cost_ratio=[1.0, 1.1])
    assert row.saved == pytest.approx(0.5)
    with pytest.raises(FileNotFoundError, match="ETMPC_LEDGER_DIR"):
        s.write()
