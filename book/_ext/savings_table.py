"""Sphinx directive ``savings-table``: render book/results/ch*.json (the savings of each chapter).

Usage in a MyST page::

    ```{savings-table}
    ```

Rows are written by the chapter notebooks through :class:`etmpc.ledger.Savings`;
the files are validated (:func:`etmpc.ledger.validate_savings`) and a problem
fails the build. One table per chapter: example, scheme against its baseline,
runs, OCP solves (median [min, max]) against the baseline's, solves saved,
messages where agents talk, the cost ratio and the failures.

The files are also validated at the start of every build (``builder-inited``), also an
incremental one in which the savings page is not read again, so a broken file fails the
build (:class:`ledger_table.LedgerError`, naming the file and the row, no traceback).
"""

from __future__ import annotations

from pathlib import Path

from docutils import nodes
from sphinx.util.docutils import SphinxDirective

from etmpc.ledger import validate_savings
from ledger_table import LedgerError, _table  # the same folder (Sphinx puts local extensions on sys.path)

SAVINGS_PATH = "book/results"


def check_savings(folder) -> None:
    """Validate a savings folder: raise :class:`LedgerError` listing every problem (a missing folder is skipped)."""
    folder = Path(folder)
    if folder.is_dir():
        _, problems = validate_savings(folder)
        if problems:
            raise LedgerError(f"the savings files ({folder}) are invalid:\n  " + "\n  ".join(problems))


def _spread(v, spec: str = ".3g", runs: int = 2) -> str:
    """``median [min, max]``; one value when there is one run (a range of one run says nothing)."""
    if v is None:
        return "—"
    med, lo, hi = v
    if runs == 1:
        return f"{med:{spec}}"
    return f"{med:{spec}} [{lo:{spec}}, {hi:{spec}}]"


class SavingsTable(SphinxDirective):
    """Render the savings files, one table per chapter."""

    has_content = False
    option_spec = {"path": str}

    def run(self):
        folder = Path(self.env.srcdir) / self.options.get("path", SAVINGS_PATH)
        self.env.note_dependency(__file__)
        files = _files(folder)
        for f in files:
            self.env.note_dependency(f)
        _pages(self.env)[self.env.docname] = (str(folder), files)
        rows, problems = validate_savings(folder)
        if problems:
            raise LedgerError(f"the savings files ({folder}) are invalid:\n  " + "\n  ".join(problems))
        out = []
        for ch in sorted({r.chapter for r in rows}):
            mine = [r for r in rows if r.chapter == ch]
            out.append(nodes.rubric(text=f"Chapter {ch}"))
            table_rows = []
            for r in mine:
                head = nodes.paragraph()
                head += nodes.strong(text=r.example)
                head += nodes.Text(f" — {r.scheme} vs {r.baseline}")
                cells = [[head] + ([nodes.paragraph(text=r.note)] if r.note else []),
                         f"{r.seeds} × {r.steps} steps",
                         f"{_spread(r.solves, '.4g', r.seeds)} vs {_spread(r.baseline_solves, '.4g', r.seeds)}",
                         f"{100 * r.saved:.0f} %",
                         "—" if r.messages is None else
                         f"{_spread(r.messages, '.4g', r.seeds)} vs "
                         f"{_spread(r.baseline_messages, '.4g', r.seeds)}",
                         _spread(r.cost_ratio, ".4f", r.seeds), str(r.failures)]
                table_rows.append(cells)
            out.append(_table(("comparison", "runs", "OCP solves", "saved", "messages", "cost ratio",
                               "failures"), table_rows, (4, 1, 3, 1, 3, 2, 1),
                              classes=("ledger-table", "savings-table")))
        if not out:
            out.append(nodes.paragraph(text="No chapter has recorded a comparison yet."))
        return out


def _files(folder: Path) -> tuple[str, ...]:
    return tuple(str(p) for p in sorted(folder.glob("ch*.json")))


def _pages(env) -> dict:
    """``docname -> (savings folder, files)`` of the pages holding the directive (kept in the environment)."""
    if not hasattr(env, "etmpc_savings_pages"):
        env.etmpc_savings_pages = {}
    return env.etmpc_savings_pages


def _validate_at_build_start(app) -> None:
    """``builder-inited``: every build, incremental or not, validates the savings files (``savings_path``)."""
    check_savings(Path(app.srcdir) / app.config.savings_path)


def _outdated(app, env, added, changed, removed) -> list[str]:
    """``env-get-outdated``: a savings page whose set of files changed (a new ``chNN.json``) is read again."""
    return [doc for doc, (folder, files) in _pages(env).items()
            if doc not in removed and _files(Path(folder)) != tuple(files)]


def _purge(app, env, docname) -> None:
    _pages(env).pop(docname, None)


def _merge(app, env, docnames, other) -> None:
    _pages(env).update({d: v for d, v in _pages(other).items() if d in docnames})


def setup(app):
    app.add_directive("savings-table", SavingsTable)
    app.add_config_value("savings_path", SAVINGS_PATH, "env")
    app.connect("builder-inited", _validate_at_build_start)
    app.connect("env-get-outdated", _outdated)
    app.connect("env-purge-doc", _purge)
    app.connect("env-merge-info", _merge)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
