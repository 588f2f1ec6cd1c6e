"""Figures of Chapter 8: the team's paths with heading triangles, positions against time, and
each agent's triggering instants (Figs 8-1 to 8-5).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from ._style import _stem

__all__ = ["plot_agent_triggers", "plot_team_paths", "plot_team_positions"]

#: The colours of the thesis's figures: agent 1 red, agent 2 blue, agent 3 magenta.
AGENT_COLOURS = ("tab:red", "tab:blue", "m", "tab:green", "tab:orange")


def _heading_marker(theta: float) -> list:
    """A narrow triangle pointing along ``theta`` (an equilateral one hides its direction)."""
    c, s = np.cos(theta), np.sin(theta)
    return [(c * x - s * y, s * x + c * y) for x, y in ((1.0, 0.0), (-0.6, 0.45), (-0.6, -0.45), (1.0, 0.0))]


def _colour(n: int) -> str:
    return AGENT_COLOURS[n % len(AGENT_COLOURS)]


def _agents(result):
    agents = getattr(result, "agents", None)
    if not isinstance(agents, Mapping) or not agents:
        raise TypeError("result must be a MultiAgentResult (etmpc.simulate.simulate_agents)")
    return agents


def plot_team_paths(result, targets: Mapping, *, scheme: str, every: int = 10, title: str = "") -> Figure:
    """Fig. 8-1: every agent's path in the plane, a triangle pointing along the heading every ``every`` steps.

    Parameters
    ----------
    result : MultiAgentResult
    targets : mapping of id to (3,) array_like
        The desired states (drawn as crosses).
    scheme : str
        Named in the title (e.g. ``"self-triggered"``).
    every : int
        Steps between triangles.
    """
    agents = _agents(result)
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    for n, (i, r) in enumerate(agents.items()):
        c = _colour(n)
        ax.plot(r.x[:, 0], r.x[:, 1], "-", color=c, linewidth=0.8, label=f"agent {i}")
        for k in range(0, r.x.shape[0], max(1, int(every))):
            ax.plot(r.x[k, 0], r.x[k, 1], marker=_heading_marker(float(r.x[k, 2])), color=c,
                    markersize=7, linestyle="none")
        tgt = np.asarray(targets[i], dtype=float)
        ax.plot(tgt[0], tgt[1], "x", color=c, markersize=9)
    ax.set_xlabel(r"$\chi$ [m]")
    ax.set_ylabel(r"$y$ [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(title or f"Team paths, {scheme} (triangles: heading; x: desired positions)")
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return fig


def plot_team_positions(result, *, scheme: str, title: str = "") -> Figure:
    """Fig. 8-2: ``chi^i`` and ``y^i`` against time for every agent."""
    agents = _agents(result)
    fig, axes = plt.subplots(2, 1, figsize=(6.4, 4.8), sharex=True)
    for n, (i, r) in enumerate(agents.items()):
        for row, ax in enumerate(axes):
            ax.plot(r.t, r.x[:, row], color=_colour(n), label=f"agent {i}")
    axes[0].set_ylabel(r"$\chi^i$ [m]")
    axes[1].set_ylabel(r"$y^i$ [m]")
    axes[1].set_xlabel("time [s]")
    axes[0].legend(loc="best", fontsize="small")
    axes[0].set_title(title or f"Positions against time, {scheme}")
    fig.tight_layout()
    return fig


def plot_agent_triggers(result, *, scheme: str, ids: Sequence | None = None) -> Figure:
    """Figs. 8-3 to 8-5: 1 at a triggering instant (OCP solved, broadcast sent), 0 in open loop."""
    agents = _agents(result)
    ids = list(agents) if ids is None else list(ids)
    fig, axes = plt.subplots(len(ids), 1, figsize=(6.4, 1.6 * len(ids) + 0.6), sharex=True, squeeze=False)
    for _n, (i, ax) in enumerate(zip(ids, axes[:, 0])):
        r = agents[i]
        k = np.arange(r.triggered.size)
        _stem(ax, k, r.triggered.astype(float), _colour(list(agents).index(i)), f"agent {i}")
        ax.set_ylim(-0.1, 1.2)
        ax.set_yticks([0, 1])
        ax.set_ylabel(f"agent {i}")
    axes[-1, 0].set_xlabel("step k")
    axes[0, 0].set_title(f"Triggering instants, {scheme} (1: OCP solved and broadcast)")
    fig.tight_layout()
    return fig
