"""Formatting of printed numbers: rounded on purpose, so nbval compares what matters.

* :func:`fmt_small` prints a quantity at the level of floating-point noise as a
  bound, judged against the quantity's **scale** (a residual of 1e-14 on a matrix
  of size 1e-3 is noise; the same residual on a matrix of size 1e-12 is not);
* :func:`glue_text` hands a rounded number or a short text to the page through
  myst-nb's ``glue``, so that the prose quotes the computation instead of a typed
  number (``{glue:text}`name``` in a markdown cell).
"""

from __future__ import annotations

from typing import Any

__all__ = ["fmt_small", "glue_text"]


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
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"name must be an identifier, got {name!r}")
    text = format(value, spec) if spec is not None else str(value)
    try:
        from IPython import get_ipython
        from myst_nb import glue
    except ImportError:  # pragma: no cover - myst-nb is a book dependency
        return text
    if get_ipython() is not None and type(get_ipython()).__name__ != "TerminalInteractiveShell":
        glue(name, text, display=False)
    return text
