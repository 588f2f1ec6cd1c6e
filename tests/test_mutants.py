"""The mutation harness of ``make mutants`` (book/_tools/mutants.py): its sites, its patch, one seeded run.

The full run (about 15 min) writes book/results/mutants.json; here the sites and
the in-kernel patch are checked on Chapter 2's theory module, and one seeded
mutant of the recorded run is executed again and must flip exactly the statuses
the file records.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "book" / "_tools"))
import mutants  # noqa: E402 - book/_tools/mutants.py

MODULE = "etmpc.theory.ch02"


@pytest.fixture(scope="module")
def ch02_sites():
    return mutants.sites(MODULE)


def test_sites_are_deterministic_unique_and_use_every_operator(ch02_sites):
    assert ch02_sites == mutants.sites(MODULE)
    keys = [m.key for m in ch02_sites]
    assert len(keys) == len(set(keys))
    assert {m.operator for m in ch02_sites} == set(mutants.OPERATORS)


def test_every_mutant_compiles_and_changes_its_function(ch02_sites):
    tree = ast.parse(mutants._module_path(MODULE).read_text())
    original = {q: ast.unparse(fn) for q, fn in mutants._units(tree)}
    for m in ch02_sites:
        src = mutants.mutated_source(m)
        compile(src, m.module, "exec")
        assert src.split("\n", 1)[1].strip() != original[m.qualname].strip(), m.key


def test_validation_docstrings_and_indices_are_not_mutated(ch02_sites):
    lines = mutants._module_path(MODULE).read_text().splitlines()
    for m in ch02_sites:
        line = lines[m.lineno - 1].strip()
        assert not line.startswith(("raise ", "assert ")), (m.key, line)
        assert '"""' not in line, (m.key, line)
    # `if not lam > 0: raise ...` in mu_bracket is validation: its test is left alone
    assert not [m for m in ch02_sites if m.qualname == "mu_bracket" and "lam > 0" in m.description]


def test_the_patch_rebinds_the_function_everywhere_in_etmpc(ch02_sites):
    """The bracket of (2.16) without its ``N`` term: event_threshold, through the module and the
    package's re-export, sees the mutated bracket."""
    m = next(s for s in ch02_sites if s.qualname == "mu_bracket" and s.operator == "drop")
    code = mutants.patch_code(m) + """
import etmpc
from etmpc.theory import ch02
P = 1 / (1 - 0.2 ** 2)
g = ch02.lti_iss_gains([[1.1]], [[1.0]], [[-0.9]], [[P]], [[1.0]])
want = (0.5 / (4 * (0.18 * P) ** 2)) ** 0.5
assert abs(ch02.event_threshold(g, 0.5) - want) < 1e-12, ch02.event_threshold(g, 0.5)
assert abs(etmpc.theory.event_threshold(g, 0.5) - want) < 1e-12
print("patched")
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO, timeout=120)
    assert out.returncode == 0 and "patched" in out.stdout, out.stderr[-2000:]


def test_bad_arguments_are_refused():
    with pytest.raises(SystemExit):
        mutants.main(["--chapters", "1"])
    with pytest.raises(SystemExit):
        mutants.main(["--budget", "0"])


def test_a_seeded_mutant_flips_what_the_recorded_run_says():
    """One mutant of the committed run, executed again: the same statuses flip (or none)."""
    path = REPO / "book" / "results" / "mutants.json"
    report = json.loads(path.read_text())
    for ch, data in report["chapters"].items():
        assert data["theory_hash"] == mutants.theory_hash([int(ch)]), (
            f"the theory of chapter {ch} changed since book/results/mutants.json was made: "
            f"run `make mutants MUTANTS_ARGS=\"--chapters {ch}\"`")
    recorded = report["chapters"]["2"]["mutants"]
    pick = next(r for r in recorded if r["flips"] and not r["errors"])
    m = mutants.Mutant(**{k: pick[k] for k in ("module", "qualname", "site", "variant", "operator", "lineno",
                                               "description")})
    out = mutants.run_notebook(2, m)
    base = {e["id"]: e["status"] for e in json.loads((REPO / "book" / "ledger" / "ch02.json").read_text())}
    flips = sorted(k for k in out.statuses if out.statuses[k] != base.get(k))
    assert flips == pick["flips"], (m.key, m.description, out.errors)
