"""A ledger nobody can fool (issue 20, section 4).

Statuses are computed from the recorded check (and computed again by the validator);
a verdict cannot be typed; the thesis files refuse repeated keys, YAML booleans and
unsafe ids; NaN has no place in a result; a malformed entry is a message naming the
file and the entry, never a traceback; the build validates every time, also
incrementally; raw HTML typed in a claim reaches the page as text; printed digits
survive inside lists; and the savings are never written outside a folder the caller
named.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import io
import json
import shutil
import sys
from pathlib import Path

import pytest

from etmpc.ledger import (
    Ledger,
    Printed,
    Savings,
    Verdict,
    claim,
    compare_number,
    conditional,
    exact,
    load_thesis_entries,
    not_given,
    readings_verdict,
    results_dir,
    status_of,
    validate_ledger,
    validate_savings,
)


# the fixtures' chapter 8 plays a chapter whose kinds are pending (tests/conftest.py)
pytestmark = pytest.mark.usefixtures("chapter_8_pending")


REPO = Path(__file__).resolve().parents[1]
LEDGER_DIR = REPO / "book" / "ledger"
RESULTS_DIR = REPO / "book" / "results"
EXT = REPO / "book" / "_ext"

THESIS_09 = (
    "- id: ch08.x\n  chapter: 8\n  claim: c\n  source: s\n  thesis: 0.2934\n"
    "- id: ch08.y\n  chapter: 8\n  claim: c2\n  source: s2\n  thesis: 'every three steps'\n"
)


def _load(name: str):
    """A module of book/_ext under the name Sphinx loads it by."""
    if str(EXT) not in sys.path:
        sys.path.insert(0, str(EXT))
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, EXT / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
    return sys.modules[name]


def _ledger(folder: Path, yaml_text: str = THESIS_09) -> Path:
    (folder / "thesis").mkdir(parents=True, exist_ok=True)
    (folder / "thesis" / "ch08.yaml").write_text(yaml_text, encoding="utf-8")
    return folder


def _written(folder: Path) -> Path:
    """A valid ledger folder: ch08.x compared as a number, ch08.y a claim."""
    led = Ledger(8, _ledger(folder))
    led.record("ch08.x", ours=0.2934)
    led.record("ch08.y", ours="every step", verdict=claim(False, "updates at every step"))
    return led.write()


def _problems(folder: Path) -> list[str]:
    _, problems = validate_ledger(folder)
    return problems


def _rewrite(path: Path, edit) -> None:
    """Edit the rows of a chNN.json and write them back in Ledger.write's format."""
    rows = json.loads(path.read_text(encoding="utf-8"))
    edit(rows)
    path.write_text(json.dumps(rows, indent=1, sort_keys=True, ensure_ascii=False) + "\n", encoding="utf-8")


# ------------------------------------------------------------------ the committed files


def test_the_committed_files_validate_unchanged():
    """book/ledger (yaml and json) and book/results, as committed; every legacy status is computed again."""
    entries, problems = validate_ledger(LEDGER_DIR)
    assert problems == [] and len(entries) >= len(load_thesis_entries(LEDGER_DIR))
    rows, problems = validate_savings(RESULTS_DIR)
    assert problems == [] and rows


# ------------------------------------------------------------------ statuses are computed, never typed


def test_a_verdict_cannot_be_typed():
    with pytest.raises(TypeError, match="not typed"):
        Verdict("reproduced")
    with pytest.raises(TypeError, match="not typed"):
        Verdict("qualitative-match", "e", None, {"kind": "claim", "holds": True})
    with pytest.raises(ValueError, match="does not follow from the check"):
        dataclasses.replace(claim(False, "e"), status="qualitative-match")
    # what the builders and etmpc/examples/readings_ch02/hypotheses.py do still works
    v = dataclasses.replace(conditional(False, None, "e"), reading={"best": "b", "summary": "s", "hits": 0,
                                                                    "tried": 1})
    assert v.status == "hypothesis-not-met" and v.reading["best"] == "b"


def test_the_builders_record_their_check():
    v = compare_number(Printed("0.2930"), 0.2934, rtol=0.01)
    assert v.status == "reproduced" == status_of(v.check)
    assert v.check == {"kind": "number", "printed": "0.2930", "value": 0.2934, "rtol": 0.01, "atol": None}
    for v, status in ((claim(True, "e"), "qualitative-match"), (exact(False, "e"), "differs"),
                      (conditional(True, True, "e", exact=True), "reproduced"), (not_given("e"), "not-given-in-thesis"),
                      (readings_verdict(numeric=True, literal_hit=False, hits=3, chance=0.02, evidence="e"),
                       "reading-dependent"),
                      (readings_verdict(numeric=True, literal_hit=False, hits=3, chance=0.5, evidence="e"), "differs")):
        assert v.status == status == status_of(json.loads(json.dumps(v.check)))
    with pytest.raises(ValueError, match="kind"):
        status_of({"kind": "vibes"})
    with pytest.raises(ValueError, match="holds"):
        status_of({"kind": "claim", "holds": "yes"})


def test_record_refuses_a_typed_status(tmp_path):
    led = Ledger(8, _ledger(tmp_path))
    with pytest.raises(TypeError, match="status= is not accepted"):
        led.record("ch08.y", ours="x", status="qualitative-match", note="n")


def test_written_rows_carry_their_check_and_validate_strictly(tmp_path):
    path = _written(tmp_path)
    rows = json.loads(path.read_text())
    assert [r["check"]["kind"] for r in rows] == ["number", "claim"]
    assert validate_ledger(tmp_path, require_check=True)[1] == []


@pytest.mark.parametrize("edit, message", [
    (lambda rows: rows[1].update(status="qualitative-match"), "does not follow from the recorded check"),
    (lambda rows: rows[0].update(status="differs", note="n"), "does not follow from the recorded check"),
    (lambda rows: rows[0]["check"].update(value=0.5), "does not follow from the recorded check"),
    (lambda rows: rows[0]["check"].update(printed="0.29"), "compared with '0.29'"),
    (lambda rows: rows[1]["check"].update(kind="nonsense"), "check: check must be a mapping with kind"),
    # a row without a check (as written before checks were stored): a number is compared again
    (lambda rows: [rows[0].pop("check"), rows[0].update(ours=0.31, status="reproduced")], "0.31 against the printed"),
])
def test_the_validator_computes_every_status_again(tmp_path, edit, message):
    path = _written(tmp_path)
    _rewrite(path, edit)
    problems = _problems(tmp_path)
    assert any(message in p and "ch08.json: entry ch08." in p for p in problems), problems


def test_a_row_without_check_is_reported_when_checks_are_required(tmp_path):
    path = _written(tmp_path)
    _rewrite(path, lambda rows: rows[1].pop("check"))
    assert _problems(tmp_path) == []
    assert any("ch08.y: no recorded check" in p for p in validate_ledger(tmp_path, require_check=True)[1])


# ------------------------------------------------------------------ NaN, ids, YAML


@pytest.mark.parametrize("ours", ["NaN", "Infinity", "[1.0, -Infinity]", '{"a": NaN}'])
def test_nan_or_inf_in_ours_is_refused(tmp_path, ours):
    path = _written(tmp_path)
    text = path.read_text().replace('"ours": "every step"', f'"ours": {ours}')
    path.write_text(text)
    problems = _problems(tmp_path)
    assert any("ch08.json: entry ch08.y: ours holds NaN or an infinity" in p for p in problems), problems


@pytest.mark.parametrize("bad_id", ["ch08.x y", "ch08.<b>", "ch08.", "ch9.x", "x", "ch08.é"])
def test_ids_must_be_chNN_name(tmp_path, bad_id):
    yaml_text = THESIS_09 + f"- id: '{bad_id}'\n  chapter: 8\n  claim: c\n  source: s\n  thesis: 'x'\n"
    problems = _problems(_ledger(tmp_path, yaml_text))
    assert len(problems) == 1 and "thesis/ch08.yaml: entry" in problems[0] and "is not 'chNN.name'" in problems[0]
    with pytest.raises(ValueError, match="chNN.name|must start with"):
        Ledger(8, _ledger(tmp_path)).record(bad_id, ours=1, claim="c", source="s", note="n")


def test_ids_that_give_the_same_row_anchor_are_refused(tmp_path):
    path = _written(tmp_path)
    _rewrite(path, lambda rows: rows.append({**rows[1], "id": "ch08.Y", "thesis": None, "status": "not-given-in-thesis",
                                             "check": {"kind": "not-given"}, "claim": "k", "source": "s"}))
    assert any("same row anchor" in p and "ch08.Y" in p for p in _problems(tmp_path))


@pytest.mark.parametrize("entry, message", [
    ("  thesis: 0.2934\n  thesis: 0.3\n", "the key 'thesis' is repeated"),
    ("  thesis: no\n", "'no' is a YAML boolean where a value is meant"),
    ("  thesis: yes\n", "'yes' is a YAML boolean"),
    ("  thesis: 1.5e-3\n", "fixed-point notation"),
    ("  thesis: .nan\n", "fixed-point notation"),
    ("  thesis: 2013-05-01\n", "thesis must be a number, a string, null or a list"),
    ("  thesis: {a: 1}\n", "thesis must be a number, a string, null or a list"),
    ("  thesis: 'x'\n  extra: 1\n", "unknown keys ['extra']"),
    ("  thesis: [1, [2, 3]]\n  claim: [1, 2]\n", "the key 'claim' is repeated"),
])
def test_malformed_yaml_entries_name_file_and_entry(tmp_path, entry, message):
    yaml_text = THESIS_09 + "- id: ch08.z\n  chapter: 8\n  claim: c\n  source: s\n" + entry
    problems = _problems(_ledger(tmp_path, yaml_text))
    assert len(problems) == 1, problems
    assert "thesis/ch08.yaml: entry ch08.z (line 11)" in problems[0] and message in problems[0], problems
    with pytest.raises(ValueError, match="ch08.z"):
        load_thesis_entries(tmp_path)


@pytest.mark.parametrize("text, message", [
    ("- id: ch08.z\n  chapter: nine\n  claim: c\n  source: s\n  thesis: 'x'\n", "chapter 'nine' is not 8"),
    ("- id: ch08.z\n  chapter: 8.5\n  claim: c\n  source: s\n  thesis: 'x'\n", "is not 8"),
    ("- id: ch08.z\n  chapter: 8\n  claim: ''\n  source: s\n  thesis: 'x'\n", "claim must be a non-empty string"),
    ("- id: ch08.z\n  chapter: 8\n  claim: c\n  source: s\n", "lacks ['thesis']"),
    ("- just a string\n", "every entry must be a mapping"),
    ("- id: [ch08.z]\n  chapter: 8\n  claim: c\n  source: s\n  thesis: 'x'\n", "is not 'chNN.name'"),
    ("- id: ch08.z\n  chapter: 8\n  claim: c\n  source: s\n  thesis: 'x'\n" * 2, "appears twice"),
    ("- id: ch08.z\n  chapter: 8\n  claim: 'c\n", "not valid YAML"),
    ("id: ch08.z\n", "must hold a list of entries"),
])
def test_more_malformed_yaml_is_a_message(tmp_path, text, message):
    problems = _problems(_ledger(tmp_path, text))
    assert problems and all(p.startswith("thesis/ch08.yaml") for p in problems)
    assert any(message in p for p in problems), problems


@pytest.mark.parametrize("edit, message", [
    (lambda rows: rows[1].update(id=["ch08.y"]), "entry ['ch08.y']: id ['ch08.y'] is not 'chNN.name'"),
    (lambda rows: rows[1].update(chapter="8"), "entry ch08.y: chapter '8' does not match"),
    (lambda rows: rows[1].update(note=None), "entry ch08.y: note must be a string"),
    (lambda rows: rows[1].update(status=["differs"]), "entry ch08.y: status must be a string"),
    (lambda rows: rows[1].pop("claim"), "entry ch08.y: missing keys ['claim']"),
    (lambda rows: rows[1].update(extra=1), "entry ch08.y: unknown keys ['extra']"),
    (lambda rows: rows[1].update(reading="best"), "entry ch08.y: reading must be a mapping"),
    (lambda rows: rows[1].update(reading={"best": "b"}), "entry ch08.y: reading: summary must be a string"),
    (lambda rows: rows.append(3), "entry 3: not a mapping"),
    (lambda rows: rows[0].update(status="not-given-in-thesis", check={"kind": "not-given"}, note="n"),
     "cannot be not-given-in-thesis"),
])
def test_malformed_json_rows_name_file_and_entry(tmp_path, edit, message):
    path = _written(tmp_path)
    _rewrite(path, edit)
    problems = _problems(tmp_path)
    assert any(p.startswith("ch08.json: ") and message in p for p in problems), problems


def test_a_json_file_without_a_chapter_number_is_a_message(tmp_path):
    _written(tmp_path)
    (tmp_path / "chapter.json").write_text("[]")
    assert "chapter.json: result files are named chNN.json (a chapter number)" in _problems(tmp_path)


# ------------------------------------------------------------------ printed digits in lists


def test_printed_digits_survive_inside_lists(tmp_path):
    yaml_text = "- id: ch08.bounds\n  chapter: 8\n  claim: c\n  source: s\n  thesis: [0.10, 2.50]\n"
    led = Ledger(8, _ledger(tmp_path, yaml_text))
    assert [p.text for p in led.thesis_value("ch08.bounds")] == ["0.10", "2.50"]
    led.record("ch08.bounds", ours=[0.1, 2.5], verdict=exact(True, "both as printed"))
    rows = json.loads(led.write().read_text())
    assert rows[0]["thesis"] == ["0.10", "2.50"]
    assert _problems(tmp_path) == []
    ledger_table = _load("ledger_table")
    assert ledger_table.thesis_text(rows[0]["thesis"]) == "[0.10, 2.50]"
    assert ledger_table.thesis_text(["0.10", "as printed", None]) == '[0.10, "as printed", —]'


# ------------------------------------------------------------------ the savings stay where they were asked to go


def test_savings_are_never_written_outside_a_named_folder(tmp_path, monkeypatch):
    monkeypatch.delenv("ETMPC_LEDGER_DIR", raising=False)
    s = Savings(8, "/tmp")
    s.add("ex", "event", steps=10, solves=[4, 6], cost_ratio=[1.0, 1.1])   # rows are still collected
    with pytest.raises(ValueError, match="not a ledger folder.*results_dir="):
        _ = s.path
    with pytest.raises(ValueError, match="not a ledger folder"):
        s.write()
    assert not Path("/results/ch08.json").exists()
    with pytest.raises(ValueError, match="not a ledger folder"):
        results_dir(tmp_path)
    named = Savings(8, results_dir=tmp_path / "mine")
    named.add("ex", "event", steps=10, solves=[4, 6], cost_ratio=[1.0, 1.1])
    assert named.write() == tmp_path / "mine" / "ch08.json"
    book = tmp_path / "book"
    ledger_folder = _ledger(book / "ledger")
    assert Savings(8, ledger_folder).path == (book / "results" / "ch08.json").resolve()
    assert Savings(8).path == RESULTS_DIR / "ch08.json" or Path.cwd() != REPO
    with pytest.raises(ValueError, match="not both"):
        Savings(8, ledger_folder, results_dir=tmp_path)


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(solves=["5", 4, 6]), "solves must be [median, min, max] of finite numbers"),
    (lambda d: d.update(seeds="3"), "seeds must be an int"),
    (lambda d: d.update(example=None), "example must be a string"),
    (lambda d: d.update(baseline_solves=[0, 0, 0]), "baseline_solves must be positive"),
])
def test_malformed_savings_rows_are_messages(tmp_path, edit, message):
    s = Savings(8, results_dir=tmp_path)
    s.add("ex", "event", steps=10, solves=[4, 6], cost_ratio=[1.0, 1.1])
    path = s.write()
    data = json.loads(path.read_text())
    edit(data[0])
    path.write_text(json.dumps(data))
    _, problems = validate_savings(tmp_path)
    assert any(p.startswith("ch08.json: row ") and message in p for p in problems), problems


# ------------------------------------------------------------------ the build


def _project(src: Path, claim_text: str = "c") -> Path:
    """A tiny MyST project with the ledger and savings pages; its ledger folder is book/ledger."""
    folder = src / "book" / "ledger"
    yaml_text = THESIS_09.replace("claim: c\n", f"claim: {json.dumps(claim_text)}\n", 1)
    led = Ledger(8, _ledger(folder, yaml_text))
    led.record("ch08.x", ours=0.2934)
    led.record("ch08.y", ours="every step", verdict=claim(False, "updates at every step"))
    led.write()
    (src / "book" / "results").mkdir()
    s = Savings(8, folder)
    s.add("ex", "event", steps=10, solves=[4, 6], cost_ratio=[1.0, 1.1])
    s.write()
    (src / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(EXT)!r})\n"
        "extensions = ['myst_parser', 'ledger_table', 'savings_table']\nsmartquotes = False\n"
        "myst_enable_extensions = ['amsmath', 'colon_fence', 'dollarmath', 'deflist', 'substitution']\n"
        "exclude_patterns = ['_build', 'book']\n", encoding="utf-8")
    (src / "index.md").write_text("# Ledger\n\n```{ledger-table}\n```\n\n```{toctree}\nother\nsavings\n```\n",
                                  encoding="utf-8")
    (src / "other.md").write_text("# Other\n\nText.\n", encoding="utf-8")
    (src / "savings.md").write_text("# Savings\n\n```{savings-table}\n```\n", encoding="utf-8")
    return folder


def _build(src: Path) -> tuple[int, str]:
    """``sphinx-build -b html`` (incremental: the same output folder each time): exit code and stderr."""
    from sphinx.cmd.build import build_main

    err = io.StringIO()
    old = sys.stderr
    sys.stderr = err
    try:
        code = build_main(["-q", "-b", "html", str(src), str(src / "_build")])
    finally:
        sys.stderr = old
    return code, err.getvalue()


@pytest.fixture
def project(tmp_path):
    _load("ledger_table")
    src = tmp_path / "src"
    src.mkdir()
    return src, _project(src)


@pytest.mark.parametrize("breakage, named", [
    (lambda f: (f / "ch10.json").write_text('[{"id": "ch10.q"}]\n'), "ch10.json: entry ch10.q: missing keys"),
    (lambda f: (f / "thesis" / "ch10.yaml").write_text(
        "- id: ch10.q\n  chapter: 10\n  claim: c\n  claim: d\n  source: s\n  thesis: 'x'\n"),
     "thesis/ch10.yaml: entry ch10.q (line 1): the key 'claim' is repeated"),
    (lambda f: _rewrite(f / "ch08.json", lambda rows: rows[1].update(status="qualitative-match")),
     "ch08.json: entry ch08.y: status 'qualitative-match' does not follow"),
    (lambda f: (f.parent / "results" / "ch08.json").write_text('[{"chapter": 8}]\n'),
     "ch08.json: row ?/?: keys must be"),
])
def test_an_incremental_build_fails_on_a_broken_file(project, breakage, named):
    src, folder = project
    code, err = _build(src)
    assert code == 0, err
    breakage(folder)
    code, err = _build(src)          # the ledger page is not read again, the event validates anyway
    assert code != 0
    assert named in err and "Traceback" not in err, err
    assert "Reproduction ledger error" in err


def test_a_new_result_file_is_rendered_by_an_incremental_build(project):
    src, folder = project
    assert _build(src)[0] == 0
    led = Ledger(10, folder)
    led.record("ch10.extra", ours=1.5, claim="an extra", source="(10.1)", note="not printed",
               evidence_kind="derivation")
    led.write()
    code, err = _build(src)
    assert code == 0, err
    assert 'id="ledger-ch10-extra"' in (src / "_build" / "index.html").read_text(encoding="utf-8")


def test_raw_html_in_a_claim_is_text_on_the_page(tmp_path):
    src = tmp_path / "src"
    src.mkdir()
    _project(src, claim_text="a <script>alert(1)</script> and [x](javascript:alert(2)) and $a < b$")
    code, err = _build(src)
    assert code == 0, err
    page = (src / "_build" / "index.html").read_text(encoding="utf-8")
    assert "<script>alert(1)" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert 'href="javascript:' not in page and "javascript:alert(2)" in page
    assert r"\(a &lt; b\)" in page     # math is kept


def test_the_committed_ledger_page_shows_every_evidence_kind(tmp_path):
    """Issue 22: each row says what kind of evidence its check is; inputs and identities are not counted."""
    src = tmp_path / "src"
    (src / "ext").mkdir(parents=True)
    (src / "ext" / "ledger_table_page.py").write_text((EXT / "ledger_table.py").read_text(encoding="utf-8"),
                                                       encoding="utf-8")
    shutil.copytree(LEDGER_DIR, src / "book" / "ledger", ignore=shutil.ignore_patterns(".*"))
    (src / "conf.py").write_text(
        f"import sys\nsys.path.insert(0, {str(src / 'ext')!r})\n"
        "extensions = ['myst_parser', 'ledger_table_page']\nsmartquotes = False\n"
        "myst_enable_extensions = ['amsmath', 'colon_fence', 'dollarmath', 'deflist', 'substitution']\n"
        "exclude_patterns = ['_build', 'book', 'ext']\n", encoding="utf-8")
    (src / "index.md").write_text("# Ledger\n\n```{ledger-table}\n```\n", encoding="utf-8")
    code_, err = _build(src)
    assert code_ == 0, err
    html = (src / "_build" / "index.html").read_text(encoding="utf-8")
    rows = sum(len(json.loads(f.read_text())) for f in LEDGER_DIR.glob("ch*.json"))
    assert html.count("<em>evidence: </em>") == rows
    for label in ("entries counted", "not counted: inputs", "not counted: identities",
                  "evidence kind not declared yet"):
        assert label in html


def test_last_bit_differences_write_the_same_bytes(tmp_path):
    """Issue 21: a chance or value that differs in its last bits between CPUs gives the same file."""
    texts = []
    for k, chance in enumerate((0.04317532339500026, 0.04317532339500088)):
        folder = _ledger(tmp_path / str(k))
        led = Ledger(8, folder)
        led.record("ch08.x", ours=0.2934 + k * 2e-17)
        led.record("ch08.y", ours="every step", verdict=readings_verdict(
            numeric=False, literal_hit=False, hits=0, chance=chance, evidence="e"))
        texts.append(led.write().read_text())
        assert validate_ledger(folder, require_check=True)[1] == []
    assert texts[0] == texts[1]


THESIS_03 = "- id: ch03.x\n  chapter: 3\n  claim: c\n  source: s\n  thesis: 0.2934\n"


def test_a_row_of_a_declaring_chapter_needs_an_evidence_kind(tmp_path):
    """Issue 22: every check declares its kind (chapters 1-3 now; 4-10 are pending)."""
    (tmp_path / "thesis").mkdir()
    (tmp_path / "thesis" / "ch03.yaml").write_text(THESIS_03)
    led = Ledger(3, tmp_path)
    with pytest.raises(ValueError, match="pass evidence_kind="):
        led.record("ch03.x", ours=0.2934)
    with pytest.raises(ValueError, match="evidence_kind must be one of"):
        led.record("ch03.x", ours=0.2934, evidence_kind="hunch")
    led.record("ch03.x", ours=0.2934, evidence_kind="derivation")
    path = led.write()
    assert json.loads(path.read_text())[0]["check"]["evidence_kind"] == "derivation"
    assert validate_ledger(tmp_path, require_check=True)[1] == []
    _rewrite(path, lambda rows: rows[0]["check"].pop("evidence_kind"))
    assert any("declares no evidence_kind" in p for p in _problems(tmp_path))


@pytest.mark.parametrize("kind", ["input", "identity"])
def test_reproduced_needs_a_check_that_could_have_failed(tmp_path, kind):
    (tmp_path / "thesis").mkdir()
    (tmp_path / "thesis" / "ch03.yaml").write_text(THESIS_03)
    led = Ledger(3, tmp_path)
    with pytest.raises(ValueError, match="needs a check that could have failed"):
        led.record("ch03.x", ours=0.2934, evidence_kind=kind)
    led.record("ch03.x", ours=0.2934, evidence_kind="derivation")
    path = led.write()
    _rewrite(path, lambda rows: rows[0]["check"].update(evidence_kind=kind))
    assert any("needs a check that could have failed" in p for p in _problems(tmp_path))


def test_the_committed_chapters_1_to_3_declare_every_kind():
    for ch in (1, 2, 3):
        rows = json.loads((LEDGER_DIR / f"ch{ch:02d}.json").read_text())
        assert all(r["check"].get("evidence_kind") for r in rows), ch


def test_bound_check_gives_reproduced_conservative_or_differs():
    """A valid bound looser than the sharp value is 'conservative' (issue 23, Chapter 6 item 2), and like
    'reproduced' it needs a check that could have failed."""
    from etmpc.ledger import bound_check, evidence_kind_problem, status_of

    assert bound_check(True, 1.005, "within 1 %").status == "reproduced"
    assert bound_check(True, 1.41, "sqrt(2)").status == "conservative"
    assert bound_check(False, 0.4, "exceeded").status == "differs"
    assert evidence_kind_problem("identity", "conservative") is not None
    assert evidence_kind_problem("derivation", "conservative") is None
    with pytest.raises(ValueError, match="looseness"):
        bound_check(True, 0.5, "a valid bound below the sharp value")
    with pytest.raises(ValueError, match="finite"):
        bound_check(True, float("inf"), "x")
    with pytest.raises(ValueError, match="looseness"):
        status_of({"kind": "bound", "valid": True, "looseness": 0.2, "tight_rtol": 0.01})


def test_a_value_used_as_printed_is_an_input_never_reproduced():
    from etmpc.ledger import evidence_kind_problem, used_as_printed

    assert used_as_printed("typed").status == "used-as-printed"
    assert evidence_kind_problem("input", "used-as-printed") is None
    assert evidence_kind_problem("experiment", "used-as-printed") is not None
    assert evidence_kind_problem("input", "reproduced") is not None


def test_a_failed_control_gives_no_verdict():
    """Issue 22, part 6: a 'differs' on a printed formula is evidence only if our own formula passes the same
    comparison. The control is recorded in the check, and a failed one gives 'control-failed' for every
    builder that takes it; the readings, input and not-given checks take none."""
    from etmpc.ledger import bound_check

    assert exact(False, "printed vs simulation", control=True).status == "differs"
    assert exact(False, "printed vs simulation", control=False).status == "control-failed"
    assert exact(True, "x", control=False).status == "control-failed"
    assert exact(True, "x").check == {"kind": "exact", "holds": True}          # no control: as before
    assert claim(True, "x", control=False).status == "control-failed"
    assert conditional(False, None, "x", control=False).status == "control-failed"
    assert conditional(False, None, "x", control=True).status == "hypothesis-not-met"
    assert compare_number(Printed("0.50"), 0.5, control=False).status == "control-failed"
    assert bound_check(True, 1.5, "x", control=False).status == "control-failed"
    assert bound_check(True, 1.5, "x", control=True).status == "conservative"
    with pytest.raises(TypeError, match="control must be a bool"):
        exact(False, "x", control="yes")
    with pytest.raises(ValueError, match="takes no control"):
        status_of({"kind": "not-given", "control": True})
    with pytest.raises(ValueError, match="control must be true or false"):
        status_of({"kind": "exact", "holds": False, "control": None})


def test_no_committed_entry_has_a_failed_control():
    """A failed control is a defect of the book: the committed ledger has none."""
    bad = [r["id"] for f in sorted(LEDGER_DIR.glob("ch*.json")) for r in json.loads(f.read_text())
           if r["status"] == "control-failed"]
    assert bad == []
