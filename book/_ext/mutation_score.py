"""Sphinx directive ``mutation-score``: render ``book/results/mutants.json`` (``make mutants``).

Usage in a MyST page::

    ```{mutation-score}
    ```

One sentence with the score (how many formula-level claims some mutation of the
thesis formulas kills), what was run (chapters, mutants, seed, commit), a table
with one row per claim, and the insensitive checks by name. Every number comes
from the file; a missing file is a build warning, not an invented score.
"""

from __future__ import annotations

import json
from pathlib import Path

from docutils import nodes
from sphinx.util import logging
from sphinx.util.docutils import SphinxDirective

from ledger_table import _table   # book/_ext: the ledger's tables, same classes and layout

RESULTS = "book/results/mutants.json"
logger = logging.getLogger(__name__)


def summary_rows(report: dict) -> list[tuple[str, ...]]:
    """``(claim, status, killed by, first killing mutation, value moved under, errored under)`` per claim."""
    rows = []
    for _, data in sorted(report["chapters"].items(), key=lambda kv: int(kv[0])):
        described = {m["key"]: f"{m['qualname']} (line {m['lineno']}): {m['description']}"
                     for m in data["mutants"]}
        for cid, c in data["claims"].items():
            first = described.get(c["killed_by"][0], c["killed_by"][0]) if c["killed_by"] else "none: insensitive"
            rows.append((cid, c["baseline"] or "", f"{len(c['killed_by'])} of {len(data['mutants'])}", first,
                         str(len(c.get("value_moved_under", []))), str(len(c["errored_under"]))))
    return rows


class MutationScore(SphinxDirective):
    has_content = False
    option_spec = {"path": str}

    def run(self):
        path = Path(self.env.srcdir) / self.options.get("path", RESULTS)
        self.env.note_dependency(str(path))
        self.env.note_dependency(__file__)
        if not path.is_file():
            logger.warning(f"mutation-score: {path} does not exist; run `make mutants`", location=self.get_location())
            return []
        report = json.loads(path.read_text(encoding="utf-8"))
        try:
            return self._render(report)
        except (KeyError, TypeError) as exc:
            logger.warning(f"mutation-score: {path} lacks {exc} (an older format?); run `make mutants`",
                           location=self.get_location())
            return []

    def _render(self, report: dict) -> list[nodes.Node]:
        n_mut = sum(len(c["mutants"]) for c in report["chapters"].values())
        chapters = ", ".join(sorted(report["chapters"], key=int))
        para = nodes.paragraph()
        para += nodes.strong(text=f"Mutation score: {report['n_killed']} of {report['n_claims']} "
                                  f"formula-level claims ({report['score']:.0%}) are killed")
        para += nodes.Text(
            f" by at least one of {n_mut} mutations of the thesis formulas (chapters {chapters}; "
            f"seed {report['seed']}, operators {', '.join(report['operators'])}; "
            + "; ".join(f"chapter {ch}: {len(d['mutants'])} of the {d['candidates']} mutants of the "
                        f"functions it runs, at commit {d['commit']}, {d['wall_s']} s of notebook runs"
                        for ch, d in report["chapters"].items()) + ").")
        out = [para]
        insensitive = [c for d in report["chapters"].values() for c in d["insensitive"]]
        if insensitive:
            p2 = nodes.paragraph()
            p2 += nodes.emphasis(text="Insensitive checks (no mutation changed their status): ")
            p2 += nodes.Text(", ".join(insensitive) + ".")
            out.append(p2)
        header = ("claim", "status", "killed by", "first mutation that kills it", "value moved, status kept",
                  "errored under")
        out.append(_table(header, summary_rows(report), (1,) * len(header),
                          classes=("ledger-table", "mutation-score")))
        return out


def setup(app):
    app.add_directive("mutation-score", MutationScore)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
