"""Line styles and colours of the triggering schemes (internal).
"""

from __future__ import annotations

import matplotlib.pyplot as plt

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
