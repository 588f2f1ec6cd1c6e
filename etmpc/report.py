"""Formatting of printed numbers: rounded on purpose, so nbval compares what matters.

* :func:`fmt_small` prints a quantity at the level of floating-point noise as a
  bound, judged against the quantity's **scale** (a residual of 1e-14 on a matrix
  of size 1e-3 is noise; the same residual on a matrix of size 1e-12 is not);
* :func:`glue_text` hands a rounded number or a short text to the page through
  myst-nb's ``glue``, so that the prose quotes the computation instead of a typed
  number (``{glue:text}`name``` in a markdown cell);
* :class:`ResultsTable` shows a small table of formatted results as an HTML
  table in the book and as aligned text elsewhere (a Markdown table in a cell's
  output reaches the reader as raw ``| --- |`` text: myst-nb renders Markdown
  outputs as CommonMark, which has no tables).
"""

from __future__ import annotations

import html
from dataclasses import dataclass
from typing import Any, Sequence

__all__ = ["ResultsTable", "fmt_small", "glue_table", "glue_text"]


def fmt_small(value: float, *, scale: float = 1.0, rel_floor: float = 1e-12, floor: float | None = None,
              spec: str = ".1e") -> str:
    """Format ``value`` with ``spec``, or as ``"< bound"`` when it is noise at its scale.

    The bound is ``rel_floor * scale``: ``scale`` is the size of the quantity the
    value is measured against (the norm of the matrix whose residual it is, the
    initial state's norm for a final state). ``floor`` gives an absolute bound
    instead (for quantities with their own units, e.g. a constraint excursion in
    metres).

    Examples
    --------
    >>> fmt_small(3.2e-5)
    '3.2e-05'
    >>> fmt_small(8.5e-20)
    '< 1e-12'
    >>> fmt_small(2e-14, scale=1e-3)          # not noise for a quantity of size 1e-3
    '2.0e-14'
    >>> fmt_small(2e-16, scale=1e-3)
    '< 1e-15'
    """
    value, scale = float(value), abs(float(scale))
    if floor is None:
        if not (rel_floor > 0 and scale > 0):
            raise ValueError(f"need rel_floor > 0 and scale > 0, got {rel_floor!r}, {scale!r}")
        bound = rel_floor * scale
    else:
        if not floor > 0:
            raise ValueError(f"floor must be > 0, got {floor!r}")
        bound = float(floor)
    if abs(value) < bound:
        return f"< {bound:.0e}"
    return format(value, spec)


def glue_text(name: str, value: Any, spec: str | None = None) -> str:
    """Glue ``value`` (formatted with ``spec``) under ``name`` for the page's prose; return the text.

    The glued object is the *formatted string*, so the notebook's stored output
    (which nbval compares) holds exactly what the page shows. Outside a Jupyter
    kernel (no myst-nb, or a plain Python session) only the text is returned.

    Examples
    --------
    >>> glue_text("mu", 0.35683, ".4f")
    '0.3568'
    """
    text = format(value, spec) if spec is not None else str(value)
    _glue(name, text)
    return text


def _glue(name: str, obj: Any) -> None:
    """myst-nb's ``glue(name, obj, display=False)`` inside a notebook kernel; nothing elsewhere."""
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"name must be an identifier, got {name!r}")
    try:
        from IPython import get_ipython
        from myst_nb import glue
    except ImportError:  # pragma: no cover - myst-nb is a book dependency
        return
    if get_ipython() is not None and type(get_ipython()).__name__ != "TerminalInteractiveShell":
        glue(name, obj, display=False)


def glue_table(name: str, table: "ResultsTable") -> "ResultsTable":
    """Glue ``table`` under ``name`` (``{glue} name`` in a markdown cell shows it); return it.

    Outside a Jupyter kernel only the table is returned.
    """
    if not isinstance(table, ResultsTable):
        raise TypeError(f"table must be a ResultsTable, got {type(table).__name__}")
    _glue(name, table)
    return table


@dataclass(frozen=True)
class ResultsTable:
    """A small table of already formatted results: HTML in the book, aligned text in a terminal.

    Cells are plain text (no TeX: write ``∫F dt``, ``α``), escaped for HTML.

    Parameters
    ----------
    header : sequence of str
        The column titles; the first column names the rows.
    rows : sequence of sequence of str
        One entry per column in each row.

    Raises
    ------
    ValueError
        If a row has another number of cells than the header, or the table is empty.

    Examples
    --------
    >>> t = ResultsTable(("scheme", "solves"), [("periodic", "60"), ("event", "51")])
    >>> print(t)
    scheme    solves
    --------  ------
    periodic  60
    event     51
    >>> t.as_dict()
    {'periodic': {'solves': '60'}, 'event': {'solves': '51'}}
    """

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def __init__(self, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
        head = tuple(str(h) for h in header)
        body = tuple(tuple(str(c) for c in row) for row in rows)
        if not head:
            raise ValueError("header is empty: give at least the column that names the rows")
        for i, row in enumerate(body):
            if len(row) != len(head):
                raise ValueError(f"rows[{i}] has {len(row)} cells, the header {len(head)}: {row!r}")
        object.__setattr__(self, "header", head)
        object.__setattr__(self, "rows", body)

    def __str__(self) -> str:
        widths = [max(len(r[j]) for r in (self.header, *self.rows)) for j in range(len(self.header))]
        def line(cells):
            return "  ".join(c.ljust(w) for c, w in zip(cells, widths)).rstrip()
        return "\n".join([line(self.header), line(["-" * w for w in widths]),
                          *(line(r) for r in self.rows)])

    def _repr_pretty_(self, p: Any, cycle: bool) -> None:  # IPython's text form
        p.text(str(self))

    def _repr_html_(self) -> str:
        def cells(tag, row):
            return "".join(f"<{tag}>{html.escape(c)}</{tag}>" for c in row)
        body = "".join(f"<tr>{cells('td', r)}</tr>" for r in self.rows)
        return (f'<table class="etmpc-results"><thead><tr>{cells("th", self.header)}</tr></thead>'
                f"<tbody>{body}</tbody></table>")

    def as_dict(self) -> dict[str, dict[str, str]]:
        """``{row name: {column title: cell}}`` (for the ledger's JSON)."""
        return {r[0]: dict(zip(self.header[1:], r[1:])) for r in self.rows}
