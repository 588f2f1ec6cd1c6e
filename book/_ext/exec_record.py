"""When and how long each notebook page was executed, read from the committed notebook.

The book is rendered from the committed, executed notebooks (``execute_notebooks:
off``); nbclient (``jupyter-execute``, nbval) records in each code cell's
metadata when it started and finished (``execution``: ``iopub.execute_input``,
``shell.execute_reply``). This extension reads those stamps:

* on every notebook page, a line under the title: "Executed on <date>: <N> code
  cells in <T> s (the committed outputs; etmpc <version>)";
* the directive ``{notebook-exec-table}`` (on the computational record page): one row
  per notebook page with the same numbers, and their total.

Nothing is typed: a page re-executed and committed shows its new numbers. A cell
without stamps (never executed) makes the page say so; ``tests/test_notebooks.py``
already fails on such a notebook.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from datetime import datetime
from importlib import metadata
from pathlib import Path

from docutils import nodes
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective

from ledger_table import _table  # the same folder (Sphinx puts local extensions on sys.path)


@dataclass(frozen=True)
class NotebookRun:
    """The execution stamps of one committed notebook."""

    cells: int
    timed: int
    seconds: float
    finished: datetime | None


def _stamp(text: str) -> datetime:
    return datetime.fromisoformat(text.replace("Z", "+00:00"))


def notebook_run(path: Path) -> NotebookRun:
    """Sum of the code cells' run times (start of input to reply) and the last reply's time."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    cells = [c for c in nb.get("cells", []) if c.get("cell_type") == "code"]
    total, timed, last = 0.0, 0, None
    for c in cells:
        ex = c.get("metadata", {}).get("execution", {})
        start, end = ex.get("iopub.execute_input"), ex.get("shell.execute_reply")
        if not (start and end):
            continue
        t0, t1 = _stamp(start), _stamp(end)
        total += max((t1 - t0).total_seconds(), 0.0)
        timed += 1
        last = t1 if last is None or t1 > last else last
    return NotebookRun(cells=len(cells), timed=timed, seconds=total, finished=last)


def _etmpc_version() -> str:
    try:
        return metadata.version("etmpc")
    except metadata.PackageNotFoundError:
        return "(not installed)"


def _line(run: NotebookRun) -> str:
    if run.cells == 0:
        return "No code cells."
    if run.timed < run.cells or run.finished is None:
        return (f"{run.cells - run.timed} of {run.cells} code cells carry no execution record: "
                "re-execute this notebook before committing it.")
    return (f"Executed on {run.finished:%Y-%m-%d}: {run.cells} code cells in {run.seconds:.0f} s of wall-clock time "
            f"(the committed outputs, re-executed by nbval in make test; etmpc {_etmpc_version()}).")


def _add_exec_line(app: Sphinx, doctree: nodes.document) -> None:
    docname = app.env.docname
    path = Path(app.srcdir) / f"{docname}.ipynb"
    if not path.is_file():
        return
    app.env.note_dependency(str(path))
    section = next(iter(doctree.findall(nodes.section)), None)
    if section is None or not section.children or not isinstance(section[0], nodes.title):
        return
    para = nodes.paragraph(classes=["etmpc-exec-line"])
    para += nodes.emphasis(text=_line(notebook_run(path)))
    section.insert(1, para)


class NotebookExecTable(SphinxDirective):
    """Every notebook page of the book: code cells, run time, date."""

    has_content = False

    def run(self):
        src = Path(self.env.srcdir)
        rows, total = [], 0.0
        for doc in sorted(self.env.found_docs):
            path = src / f"{doc}.ipynb"
            if not path.is_file():
                continue
            self.env.note_dependency(str(path))
            r = notebook_run(path)
            total += r.seconds
            date = f"{r.finished:%Y-%m-%d %H:%M} UTC" if r.finished else "not executed"
            rows.append((doc, str(r.cells), f"{r.seconds:.0f}", date))
        rows.append(("all notebook pages", "", f"{total:.0f}", ""))
        return [_table(("notebook", "code cells", "run time (s, sum of the cells)", "executed"), rows,
                       (4, 1, 2, 2), classes=("ledger-table", "ledger-summary"))]


def _sweep_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.glob("*.json") if not p.name.startswith("_"))


class SweepTable(SphinxDirective):
    """Every sweep file of ``book/results/sweeps`` (``make sweeps``): runs, failures, wall time, where it ran;
    then the wall times of ``make reproduce`` (``_reproduce.json``), one row per backend and worker count."""

    has_content = False

    def run(self):
        folder = Path(self.env.srcdir) / "book" / "results" / "sweeps"
        rows, total = [], 0.0
        for path in _sweep_files(folder):
            self.env.note_dependency(str(path))
            data = json.loads(path.read_text(encoding="utf-8"))
            content, vol = data["content"], data["volatile"]
            records = content["records"]
            failed = sum(1 for r in records if r["failure"])
            wall = float(vol.get("wall_time_s", 0.0))
            total += wall
            kernels = sorted({b.get("architecture", "?") for b in vol.get("machine", {}).get("blas", [])})
            where = f"{vol.get('backend', '?')}, {vol.get('n_jobs') or 'all'} workers"
            rows.append((content["name"], str(len(records)), str(failed), f"{wall:.0f}", where,
                         ", ".join(kernels), str(vol.get("git_commit") or "")[:10]))
        rows.append(("all sweeps", str(sum(int(r[1]) for r in rows)), "", f"{total:.0f}", "", "", ""))
        out = [_table(("sweep", "runs", "failed", "wall time (s)", "computed on", "BLAS kernel", "at commit"),
                      rows, (3, 1, 1, 1, 2, 2, 2), classes=("ledger-table", "ledger-summary"))]
        rep = folder / "_reproduce.json"
        if rep.is_file():
            self.env.note_dependency(str(rep))
            runs = json.loads(rep.read_text(encoding="utf-8")).get("runs", {})
            rrows = [(key, f"{float(r['total_wall_time_s']):.0f}", str(r.get("finished", "")),
                      str(r.get("git_commit") or "")[:10]) for key, r in sorted(runs.items())]
            if rrows:
                out.append(_table(("make reproduce", "sweeps' wall time (s)", "finished", "at commit"), rrows,
                                  (3, 2, 3, 2), classes=("ledger-table", "ledger-summary")))
        return out


def setup(app: Sphinx):
    app.connect("doctree-read", _add_exec_line)
    app.add_directive("notebook-exec-table", NotebookExecTable)
    app.add_directive("sweep-table", SweepTable)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
