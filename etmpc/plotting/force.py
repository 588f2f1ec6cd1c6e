"""Figures of Chapter 9: position, prediction error and contact force of the parallel scheme, and the
two schematics (Figs 9-1 and 9-2) redrawn.

Every function takes computed runs (:class:`~etmpc.examples.ForceRun`-like objects
with ``t``, ``p``, ``force``, ``contact_step``, ``predicted_error``, ``actual_error``)
and returns a Figure. All runs of Chapter 9 are time-triggered (one update per step).
"""

from __future__ import annotations

from typing import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import FancyArrowPatch, Rectangle

from ._style import LINESTYLES

__all__ = ["plot_arm_wall", "plot_contact_force", "plot_force_scheme", "plot_force_tradeoff", "plot_position_contact",
           "plot_prediction_errors"]


def _steps(run) -> np.ndarray:
    return np.arange(run.p.shape[0])


def _klabel(run) -> str:
    return f"step k (dt = {1e3 * run.result.dt:g} ms)"


def plot_position_contact(run, p_desired, *, p_e: float | None = None, title: str = "") -> plt.Figure:
    """Fig. 9-3: ``p_x`` and ``p_y`` against the step ``k``, the desired values and the contact step (dotted).

    ``p_e`` (optional) draws the undeformed wall on the ``x_0`` panel.
    """
    k = _steps(run)
    fig, axes = plt.subplots(2, 1, figsize=(6.4, 4.6), sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("x_0", "y_0"))):
        ax.plot(k, run.p[:, i], color="tab:blue", label=f"$p_{{{name[0]}}}$ (time-triggered, one update per step)")
        ax.axhline(p_desired[i], color="k", ls="--", lw=0.8, label="desired")
        if i == 0 and p_e is not None:
            ax.axhline(p_e, color="tab:gray", ls="-.", lw=0.8, label=f"wall $p_e$ = {p_e:g} m")
        if run.contact_step is not None:
            ax.axvline(run.contact_step, color="tab:red", ls=":", label=f"contact, k = {run.contact_step}")
        ax.set_ylabel(f"position along ${name}$ [m]")
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel(_klabel(run))
    axes[0].set_title(title or "End-effector position")
    fig.tight_layout()
    return fig


def plot_prediction_errors(run, *, title: str = "") -> plt.Figure:
    """Fig. 9-4: ``||e_M(k)||`` (9.10) after the update and ``||x(k) - x^*(k)||`` against ``k``."""
    k = np.arange(run.predicted_error.size)
    fig, ax = plt.subplots(figsize=(6.4, 3.4))
    ax.semilogy(k, np.maximum(run.predicted_error, 1e-16), label="predicted error $\\|e_M(k)\\|$ (9.10)")
    ax.semilogy(k, np.maximum(run.actual_error, 1e-16), ls="--", label="actual error $\\|x(k) - x^*(k)\\|$")
    ax.set_xlabel(_klabel(run))
    ax.set_ylabel("error norm [rad, rad/s]")
    ax.set_title(title or "Predicted and actual state error, gradient NMPC, time-triggered")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_contact_force(runs: Sequence, labels: Sequence[str], f_desired: float, *, title: str = "",
                       colors: Sequence[str] | None = None) -> plt.Figure:
    """Figs 9-5 / 9-6: the contact force ``f_x`` (9.1) of each run against ``k``, with ``f_d`` dotted."""
    runs, labels = list(runs), list(labels)
    if len(runs) != len(labels) or not runs:
        raise ValueError(f"need one label per run: {len(runs)} runs, {len(labels)} labels")
    colors = list(colors) if colors is not None else ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for i, (r, lab) in enumerate(zip(runs, labels)):
        ax.plot(_steps(r), r.force[:, 0], color=colors[i % len(colors)], ls=LINESTYLES[i % len(LINESTYLES)],
                label=lab)
    ax.axhline(f_desired, color="k", ls=":", lw=1, label=f"$f_d$ = {f_desired:g} N")
    ax.set_xlabel(_klabel(runs[0]))
    ax.set_ylabel("contact force $f_x$ [N]")
    ax.set_title(title or "Contact force (time-triggered)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def _box(ax, xy, text, w=1.6, h=0.7):
    ax.add_patch(Rectangle((xy[0] - w / 2, xy[1] - h / 2), w, h, fill=False, lw=1.2))
    ax.text(*xy, text, ha="center", va="center", fontsize=8)


def _arrow(ax, a, b, text="", off=(0, 0.15)):
    ax.add_patch(FancyArrowPatch(a, b, arrowstyle="-|>", mutation_scale=10, lw=1))
    if text:
        ax.text((a[0] + b[0]) / 2 + off[0], (a[1] + b[1]) / 2 + off[1], text, ha="center", fontsize=8)


def plot_force_scheme() -> plt.Figure:
    """Fig. 9-1 redrawn: PI force loop (9.2)-(9.3) in parallel with the NMPC position loop, (9.4)."""
    fig, ax = plt.subplots(figsize=(8, 3.2))
    _box(ax, (1.0, 2.0), "$f_d$")
    _box(ax, (3.2, 2.0), "PI (9.3)\n$p_c = K_F\\Delta f + K_I\\int\\Delta f$", w=2.4)
    ax.add_patch(plt.Circle((5.2, 2.0), 0.2, fill=False))
    ax.text(5.2, 2.0, "+", ha="center", va="center")
    _box(ax, (5.2, 3.4), "$p_d$", w=0.8, h=0.5)
    _box(ax, (7.2, 2.0), "IK, $u^*$\n$x^* = [q_r, 0]$", w=1.6)
    _box(ax, (9.4, 2.0), "gradient NMPC\n(9.9)-(9.13)", w=1.8)
    _box(ax, (11.6, 2.0), "arm (9.6)\n+ wall (9.1)", w=1.6)
    _arrow(ax, (1.8, 2.0), (2.0, 2.0))
    _arrow(ax, (4.4, 2.0), (5.0, 2.0), "$p_c$")
    _arrow(ax, (5.2, 3.15), (5.2, 2.2))
    _arrow(ax, (5.4, 2.0), (6.4, 2.0), "$p_r$ (9.4)")
    _arrow(ax, (8.0, 2.0), (8.5, 2.0))
    _arrow(ax, (10.3, 2.0), (10.8, 2.0), "$\\tau$")
    ax.plot([12.4, 12.9, 12.9, 3.2, 3.2], [2.0, 2.0, 0.4, 0.4, 1.55], color="k", lw=1)
    ax.text(8.0, 0.5, "measured force $f$, $\\Delta f = f_d - f$ (9.2)", ha="center", fontsize=8)
    ax.plot([12.6, 12.6, 9.4, 9.4], [2.0, 1.0, 1.0, 1.65], color="k", lw=1, ls="--")
    ax.text(11.0, 1.1, "state $x = [q, \\dot q]$", ha="center", fontsize=8)
    ax.set_xlim(0, 13.4)
    ax.set_ylim(0, 4)
    ax.axis("off")
    ax.set_title("Parallel force/position scheme with the gradient NMPC (redrawn)")
    fig.tight_layout()
    return fig


def plot_arm_wall(robot, q_init, q_desired, p_e: float, p_init, p_desired) -> plt.Figure:
    """Fig. 9-2 redrawn: the arm at ``p_init`` and ``p_desired``, and the wall at ``x_0 = p_e``."""
    from ..models.compliant import end_effector

    fig, ax = plt.subplots(figsize=(5, 4))
    for q, style, lab in ((q_init, "-", "initial"), (q_desired, "--", "desired")):
        elbow = np.array([robot.l1 * np.sin(q[0]), -robot.l1 * np.cos(q[0])])
        tip = end_effector(q, robot)
        ax.plot([0, elbow[0], tip[0]], [0, elbow[1], tip[1]], ls=style, marker="o", color="tab:blue", label=lab)
    ax.axvspan(p_e, p_e + 0.3, color="tab:gray", alpha=0.4, label=f"compliant wall, $p_e$ = {p_e} m")
    ax.plot(*p_init, "k^")
    ax.annotate("$(p_x, p_y)_{initial}$", p_init, xytext=(-70, 10), textcoords="offset points", fontsize=8)
    ax.plot(*p_desired, "rx")
    ax.annotate("$(p_x, p_y)_{desired}$", p_desired, xytext=(-70, -18), textcoords="offset points", fontsize=8)
    ax.plot(0, 0, "ks", ms=8)
    ax.annotate("", xy=(0.5, -0.6), xytext=(0.5, -0.2), arrowprops=dict(arrowstyle="-|>"))
    ax.text(0.55, -0.45, "g", fontsize=9)
    ax.set_xlabel("$x_0$ [m]")
    ax.set_ylabel("$y_0$ [m]")
    ax.set_aspect("equal")
    ax.set_xlim(-0.3, 2.2)
    ax.set_ylim(-0.8, 1.2)
    ax.legend(fontsize=7, loc="lower left")
    ax.set_title("Two-link arm and the wall (redrawn)")
    fig.tight_layout()
    return fig


def plot_force_tradeoff(rows, *, title: str = "") -> plt.Figure:
    """Solves saved [%] against the RMS force error lost [N] (event-triggered vs the periodic run).

    ``rows``: the :class:`~etmpc.examples.compliant_event.TradeoffRow` of
    :func:`~etmpc.examples.compliant_event.tradeoff` (Chapter 10's event-based
    force scheme). One marker per event rule and stiffness; the periodic
    (time-triggered) scheme of each stiffness is the origin.
    """
    base = {r.k_f: r.metrics for r in rows if r.rule == "periodic"}
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    markers = ("o", "s", "^", "D", "v")
    for i, k_f in enumerate(sorted(base)):
        ev = [r for r in rows if r.k_f == k_f and r.rule != "periodic"]
        x = [100 * r.metrics.saved for r in ev]
        y = [r.metrics.rms_force_error - base[k_f].rms_force_error for r in ev]
        ax.plot(x, y, markers[i % len(markers)], label=f"event-triggered, k_f = {k_f:g} N/m", alpha=0.8)
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.plot([0], [0], "k*", ms=10, label="time-triggered (every step)")
    ax.set_xlabel("position-NMPC updates saved [% of steps]")
    ax.set_ylabel("RMS force error, event minus periodic [N]")
    ax.set_title(title or "Event-based parallel force scheme: solves saved vs tracking lost")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
