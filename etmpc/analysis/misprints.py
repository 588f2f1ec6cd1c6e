"""Extraction errors of printed data, generated systematically (for the readings explorer).

The thesis text was extracted from a PDF: a printed number or matrix may have
lost or gained characters. :func:`scalar_misprints` and :func:`matrix_misprints`
generate the plausible variants (a lost or gained minus sign, a lost or doubled
digit, a lost or moved decimal point, transposed digits; a transposed matrix, an
identity read as a matrix of ones and back, a zero read for a one), each
labelled, so that :func:`etmpc.analysis.explore_readings` can try them as an
axis of readings. Misreadings of a matrix's layout (rows or columns exchanged,
the sign of a row, a column or a symmetric pair, off-diagonal entries lost) are
generated too: a matrix typeset in a PDF can lose its structure as well as its
characters.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["matrix_misprints", "scalar_misprints"]


def scalar_misprints(text: str) -> dict[str, float]:
    """Extraction-error variants of a printed scalar, generated systematically.

    The variants: a lost or gained minus sign; each digit lost; each digit
    doubled; the decimal point lost, or moved one place either way; two adjacent
    digits transposed. Labels say what changed; the printed text itself is the
    first entry (``"as printed"``). Duplicated values are kept once (first label).

    Examples
    --------
    >>> v = scalar_misprints("0.98")
    >>> v["as printed"], v["minus sign lost or gained"], v["digit 2 ('9') lost"]
    (0.98, -0.98, 0.8)
    >>> len(v) > 8
    True
    """
    text = str(text).strip()
    try:
        float(text)
    except ValueError as exc:
        raise ValueError(f"not a printed number: {text!r}") from exc
    sign, body = ("-", text[1:]) if text.startswith("-") else ("", text.lstrip("+"))
    out: dict[str, float] = {}

    def add(label: str, candidate: str) -> None:
        try:
            value = float(candidate)
        except ValueError:
            return
        if math.isfinite(value) and value not in out.values():
            out[label] = value

    add("as printed", text)
    add("minus sign lost or gained", body if sign else "-" + body)
    digits = [i for i, ch in enumerate(body) if ch.isdigit()]
    for n, i in enumerate(digits):
        add(f"digit {n + 1} ({body[i]!r}) lost", sign + body[:i] + body[i + 1:])
    for n, i in enumerate(digits):
        add(f"digit {n + 1} ({body[i]!r}) doubled", sign + body[:i] + body[i] + body[i:])
    if "." in body:
        p = body.index(".")
        plain = body.replace(".", "")
        add("decimal point lost", sign + plain)
        for shift in (-1, 1):
            q = p + shift
            if 0 <= q <= len(plain):
                add(f"decimal point moved {'left' if shift < 0 else 'right'}", sign + plain[:q] + "." + plain[q:])
    for a, b in zip(digits, digits[1:]):
        if b == a + 1 and body[a] != body[b]:
            add(f"digits {body[a]}{body[b]} transposed", sign + body[:a] + body[b] + body[a] + body[b + 1:])
    return out


def _entry_text(value: float) -> str:
    text = np.format_float_positional(float(value), trim="-")
    return text[:-1] if text.endswith(".") else text


def _structure_misprints(A: np.ndarray) -> dict[str, np.ndarray]:
    """Misreadings of a matrix's layout: two adjacent rows or columns exchanged, both
    orders reversed, the sign of one row, column or symmetric off-diagonal pair, and
    (square) the off-diagonal entries lost."""
    out: dict[str, np.ndarray] = {}
    r, c = A.shape
    for i in range(r - 1):
        B = A.copy()
        B[[i, i + 1], :] = B[[i + 1, i], :]
        out["rows exchanged" if r == 2 else f"rows {i + 1} and {i + 2} exchanged"] = B
    for j in range(c - 1):
        B = A.copy()
        B[:, [j, j + 1]] = B[:, [j + 1, j]]
        out["columns exchanged" if c == 2 else f"columns {j + 1} and {j + 2} exchanged"] = B
    if r > 1 and c > 1:
        out["rows and columns reversed"] = A[::-1, ::-1].copy()
    for i in range(r if r > 1 else 0):
        B = A.copy()
        B[i, :] *= -1
        out[f"sign of row {i + 1}"] = B
    for j in range(c if c > 1 else 0):
        B = A.copy()
        B[:, j] *= -1
        out[f"sign of column {j + 1}"] = B
    if r == c and r > 1:
        for i in range(r):
            for j in range(i + 1, c):
                B = A.copy()
                B[i, j] *= -1
                B[j, i] *= -1
                out[f"sign of the off-diagonal pair ({i}, {j})"] = B
        out["off-diagonal entries lost"] = np.diag(np.diag(A))
    return out


def matrix_misprints(M, *, entries: bool = True, structure: bool = True) -> dict[str, np.ndarray]:
    """Extraction-error variants of a printed matrix, generated systematically.

    The variants: the matrix as printed; transposed; an identity read as a
    matrix of ones and a matrix of ones read as an identity (where the matrix is
    one of those); with ``structure=True``, misreadings of its layout (two
    adjacent rows or columns exchanged, both orders reversed, the sign of one
    row, one column or one symmetric off-diagonal pair, the off-diagonal entries
    lost); and, with ``entries=True``, every variant of
    :func:`scalar_misprints` applied to one entry at a time (a zero entry also
    read as a 1, a lost character being the likeliest way to print 0).
    Variants equal to an earlier one are kept once, under the earlier label.

    Examples
    --------
    >>> v = matrix_misprints(np.eye(2))
    >>> v["identity read as ones"].tolist()
    [[1.0, 1.0], [1.0, 1.0]]
    """
    A = np.atleast_2d(np.asarray(M, dtype=float))
    out: dict[str, np.ndarray] = {"as printed": A.copy()}

    def add(label: str, B: np.ndarray) -> None:
        if not any(np.array_equal(B, C) for C in out.values()):
            out[label] = B

    add("transposed", A.T.copy())
    if A.shape[0] == A.shape[1]:
        if np.array_equal(A, np.eye(A.shape[0])):
            add("identity read as ones", np.ones_like(A))
        if np.array_equal(A, np.ones_like(A)):
            add("ones read as identity", np.eye(A.shape[0]))
    if structure:
        for label, B in _structure_misprints(A).items():
            add(label, B)
    if entries:
        for idx in np.ndindex(A.shape):
            variants = scalar_misprints(_entry_text(A[idx]))
            if A[idx] == 0:
                variants["zero read for a one"] = 1.0
            for label, value in variants.items():
                if label == "as printed":
                    continue
                B = A.copy()
                B[idx] = value
                add(f"entry {idx}: {label}", B)
    return out
