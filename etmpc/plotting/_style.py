"""Line styles and colours of the triggering schemes (internal).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from .._validation import as_array

__all__ = []


LINESTYLES = ("-", "--", ":", "-.")


SCHEME_STYLE = {
    "time-triggered": dict(color="tab:gray", marker="o"),
    "event-triggered": dict(color="tab:red", marker="x"),
    "self-triggered": dict(color="tab:blue", marker="+"),
}


def _style(name: str) -> dict:
    for key, style in SCHEME_STYLE.items():
        if name.startswith(key):
            return style
    return dict(color="tab:green", marker=".")


def _stem(ax, k, values, color, label):
    markerline, stemlines, baseline = ax.stem(k, values, linefmt="-", markerfmt="o", basefmt=" ", label=label)
    plt.setp(stemlines, color=color, linewidth=1)
    plt.setp(markerline, color=color, markersize=3)
    return markerline


def _series(**arrays) -> list[np.ndarray]:
    """The named arrays as 1-D float arrays of one length (NaN allowed: gaps in a curve)."""
    out = [as_array(name, a, 1, finite=False) for name, a in arrays.items()]
    if len({a.size for a in out}) > 1:
        sizes = ", ".join(f"{name} {a.size}" for name, a in zip(arrays, out))
        raise ValueError(f"{', '.join(arrays)} must have one length, got {sizes}")
    return out


def _runs(results, labels, *, optional: bool = False) -> tuple[list, list]:
    """``results`` (a non-empty sequence of runs) and one label per run (their rule names if optional)."""
    results = list(results)
    if not results:
        raise ValueError("results must hold at least one run")
    if labels is None and optional:
        labels = [r.rule for r in results]
    labels = list(labels)
    if len(labels) != len(results):
        raise ValueError(f"labels must have one entry per run: {len(results)} runs, {len(labels)} labels")
    return results, labels
