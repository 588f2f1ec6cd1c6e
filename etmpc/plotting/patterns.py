"""Figures of the inter-event patterns of :mod:`etmpc.analysis.sampling_patterns` (Chapter 10, ESIS).

Each function takes a computed survey or sweep and returns a ``Figure``;
nothing is computed here that a notebook would need to print.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from .._validation import check_instance, positive_int
from ..analysis.sampling_patterns import NO_CYCLE, NON_PERIODIC, NOT_CONVERGED, PatternSurvey, PatternSweep

__all__ = ["plot_direction_map", "plot_pattern_histogram", "plot_pattern_sweep"]

_SCHEME = {"event": "event-triggered (2.16)", "self": "self-triggered (2.23)-(2.24)"}
_SHORT = 24   # characters of a pattern label shown in a legend


def _short(label: str) -> str:
    return label if len(label) <= _SHORT else label[:_SHORT] + "..."


def _colours(labels) -> dict[str, object]:
    """A colour per label: patterns in tab10 order, the non-periodic labels in grey shades."""
    greys = {NO_CYCLE: "0.6", NOT_CONVERGED: "0.8", "no event": "k", "origin reached": "0.3"}
    out, i = {}, 0
    cmap = plt.get_cmap("tab10")
    for lab in labels:
        if lab in greys:
            out[lab] = greys[lab]
        else:
            out[lab] = cmap(i % 10)
            i += 1
    return out


def plot_direction_map(survey: PatternSurvey, *, title: str = "") -> Figure:
    """2-D: the angle of ``x(k_i)`` against its inter-event time (polar) and against the next angle.

    Left, polar: angle ``theta`` of the start direction, radius ``tau(d)``,
    the colour the pattern its sequence settles on. Right: the induced circle
    map ``theta -> theta'`` (angle of ``x(k_{i+1})``), same colours, with the
    directions ``+-v`` of the cycles marked.

    Raises
    ------
    ValueError
        If the survey is not of a 2-D system.
    """
    check_instance("survey", survey, PatternSurvey)
    D = survey.directions
    if D.shape[1] != 2:
        raise ValueError(f"plot_direction_map needs a 2-D system, got directions in R^{D.shape[1]}; "
                         "use plot_pattern_histogram")
    basins = survey.basins()
    col = _colours(basins)
    th = np.mod(np.arctan2(D[:, 1], D[:, 0]), 2 * np.pi)
    nxt = survey.sequences.directions[:, 1, :]
    th1 = np.mod(np.arctan2(nxt[:, 1], nxt[:, 0]), 2 * np.pi)
    labels = np.array(survey.labels)
    fig = plt.figure(figsize=(6.9, 3.6), layout="constrained")
    ax0 = fig.add_subplot(1, 2, 1, projection="polar")
    ax1 = fig.add_subplot(1, 2, 2)
    for lab, frac in basins.items():
        m = labels == lab
        name = f"{_short(lab)} ({frac:.0%})"
        ax0.scatter(th[m], survey.first_times[m], s=6, color=col[lab], label=name)
        ax1.scatter(np.degrees(th[m]), np.degrees(th1[m]), s=4, color=col[lab], label=name)
    for c in survey.cycles:
        a = np.mod(np.arctan2(c.direction[1], c.direction[0]), 2 * np.pi)
        for ang in (a, np.mod(a + np.pi, 2 * np.pi)):
            ax0.plot([ang, ang], [0, max(c.pattern)], color=col.get(c.label, "k"), linewidth=1.5)
            ax1.axvline(np.degrees(ang), color=col.get(c.label, "k"), linestyle=":", linewidth=1)
    r_top = int(np.max(survey.first_times, initial=1))
    ax0.set_rlim(0, r_top + 0.5)
    ax0.set_rticks(range(1, r_top + 1))   # inter-event times are whole steps
    ax0.set_rlabel_position(90)
    ax0.set_xlabel(r"angle of $x(k_i)$")
    ax0.set_title(r"radius: inter-event time $\tau$ [steps] vs angle of $x(k_i)$", fontsize="small")
    ax1.plot([0, 360], [0, 360], color="k", linewidth=0.6)
    ax1.set_xlim(0, 360)
    ax1.set_ylim(0, 360)
    ax1.set_xlabel(r"angle of $x(k_i)$ [deg]")
    ax1.set_ylabel(r"angle of $x(k_{i+1})$ [deg]")
    ax1.set_title("direction map (dotted: cycle directions)", fontsize="small")
    ax1.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize="x-small", title="pattern (basin)",
               title_fontsize="x-small", markerscale=2)
    fig.suptitle(title or f"{_SCHEME[survey.rule]}: inter-event time and next direction, "
                          f"mu = {survey.sequences.mu:.4g}")
    return fig


def plot_pattern_histogram(survey: PatternSurvey, *, title: str = "", max_bars: int = 12) -> Figure:
    """Any dimension: the basins of the patterns (bars), and the mean inter-event time per direction.

    Left: the fraction of the sampled start directions per pattern (the
    ``max_bars - 1`` largest, the rest pooled). Right: histogram of each
    direction's mean inter-event time over the survey window.
    """
    check_instance("survey", survey, PatternSurvey)
    max_bars = positive_int("max_bars", max_bars)
    basins = survey.basins()
    items = list(basins.items())
    if len(items) > max_bars:
        rest = sum(v for _, v in items[max_bars - 1:])
        items = items[:max_bars - 1] + [(f"{len(basins) - max_bars + 1} other patterns", rest)]
    col = _colours([k for k, _ in items])
    fig, (a0, a1) = plt.subplots(1, 2, figsize=(6.9, 3.0), layout="constrained")
    y = np.arange(len(items))
    a0.barh(y, [v for _, v in items], color=[col[k] for k, _ in items])
    a0.set_yticks(y, [_short(k) for k, _ in items], fontsize="x-small")
    a0.invert_yaxis()
    a0.set_xlabel(f"fraction of {len(survey.labels)} sampled directions")
    a0.set_title("periodic inter-event pattern reached (basin)", fontsize="small")
    means = survey.window_means()
    a1.hist(means[np.isfinite(means)], bins=40, color="tab:red")
    a1.set_xlabel(f"mean inter-event time over the last {survey.window} events [steps]")
    a1.set_ylabel("directions")
    a1.set_title("mean inter-event time per start direction", fontsize="small")
    fig.suptitle(title or f"{_SCHEME[survey.rule]}: patterns of sampled directions in "
                          f"R^{survey.directions.shape[1]}, mu = {survey.sequences.mu:.4g}")
    return fig


def plot_pattern_sweep(sweep: PatternSweep, *, xlabel: str = r"threshold $\mu$ in $\|e\| \leq \mu\|x\|$",
                       marks: dict[str, float] | None = None, title: str = "") -> Figure:
    """The patterns over a sweep of ``mu``: the mean inter-event time of each (marker area ~ basin).

    Top: each pattern found at a ``mu`` at the height of its mean inter-event
    time; grey dots the window means of the directions on no pattern. Bottom:
    the fraction of directions on a periodic pattern. ``marks`` draws
    vertical lines (e.g. the ``mu`` of the thesis's ``sigma``).
    """
    check_instance("sweep", sweep, PatternSweep)
    fig, (a0, a1) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, layout="constrained",
                                 gridspec_kw={"height_ratios": [3, 1]})
    means = sweep.window_means()
    for mu, s, wm in zip(sweep.mus, sweep.surveys, means):
        labels = np.array(s.labels)
        grey = wm[np.isin(labels, NON_PERIODIC) & np.isfinite(wm)]
        if grey.size:
            a0.scatter(np.full(grey.size, mu), grey, s=1, color="0.6")
        for lab, frac in s.basins().items():
            if lab in (*NON_PERIODIC, "no event", "origin reached"):
                continue
            c = s.cycle(lab)
            a0.scatter([mu], [c.mean_time], s=8 + 120 * frac, color="tab:red" if c.multiplier < 1 else "tab:blue",
                       edgecolor="k", linewidth=0.3, zorder=3)
    a0.scatter([], [], s=40, color="tab:red", edgecolor="k", label="pattern, attracting cycle")
    a0.scatter([], [], s=40, color="tab:blue", edgecolor="k", label="pattern, cycle not attracting")
    a0.scatter([], [], s=4, color="0.6", label="no periodic pattern: window mean")
    a1.plot(sweep.mus, sweep.periodic_fractions, marker=".", color="tab:red")
    for i, (lab, v) in enumerate((marks or {}).items()):
        for ax in (a0, a1):
            ax.axvline(v, linestyle="--", color=f"C{i + 2}", label=lab if ax is a0 else None)
    a0.set_ylabel("mean inter-event time [steps]")
    a0.legend(loc="best", fontsize="x-small")
    a1.set_ylabel("periodic fraction")
    a1.set_ylim(-0.05, 1.05)
    a1.set_xlabel(xlabel)
    rule = sweep.surveys[0].rule if sweep.surveys else "event"
    a0.set_title(title or f"{_SCHEME[rule]}: inter-event patterns against the threshold")
    return fig
