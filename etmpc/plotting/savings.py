"""Figures of the thesis's savings: OCP solves saved against closed-loop cost lost.

Each function takes the rows of :func:`etmpc.ledger.load_savings` (one
:class:`~etmpc.ledger.SavingsRow` per example and scheme, written by the chapter
notebooks to ``book/results/chNN.json``) and returns a ``Figure``. A point is one
row: the fraction of the baseline's OCP solves that the scheme saved (at the
medians over seeds) against its closed-loop cost ratio to the baseline; the bars
are the ``[min, max]`` over seeds. Nothing is computed here that a page would
need to print: :func:`etmpc.ledger.savings_points` gives the numbers behind the points.
"""

from __future__ import annotations

from typing import Sequence

import matplotlib.pyplot as plt
from matplotlib.figure import Figure
from matplotlib.ticker import NullFormatter, ScalarFormatter

from ..ledger.savings import SavingsPoint, SavingsRow, savings_points

__all__ = ["plot_savings", "plot_savings_by_chapter"]

_MARKERS = "osD^v<>ph*"


def _draw(ax, points: list[SavingsPoint], colour_of, marker_of, label_of, *, log: bool = True) -> None:
    for p in points:
        x, y = 100 * p.saved[0], p.cost_ratio[0]
        xerr = [[100 * (p.saved[0] - p.saved[1])], [100 * (p.saved[2] - p.saved[0])]]
        yerr = [[p.cost_ratio[0] - p.cost_ratio[1]], [p.cost_ratio[2] - p.cost_ratio[0]]]
        ax.errorbar([x], [y], xerr=xerr, yerr=yerr, fmt=marker_of(p), color=colour_of(p), ms=6,
                    capsize=2, lw=1, label=label_of(p), mfc="none" if p.seeds == 1 else colour_of(p))
    ax.axhline(1.0, color="0.5", lw=0.8, ls="--")
    if log:   # ratios: 2x worse and 2x better are equally far from 1
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(NullFormatter())
    ax.set_xlim(-5, 105)
    ax.set_xlabel("OCP solves saved against the baseline (%)")
    ax.set_ylabel("cost ratio, scheme / baseline" + (" (log)" if log else ""))
    ax.grid(True, alpha=0.3)


def plot_savings(rows: Sequence[SavingsRow], *, title: str = "") -> Figure:
    """All chapters in one plot: solves saved (x) against cost ratio (y, log scale), a colour per chapter.

    A filled marker is a median over seeds (bars: ``[min, max]``), an open one a
    single nominal run. The dashed line is a cost ratio of 1 (no cost lost).
    """
    points = savings_points(rows)
    chapters = sorted({p.chapter for p in points})
    cmap = plt.get_cmap("tab10")
    colour = {ch: cmap(i % 10) for i, ch in enumerate(chapters)}
    marker = {ch: _MARKERS[i % len(_MARKERS)] for i, ch in enumerate(chapters)}
    fig, ax = plt.subplots(figsize=(7.5, 4.8), layout="constrained")
    seen: set[int] = set()

    def label_of(p):
        if p.chapter in seen:
            return None
        seen.add(p.chapter)
        return f"Chapter {p.chapter}"

    _draw(ax, points, lambda p: colour[p.chapter], lambda p: marker[p.chapter], label_of)
    ax.legend(fontsize=8, ncol=2, loc="best")
    ax.set_title(title or "The thesis's examples: solves saved against cost lost (one point per example "
                 "and scheme)", fontsize=9)
    return fig


def plot_savings_by_chapter(rows: Sequence[SavingsRow], *, ncols: int = 2, title: str = "") -> Figure:
    """One panel per chapter, each point one (example, scheme) row, numbered as in the chapter's rows.

    The legend of each panel names the rows by number (``1: scheme | example``),
    shortened to stay inside the panel. A panel's cost axis is logarithmic
    only where its ratios span more than a factor 3.
    """
    points = savings_points(rows)
    if isinstance(ncols, bool) or not isinstance(ncols, int) or ncols < 1:
        raise ValueError(f"ncols must be a positive int, got {ncols!r}")
    chapters = sorted({p.chapter for p in points})
    ncols = min(ncols, len(chapters))
    nrows = -(-len(chapters) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(7.5, 3.3 * nrows), layout="constrained", squeeze=False)
    cmap = plt.get_cmap("tab10")
    for ax, ch in zip(axes.flat, chapters):
        pts = [p for p in points if p.chapter == ch]
        index = {id(p): i for i, p in enumerate(pts)}
        lo = min(p.cost_ratio[1] for p in pts)
        hi = max(p.cost_ratio[2] for p in pts)
        _draw(ax, pts, lambda p, index=index: cmap(index[id(p)] % 10),
              lambda p, index=index: _MARKERS[index[id(p)] % len(_MARKERS)],
              lambda p, index=index: f"{index[id(p)] + 1}: {_short(p.scheme + ' | ' + p.example)}", log=hi / lo > 3.0)
        ax.set_title(f"Chapter {ch}", fontsize=9)
        ax.legend(fontsize=6, loc="best")
        ax.xaxis.label.set_size(8)
        ax.yaxis.label.set_size(8)
    for ax in list(axes.flat)[len(chapters):]:
        ax.set_visible(False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def _short(text: str, width: int = 46) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."
