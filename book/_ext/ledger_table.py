"""Sphinx directive ``ledger-table``: render book/ledger/ch*.json as one table.

Usage in a MyST page::

    ```{ledger-table}
    ```

With ``:summary-only:`` it renders the table of counts alone (the book's introduction
opens with it); the entries, and the chapters' anchors, stay on the ledger page.

The directive reads every ``chNN.json`` beside ``thesis/chNN.yaml`` (written by the
chapter notebooks through :class:`etmpc.ledger.Ledger`), validates them with
:func:`etmpc.ledger.validate_ledger` (schema, statuses, completeness; a problem
fails the build, naming the file and the entry) and emits a table of counts per
status and one table of all entries. ``thesis/chNN.yaml`` and the JSON files are
declared as dependencies of the page, so a changed result rebuilds it.

The thesis side is MyST: an entry's ``claim``, ``source`` and a string ``thesis``
value are parsed as inline MyST (``$...$`` math, ``*emphasis*``) with the page's
parser (so the directive belongs on a MyST page, with the ``dollarmath`` extension).
The computed side (``ours``, ``note``) is plain text. Raw HTML is never passed through: an
HTML tag typed in a MyST field (``<script>``) is shown as the text typed, and a link to
a ``javascript:``/``data:`` address as its text. A list of printed numbers keeps their
printed digits (``[0.10, 2.50]``). For the search box of
``book/_js/ledger.js``, which filters on a row's text, each row whose thesis side
holds math also carries it as plain words in a hidden ``span.ledger-search-text``
(MathJax renders ``$\\mu$`` as a glyph, so "mu" would no longer be found otherwise).

The ledger is validated at the start of every build (the ``builder-inited`` event), also
an incremental one in which the ledger page is not read again, so a new or changed broken
``chNN.json`` or ``thesis/chNN.yaml`` fails the build with the file and the entry named
(:class:`LedgerError`, printed without a traceback). A result
file added or removed since the last build makes the ledger page be read again
(``env-get-outdated``).
"""

from __future__ import annotations

import html
import json
import re
from pathlib import Path

from docutils import nodes
from sphinx import addnodes
from sphinx.errors import SphinxError
from sphinx.util.docutils import SphinxDirective

from etmpc.ledger import STATUSES, thesis_files, validate_ledger

LEDGER_PATH = "book/ledger"
_PRINTED = re.compile(r"[-+]?\d+(\.\d*)?")
_SAFE_SCHEMES = ("http", "https", "mailto")


class LedgerError(SphinxError):
    """The reproduction ledger or the savings files are invalid (the message names the file and the entry)."""

    category = "Reproduction ledger error"


def check_ledger(ledger_dir) -> None:
    """Validate a ledger folder: raise :class:`LedgerError` listing every problem (file and entry).

    A folder that does not exist is skipped (a project without a ledger).
    """
    ledger_dir = Path(ledger_dir)
    if ledger_dir.is_dir():
        _, problems = validate_ledger(ledger_dir, require_check=True)
        if problems:
            raise LedgerError(f"the reproduction ledger ({ledger_dir}) is invalid:\n  " + "\n  ".join(problems))


def _result_files(folder: Path) -> tuple[str, ...]:
    """The files the ledger page is made from, as the build sees them (for ``env-get-outdated``)."""
    return tuple(str(p) for p in (*thesis_files(folder), *sorted(folder.glob("ch*.json"))))



def _fmt(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, str):
        return value
    return json.dumps(value, ensure_ascii=False)


def thesis_text(value) -> str:
    """A thesis value that is not a string, as text; printed numbers (their printed text) keep their digits.

    >>> thesis_text(["0.10", "2.50", "as printed"])
    '[0.10, 2.50, "as printed"]'
    """
    if isinstance(value, list):
        return "[" + ", ".join(thesis_text(v) for v in value) + "]"
    if isinstance(value, str):
        return value if _PRINTED.fullmatch(value) else json.dumps(value, ensure_ascii=False)
    return _fmt(value)


def _unsafe(node) -> bool:
    """Raw HTML, or a link to an address that runs code (``javascript:``, ``data:``)."""
    if isinstance(node, nodes.raw):
        return True
    if isinstance(node, nodes.reference):
        m = re.match(r"\s*([A-Za-z][A-Za-z0-9+.-]*):", node.get("refuri", ""))
        return m is not None and m.group(1).lower() not in _SAFE_SCHEMES
    return False


def escape_html(parsed: list) -> list:
    """Parsed inline MyST with raw HTML and unsafe links turned into the text typed (escaped on output)."""
    out = []
    for node in parsed:
        if _unsafe(node):
            out.append(nodes.Text(node.rawsource or node.astext()))
            continue
        if isinstance(node, nodes.Element):
            for sub in list(node.findall(_unsafe)):
                if sub is not node:
                    sub.replace_self(nodes.Text(sub.rawsource or sub.astext()))
        out.append(node)
    return out


def _has_math(value) -> bool:
    return isinstance(value, str) and "$" in value


def plain_text(text: str) -> str:
    r"""A MyST string with ``$...$`` math as plain words, for searching.

    The dollars and backslashes go, the rest stays: ``'$\sigma\lambda_{\min}(Q)$'`` ->
    ``'sigma lambda_{min}(Q)'``, ``'\|x\|'`` -> ``'||x||'``. No TeX is left (no
    ``\begin{..}``, ``\(``, ``$$``) for MathJax or a reader to trip on.
    """
    s = text.replace("$", "").replace("\\|", "||").replace("\\\\", ";")
    s = re.sub(r"\\[,;:! ]", " ", s)                 # TeX spaces
    s = re.sub(r"\\([{}])", r"\1", s)               # \{ \} -> { }
    s = re.sub(r"(?<=[A-Za-z])\\(?=[A-Za-z])", " ", s)  # \sigma\lambda -> sigma lambda
    s = re.sub(r"\\(?=[A-Za-z])", "", s)
    return re.sub(r"\s+", " ", s).strip()


def _search_text(texts) -> nodes.raw:
    """The thesis side of an entry as plain words (:func:`plain_text`), hidden, for ledger.js.

    The row filter of ``book/_js/ledger.js`` matches a row's ``textContent``, where
    MathJax's output has glyphs (``μ``) instead of ``\\mu``: this hidden span keeps
    "mu" findable. ``hidden`` keeps it off the page and out of the accessibility tree.
    """
    text = html.escape(" ".join(plain_text(t) for t in texts), quote=True)
    return nodes.raw("", f'<span class="ledger-search-text" hidden>{text}</span>', format="html")


def _status(status: str) -> nodes.paragraph:
    """The status as a coloured label (class ``ledger-status-<status>``, styled in ledger.css)."""
    para = nodes.paragraph()
    para += nodes.strong(text=status, classes=["ledger-status", f"ledger-status-{status}"])
    return para


def entry_anchor(entry_id: str) -> str:
    """The HTML id of an entry's row: ``ch05.eq5_43`` -> ``ledger-ch05-eq5-43`` (chapter pages link to it)."""
    return nodes.make_id(f"ledger-{entry_id}")


def chapter_anchor(chapter: int) -> str:
    """The HTML id of the first row of a chapter's entries: ``ledger-chapter-5``."""
    return f"ledger-chapter-{chapter}"


def _table(header, rows, widths, classes=("ledger-table",), row_ids=None, widths_given=False) -> nodes.table:
    """A table with a header row; each cell of ``rows`` is a string or a list of nodes.

    With ``widths_given`` the HTML has the relative column ``widths`` (a ``<colgroup>``;
    docutils writes one only for a table of class ``colwidths-given``, a class it
    does not copy into the HTML); otherwise the browser sizes the columns.
    """
    table = nodes.table(classes=[*classes, *(["colwidths-given"] if widths_given else [])])
    group = nodes.tgroup(cols=len(header))
    table += group
    for w in widths:
        group += nodes.colspec(colwidth=w)
    thead = nodes.thead()
    group += thead
    hrow = nodes.row()
    for h in header:
        hrow += nodes.entry("", *([nodes.paragraph(text=h)] if isinstance(h, str) else h))
    thead += hrow
    tbody = nodes.tbody()
    group += tbody
    for i, r in enumerate(rows):
        # One id per element: docutils writes a second id as a <span> inside the <tr>,
        # and the browser moves a <span> out of a table row (to before the table).
        # The row gets the first id; further ids go on its first cell.
        own = list(row_ids[i]) if row_ids else []
        row = nodes.row(ids=own[:1])
        for j, cell in enumerate(r):
            row += nodes.entry("", *([nodes.paragraph(text=cell)] if isinstance(cell, str) else cell),
                               ids=own[1:] if j == 0 else [])
        tbody += row
    return table


class LedgerTable(SphinxDirective):
    """Render the reproduction ledger."""

    has_content = False
    option_spec = {"path": str, "summary-only": lambda arg: True}

    def run(self):
        src_dir = Path(self.env.srcdir)
        folder = src_dir / self.options.get("path", LEDGER_PATH)
        self.env.note_dependency(__file__)  # a change to this directive rebuilds the page
        files = _result_files(folder)
        for f in files:
            self.env.note_dependency(f)
        _ledger_pages(self.env)[self.env.docname] = (str(folder), files)
        entries, problems = validate_ledger(folder, require_check=True)
        if problems:
            raise LedgerError(f"the reproduction ledger ({folder}) is invalid:\n  " + "\n  ".join(problems))
        if "summary-only" in self.options:   # the counts alone (the introduction); the anchors stay on the ledger
            return [self._summary_table(entries)]
        docs = self._chapter_docs()
        std = self.env.get_domain("std")
        for ch in sorted({e["chapter"] for e in entries}):   # {ref}`... <ledger-chapter-5>` from the pages
            std.note_hyperlink_target(chapter_anchor(ch), self.env.docname, chapter_anchor(ch),
                                      f"Chapter {ch} in the reproduction ledger")
        return [self._summary_table(entries), self._entries_table(entries, docs)]

    def _chapter_docs(self) -> dict[int, str]:
        """Chapter number -> the docname of its page (``book/ch05_...``), from the sources found."""
        docs = {}
        for name in sorted(self.env.found_docs):
            stem = name.rsplit("/", 1)[-1]
            if stem[:2] == "ch" and stem[2:4].isdigit() and "_" in stem:
                docs.setdefault(int(stem[2:4]), name)
        return docs

    @staticmethod
    def _summary_table(all_entries) -> nodes.table:
        """Counts by status (rows, each status in its colour) per chapter (columns) and in all.

        Entries whose check is an ``input`` (a value typed from the thesis) or an
        ``identity`` (holds by construction) are not counted: they are listed in
        rows of their own, below the counts.
        """
        chapters = sorted({e["chapter"] for e in all_entries})
        kind = lambda e: (e.get("check") or {}).get("evidence_kind")  # noqa: E731
        entries = [e for e in all_entries if kind(e) not in ("input", "identity")]
        used = [s for s in STATUSES if any(e["status"] == s for e in entries)]
        rows = []
        for s in used:
            rows.append([[_status(s)], *[str(sum(e["status"] == s and e["chapter"] == ch for e in entries))
                                         for ch in chapters], str(sum(e["status"] == s for e in entries))])
        rows.append(["entries counted", *[str(sum(e["chapter"] == ch for e in entries)) for ch in chapters],
                     str(len(entries))])
        for label, test in (("not counted: inputs", lambda e: kind(e) == "input"),
                            ("not counted: identities", lambda e: kind(e) == "identity"),
                            ("evidence kind not declared yet", lambda e: kind(e) is None)):
            rows.append([label, *[str(sum(test(e) and e["chapter"] == ch for e in all_entries)) for ch in chapters],
                         str(sum(test(e) for e in all_entries))])
        header = ["status", *[f"Ch. {ch}" for ch in chapters], "all"]
        return _table(header, rows, (4, *[1] * len(chapters), 1), classes=("ledger-table", "ledger-summary"))

    def _myst(self, text: str) -> list[nodes.Node]:
        """``text`` parsed as inline MyST by the page's parser (a MyST problem is a build warning)."""
        parsed, messages = self.parse_inline(text, lineno=self.lineno)
        return [*escape_html(parsed), *messages]

    def _thesis_cell(self, value) -> list[nodes.Node]:
        """The printed value: a string as inline MyST, anything else (a list, null) as text (:func:`thesis_text`)."""
        if isinstance(value, str):
            return [nodes.paragraph("", "", *self._myst(value))]
        return [nodes.paragraph(text=thesis_text(value))]

    def _entries_table(self, entries, docs: dict[int, str]) -> nodes.table:
        """Four columns that fit the page: entry (id, source, claim), thesis, ours, status and note.

        ``claim``, ``source`` and a string thesis value are inline MyST; ``ours`` and
        the note are plain text.

        Each row has the id :func:`entry_anchor` (the first row of a chapter also
        :func:`chapter_anchor`), and its id links to the chapter's page, to the
        section "Ledger" where the notebook records it.
        """
        rows, ids, seen = [], [], set()
        for e in entries:
            head = nodes.paragraph()
            doc = docs.get(e["chapter"])
            if doc is None:
                head += nodes.strong(text=e["id"])
            else:
                ref = addnodes.pending_xref("", refdomain="std", reftype="doc", reftarget="/" + doc,
                                            refexplicit=True)
                ref += nodes.strong(text=e["id"])
                head += ref
            row_ids = [entry_anchor(e["id"])]
            if e["chapter"] not in seen:
                seen.add(e["chapter"])
                row_ids.append(chapter_anchor(e["chapter"]))
            ids.append(row_ids)
            head += nodes.Text(" — ")
            head += nodes.emphasis("", "", *self._myst(e["source"]))
            status = _status(e["status"])
            ev_kind = (e.get("check") or {}).get("evidence_kind")
            # the kind on the status's line (the row is as tall as its longest cell)
            status += nodes.Text(" ")
            status += nodes.emphasis(text="evidence: ")
            status += nodes.Text(ev_kind if ev_kind else "kind not declared yet")
            note = [nodes.paragraph(text=e["note"])] if e["note"] else []
            reading = e.get("reading")
            if reading:
                para = nodes.paragraph()
                para += nodes.emphasis(text="best reading: ")
                para += nodes.Text(f"{reading['best']} ({reading['summary']})")
                note.append(para)
            entry_cell = [head, nodes.paragraph("", "", *self._myst(e["claim"]))]
            math = [t for t in (e["claim"], e["source"], e["thesis"]) if _has_math(t)]
            if math:
                entry_cell.append(_search_text(math))
            rows.append((entry_cell, self._thesis_cell(e["thesis"]), _fmt(e["ours"]), [status, *note]))
        # The entry column is the widest: MathJax 3 does not break a formula across
        # lines, and the claims hold most of the long ones.
        return _table(("entry", "thesis", "ours", "status"), rows, (5, 2, 2, 4),
                      classes=("ledger-table", "ledger-entries"), row_ids=ids, widths_given=True)


def _ledger_pages(env) -> dict:
    """``docname -> (ledger folder, files)`` of the pages holding the directive (kept in the environment)."""
    if not hasattr(env, "etmpc_ledger_pages"):
        env.etmpc_ledger_pages = {}
    return env.etmpc_ledger_pages


def _validate_at_build_start(app) -> None:
    """``builder-inited``: every build, incremental or not, validates the ledger (``ledger_path``)."""
    check_ledger(Path(app.srcdir) / app.config.ledger_path)


def _outdated(app, env, added, changed, removed) -> list[str]:
    """``env-get-outdated``: a ledger page whose set of files changed (a new ``chNN.json``) is read again."""
    return [doc for doc, (folder, files) in _ledger_pages(env).items()
            if doc not in removed and _result_files(Path(folder)) != tuple(files)]


def _purge(app, env, docname) -> None:
    _ledger_pages(env).pop(docname, None)


def _merge(app, env, docnames, other) -> None:
    _ledger_pages(env).update({d: v for d, v in _ledger_pages(other).items() if d in docnames})


def setup(app):
    app.add_directive("ledger-table", LedgerTable)
    app.add_config_value("ledger_path", LEDGER_PATH, "env")
    app.connect("builder-inited", _validate_at_build_start)
    app.connect("env-get-outdated", _outdated)
    app.connect("env-purge-doc", _purge)
    app.connect("env-merge-info", _merge)
    return {"version": "0.1", "parallel_read_safe": True, "parallel_write_safe": True}
