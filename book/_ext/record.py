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

from ledger_table import _table  # the same folder (Sphinx puts local extensions on sys.path)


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
        cells = [(key, [nodes.paragraph("", "", nodes.literal(text=value))]) for key, value in rows]
        return [_table(("item", "value"), cells, (1, 2), classes=("ledger-table", "ledger-summary"))]


def setup(app):
    app.add_directive("computational-record", ComputationalRecord)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
