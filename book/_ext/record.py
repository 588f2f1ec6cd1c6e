"""Sphinx directive ``computational-record``: what the book was built with.

Usage in a MyST page::

    ```{computational-record}
    ```

It lists the commit (``git rev-parse HEAD``, if the source is a git checkout),
the machine (platform, processor count), Python, and the installed versions of
the packages the book depends on (``requirements.txt``, read with
``importlib.metadata``). The notebooks themselves are executed by nbval in
``make test``; the versions here are those of the environment that built the
HTML.
"""

from __future__ import annotations

import os
import platform
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from docutils import nodes
from sphinx.util.docutils import SphinxDirective


def _requirements(path: Path) -> list[str]:
    names = []
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\s*([A-Za-z0-9_.\-]+)\s*==", line)
        if m:
            names.append(m.group(1))
    return names


def _commit(root: Path) -> str:
    try:
        out = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True,
                             timeout=10, check=True)
        return out.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "not a git checkout"


def _table(rows) -> nodes.table:
    table = nodes.table(classes=["ledger-table", "ledger-summary"])
    group = nodes.tgroup(cols=2)
    table += group
    group += nodes.colspec(colwidth=1)
    group += nodes.colspec(colwidth=2)
    body = nodes.tbody()
    group += body
    for key, value in rows:
        row = nodes.row()
        row += nodes.entry("", nodes.paragraph(text=key))
        row += nodes.entry("", nodes.paragraph("", "", nodes.literal(text=value)))
        body += row
    return table


class ComputationalRecord(SphinxDirective):
    """Render the computational record of the build."""

    has_content = False

    def run(self):
        root = Path(self.env.srcdir)
        req = root / "requirements.txt"
        self.env.note_dependency(str(req))
        rows = [("commit", _commit(root)),
                ("machine", f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores"),
                ("Python", sys.version.split()[0])]
        for name in _requirements(req):
            try:
                rows.append((name, metadata.version(name)))
            except metadata.PackageNotFoundError:
                rows.append((name, "not installed"))
        try:
            rows.append(("etmpc", metadata.version("etmpc")))
        except metadata.PackageNotFoundError:
            pass
        return [_table(rows)]


def setup(app):
    app.add_directive("computational-record", ComputationalRecord)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
