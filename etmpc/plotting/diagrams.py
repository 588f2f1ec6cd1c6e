"""The thesis's diagrams, redrawn with matplotlib patches: Figs 1-1 to 1-4, 3-1, 3-2 and 4-1.

The thesis draws these figures as diagrams, not as results: the MPC idea
(Fig. 1-1), the time- and event-triggered loops (Figs 1-2, 1-3), the event-based
MPC idea (Fig. 1-4) and its Chapter 3 form (Fig. 3-1), the cost decrease behind
the triggering rule (Fig. 3-2) and the team of agents (Fig. 4-1). The extracted
text holds only their captions and the surrounding paragraphs, so each drawing is
rebuilt from those; the docstrings say what is schematic.

Every function returns a ``Figure`` and changes no global matplotlib setting.
Block diagrams are drawn on hidden axes in a fixed canvas; the time pictures use
real axes whose ticks carry the symbolic time steps (``k``, ``t_i``, ...) and no
numeric values: their curves are made-up illustrative shapes, not computed data.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Hashable, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

from .._validation import int_in_range, positive_int
from .agents import AGENT_COLOURS

__all__ = [
    "draw_agent_team",
    "draw_cost_decrease",
    "draw_event_based_mpc",
    "draw_event_triggered_loop",
    "draw_event_triggered_nmpc",
    "draw_receding_horizon",
    "draw_time_triggered_loop",
]

#: Width of every diagram [in]: the book's content column at 100 dpi.
WIDTH = 7.0
#: Font size of block and arrow texts [pt].
FONT = 9
#: Colours: the prediction, the actual (measured) trajectory, what is applied, what is discarded.
PREDICTED, ACTUAL, APPLIED, DISCARDED = "tab:blue", "k", "tab:red", "0.6"
#: A white box behind a label, so that the line it sits on does not cross the letters.
_LABEL_BOX = dict(boxstyle="round,pad=0.15", facecolor="white", edgecolor="none")


# --------------------------------------------------------------------------- shared drawing helpers


@dataclass(frozen=True)
class _Box:
    """A block drawn at centre ``(x, y)``, ``w`` wide and ``h`` high (canvas units)."""

    x: float
    y: float
    w: float
    h: float
    patch: FancyBboxPatch

    @property
    def left(self) -> tuple[float, float]:
        return (self.x - self.w / 2, self.y)

    @property
    def right(self) -> tuple[float, float]:
        return (self.x + self.w / 2, self.y)

    @property
    def top(self) -> tuple[float, float]:
        return (self.x, self.y + self.h / 2)

    @property
    def bottom(self) -> tuple[float, float]:
        return (self.x, self.y - self.h / 2)


def _canvas(width: float, height: float) -> tuple[Figure, Axes]:
    """A figure ``WIDTH`` inches wide holding one hidden axes of ``width x height`` canvas units."""
    fig = plt.figure(figsize=(WIDTH, WIDTH * height / width))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(0, width)
    ax.set_ylim(0, height)
    ax.set_aspect("equal")
    ax.axis("off")
    return fig, ax


def _heading(ax: Axes, text: str) -> None:
    """The title of a canvas diagram, inside its (hidden) axes, at the top."""
    x0, x1 = ax.get_xlim()
    ax.text((x0 + x1) / 2, ax.get_ylim()[1] - 0.08, text, ha="center", va="top", fontsize=FONT + 1)


def _block(ax: Axes, xy: tuple[float, float], text: str, w: float, h: float, *, color: str = "k",
           dashed: bool = False, fontsize: float = FONT) -> _Box:
    """A rounded block with centred (possibly multi-line) text."""
    patch = FancyBboxPatch((xy[0] - w / 2, xy[1] - h / 2), w, h, boxstyle="round,pad=0,rounding_size=0.12",
                           facecolor="white", edgecolor=color, linewidth=1.3, linestyle="--" if dashed else "-",
                           zorder=2)
    ax.add_patch(patch)
    ax.text(xy[0], xy[1], text, ha="center", va="center", fontsize=fontsize, zorder=3)
    return _Box(float(xy[0]), float(xy[1]), float(w), float(h), patch)


def _label(ax: Axes, xy: tuple[float, float], text: str, *, ha: str = "center", va: str = "center",
           color: str = "k", fontsize: float = FONT) -> None:
    ax.text(xy[0], xy[1], text, ha=ha, va=va, color=color, fontsize=fontsize, bbox=_LABEL_BOX, zorder=4)


def _arrow(ax: Axes, points: Sequence[tuple[float, float]], *, dashed: bool = False, color: str = "k",
           both: bool = False, patchA=None, patchB=None) -> None:
    """A polyline through ``points`` with an arrowhead at the end (and the start if ``both``)."""
    pts = [tuple(map(float, p)) for p in points]
    style = dict(color=color, linewidth=1.2, linestyle="--" if dashed else "-")
    for a, b in zip(pts[:-2], pts[1:-1]):
        ax.plot([a[0], b[0]], [a[1], b[1]], solid_capstyle="butt", zorder=1, **style)
    head = "<|-|>" if both else "-|>"
    ax.add_patch(FancyArrowPatch(pts[-2], pts[-1], arrowstyle=head, mutation_scale=12, shrinkA=0, shrinkB=0,
                                 patchA=patchA, patchB=patchB, zorder=1, **style))


def _time_axes(nrows: int, height: float, ratios: Sequence[float]) -> tuple[Figure, np.ndarray]:
    """Stacked axes sharing the symbolic time axis; no y ticks (the values are schematic)."""
    fig, axes = plt.subplots(nrows, 1, figsize=(WIDTH, height), sharex=True, height_ratios=list(ratios),
                             layout="constrained", squeeze=False)
    axes = axes[:, 0]
    for ax in axes:
        ax.set_yticks([])
        ax.spines[["top", "right"]].set_visible(False)
    return fig, axes


def _symbolic_ticks(ax: Axes, ticks: Mapping[int, str], steps: Sequence[int]) -> None:
    """A tick at every step in ``steps``; only those in ``ticks`` carry a label."""
    ax.set_xticks(list(steps), [ticks.get(int(s), "") for s in steps], fontsize=FONT)


def _steps(ax: Axes, j0: int, values: Sequence[float], **style) -> None:
    """Piecewise-constant inputs: ``values[l]`` held over ``[j0 + l, j0 + l + 1)``."""
    values = np.asarray(values, dtype=float)
    j = j0 + np.arange(values.size + 1)
    ax.step(j, np.r_[values, values[-1]], where="post", **style)


def _decay(x0: float, rate: float, n: int) -> np.ndarray:
    return x0 * rate ** np.arange(n)


# --------------------------------------------------------------------------- Fig 1-1


def draw_receding_horizon(horizon: int = 6, *, past: int = 3) -> Figure:
    """Fig. 1-1, redrawn (schematic): model predictive control, the main idea (Algorithm 1).

    At time ``k`` the OCP (1.2) is solved from the measured state ``x_k``: it returns the
    input sequence ``u_F(k) = [u*(k|k), ..., u*(k+N-1|k)]`` and the predicted states
    ``x^(k+j|k)`` (1.1), the last of them in the terminal set ``X_f``. Only the first input
    ``u_k = u*(k|k)`` is applied; at ``k+1`` the state is measured again and a new OCP is
    solved over the horizon shifted by one step.

    The curves are illustrative shapes (a decaying state, an input sequence approaching
    zero), not computed data; the page next to this figure shows one computed OCP.

    Parameters
    ----------
    horizon : int
        The prediction horizon ``N`` drawn (2..12).
    past : int
        Steps of measured history drawn before ``k`` (1..6).
    """
    N = int_in_range("horizon", horizon, 2, 12)
    past = int_in_range("past", past, 1, 6)
    fig, (ax_x, ax_u) = _time_axes(2, 4.6, (3, 2))
    jp = np.arange(-past, 1)
    x_past = 1.75 + 0.3 * (-jp) ** 0.9
    j = np.arange(N + 1)
    x_hat = _decay(1.75, 0.7, N + 1)
    ax_x.plot(jp, x_past, "o-", color=ACTUAL, ms=4, label="measured states $x_{k-l}$ (past)")
    ax_x.plot(j, x_hat, "s-", color=PREDICTED, ms=4, label=r"predicted $\hat x(k+j\mid k)$, $j = 0..N$")
    ax_x.plot(1, x_hat[1] + 0.22, "o", mfc="white", color=ACTUAL, ms=5, label="measured $x_{k+1}$ (new OCP)")
    x_f = 0.3
    ax_x.axhspan(-x_f, x_f, color="tab:green", alpha=0.12, lw=0)
    ax_x.axhline(0, color="0.4", lw=0.8, ls=":")
    _label(ax_x, (N - 0.2, -0.15), "terminal set $X_f$", ha="right", color="tab:green")
    top = max(x_past[0], x_hat[0]) + 0.45
    _label(ax_x, (-0.15, top - 0.2), "past", ha="right")
    _label(ax_x, (0.15, top - 0.2), "future", ha="left")
    ax_x.set_ylim(-0.4, top)
    ax_x.set_ylabel("state $x$")
    ax_x.legend(loc="upper right", fontsize=FONT - 1, framealpha=1)

    u_past = -0.95 + 0.04 * (past + jp[:-1])
    u_star = -0.8 * 0.72 ** np.arange(N)
    _steps(ax_u, -past, u_past, color=ACTUAL, lw=1.5, label="inputs applied before $k$")
    _steps(ax_u, 0, u_star, color=PREDICTED, lw=1.2, ls="--", label=r"optimal $u^*(k+j\mid k)$, $j = 0..N-1$")
    _steps(ax_u, 0, u_star[:1], color=APPLIED, lw=3, label=r"applied $u_k = u^*(k\mid k)$ only")
    ax_u.axhline(0, color="0.4", lw=0.8, ls=":")
    _arrow(ax_u, [(0, 0.33), (N, 0.33)], both=True)
    _label(ax_u, (N / 2, 0.33), "prediction horizon $N$")
    ax_u.set_ylim(-1.1, 0.55)
    ax_u.set_ylabel("input $u$")
    ax_u.legend(loc="lower right", fontsize=FONT - 1, framealpha=1)
    for ax in (ax_x, ax_u):
        ax.axvline(0, color="0.3", lw=1)
    steps = range(-past, N + 1)
    ax_u.set_xlim(-past - 0.3, N + 0.3)
    _symbolic_ticks(ax_u, {-past: f"$k-{past}$", -1: "$k-1$", 0: "$k$", 1: "$k+1$", 2: "$k+2$",
                           N - 1: "$k+N-1$", N: "$k+N$"}, steps)
    ax_u.set_xlabel("time step")
    ax_x.set_title("Model predictive control, the main idea (redrawn, schematic)", fontsize=FONT + 1)
    return fig


# --------------------------------------------------------------------------- Figs 1-2 and 1-3


def _loop(gate: str, feedback: str, *, event: bool) -> Figure:
    """The sampled loop of Figs 1-2 / 1-3: controller, actuator, plant, and the block that decides
    when the measured state reaches the controller (a clock, or an event generator)."""
    fig, ax = _canvas(10.0, 4.6)
    ctrl = _block(ax, (1.9, 3.3), "MPC controller\nsolves the OCP (1.2)", 3.0, 1.1)
    act = _block(ax, (5.15, 3.3), "actuator\nholds $u_k$", 1.9, 1.1)
    plant = _block(ax, (8.3, 3.3), "plant (1.1)\n$x_{k+1} = f(x_k, u_k)$", 2.8, 1.1)
    gate_box = _block(ax, (5.0, 0.75), gate, 4.0, 1.1, color="tab:red" if event else "k", dashed=event)
    _arrow(ax, [ctrl.right, act.left])
    _label(ax, ((ctrl.right[0] + act.left[0]) / 2, 3.62), "$u_k$")
    _arrow(ax, [act.right, plant.left])
    xr = 9.85
    _arrow(ax, [plant.right, (xr, plant.y), (xr, gate_box.y), gate_box.right])
    _label(ax, (8.4, gate_box.y + 0.3), "measured $x_k$")
    _arrow(ax, [gate_box.left, (ctrl.x, gate_box.y), ctrl.bottom])
    _label(ax, (ctrl.x - 0.12, 2.0), feedback, ha="right")
    if event:
        xp = gate_box.left[0] + 0.25
        _arrow(ax, [(xp, ctrl.bottom[1]), (xp, gate_box.top[1])], dashed=True, color="tab:red")
        _label(ax, (xp + 0.15, 2.0), r"prediction $\hat x(k\mid t_i)$", ha="left", color="tab:red")
    return fig


def draw_time_triggered_loop() -> Figure:
    """Fig. 1-2, redrawn: the time-triggered case (a block diagram).

    A clock samples the plant at a constant period, every step ``k``; at every sample the
    MPC solves the OCP (1.2) and the actuator applies the first input (Algorithm 1). The
    period is chosen for the worst case, whatever the state does.
    """
    fig = _loop("clock: sample and solve the OCP\nat every step $k$ (constant period)",
                "$x_k$ at\nevery step $k$", event=False)
    _heading(fig.axes[0], "Time-triggered case (redrawn)")
    return fig


def draw_event_triggered_loop() -> Figure:
    """Fig. 1-3, redrawn: the event-triggered case (a block diagram).

    An event generator watches the measured state at every step and passes it to the
    controller, which then solves a new OCP, only at the events ``t_i``: when the
    triggering condition on the error ``e`` between the measured state and the state the
    controller predicted fails (Algorithm 2, Section 1.3). Between events the actuator
    runs the last computed input sequence open loop.
    """
    fig = _loop("event generator: solve only when the\ncondition on $e = x_k - \\hat x$ fails",
                "$x_{t_i}$ only at\nthe events $t_i$", event=True)
    _heading(fig.axes[0], "Event-triggered case (redrawn)")
    return fig


# --------------------------------------------------------------------------- Figs 1-4 and 3-1


_CHAPTER1 = dict(
    title="Event-based MPC, the main idea (redrawn, schematic)",
    t0="$k_0$", t1="$k_1$", t0N="$k_0+N$", t1N="$k_1+N$",
    predicted=r"predicted $\hat x(k\mid k_0)$ (solve at $k_0$)",
    predicted_next=r"predicted $\hat x(k\mid k_1)$ (next solve)",
    actual="actual $x_k$ (disturbed)",
    error=r"error $e(k\mid k_0) = \|x_k - \hat x(k\mid k_0)\|$",
    applied=r"applied open loop: $u^*(k\mid k_0)$",
    discarded="rest of the buffer (never applied)",
    applied_next=r"$u^*(k\mid k_1)$ from the next solve",
    span="open loop, no OCP solved",
    trigger="condition violated:\nnew OCP at $k_1$",
    actual_style=dict(ls="-", marker="o"),
    predicted_style=dict(ls="-", marker="s"),
)

_CHAPTER3 = dict(
    title="Event-triggered NMPC problem formulation (redrawn, schematic)",
    t0="$t_i = k_j$", t1=r"$t_{i+1} = k_{j+\delta_i}$", t0N="$k_{j+N}$", t1N=r"$t_{i+1}+N$",
    predicted=r"predicted $\hat x(k_{j+l}\mid t_i)$ (solid)",
    predicted_next=r"predicted $\hat x(\cdot\mid t_{i+1})$",
    actual="actual state sequence (dotted)",
    error=r"error $e(k_{j+l}\mid t_i)$ (3.4)",
    applied=r"applied: $u^*(k_{j+l}\mid t_i)$, open loop",
    discarded=r"not applied ($l \geq \delta_i$)",
    applied_next=r"$u^*(\cdot\mid t_{i+1})$",
    span=r"$[t_i, t_{i+1})$: open loop",
    trigger="triggering condition\nviolated at $t_{i+1}$",
    actual_style=dict(ls=":", marker="o"),
    predicted_style=dict(ls="-", marker=None),
)


def _open_loop_picture(horizon: int, delta: int, text: Mapping[str, object], *, mono: bool) -> Figure:
    """The prediction picture of event-based MPC: one OCP at ``t_i``, its sequence applied open loop
    for ``delta`` steps while the actual state drifts from the prediction, then a new OCP."""
    N = int_in_range("horizon", horizon, 3, 12)
    delta = int_in_range("delta", delta, 1, N - 1, what="1..N-1 (the thesis: 1 <= delta_i <= N - 1)")
    c_pred = "k" if mono else PREDICTED
    c_act = "k" if mono else ACTUAL
    fig, (ax_x, ax_u) = _time_axes(2, 4.9, (3, 2))
    j = np.arange(N + 1)
    x_hat = _decay(2.0, 0.78, N + 1)
    drift = 0.05 * j ** 1.5                      # the disturbance's accumulated effect (illustrative)
    x_act = x_hat + drift
    jn = delta + np.arange(N + 1)
    x_next = _decay(x_act[delta], 0.74, N + 1)
    ax_x.axvspan(0, delta, color="0.92", lw=0, zorder=0)
    ax_x.plot(j, x_hat, color=c_pred, lw=1.5, ms=4, label=text["predicted"], **text["predicted_style"])
    ax_x.plot(j[:delta + 1], x_act[:delta + 1], color=c_act, lw=1.3, ms=4, mfc="white", label=text["actual"],
              **text["actual_style"])
    ax_x.plot(jn, x_next, color=c_pred, lw=1.0, ls="--", alpha=0.8, label=text["predicted_next"])
    ax_x.vlines(j[1:delta + 1], x_hat[1:delta + 1], x_act[1:delta + 1], color=APPLIED, lw=2.2,
                label=text["error"])
    top = 2.9
    _label(ax_x, (delta / 2, top - 0.25), text["span"])
    _label(ax_x, (delta + 0.25, x_act[delta] + 0.5), text["trigger"], ha="left", color=APPLIED,
           fontsize=FONT - 0.5)
    for jj in (0, delta):
        ax_x.axvline(jj, color="0.3", lw=1)
    ax_x.set_ylim(-0.1, top)
    ax_x.set_ylabel("state")
    ax_x.legend(loc="upper right", fontsize=FONT - 1, framealpha=1)

    u_star = -0.9 * 0.8 ** np.arange(N)
    u_next = -0.55 * 0.75 ** np.arange(N)
    _steps(ax_u, 0, u_star[:delta], color=APPLIED, lw=2.5, label=text["applied"])
    _steps(ax_u, delta, u_star[delta:], color=DISCARDED, lw=1.2, ls=":", label=text["discarded"])
    _steps(ax_u, delta, u_next, color=c_pred, lw=1.0, ls="--", alpha=0.8, label=text["applied_next"])
    ax_u.axvspan(0, delta, color="0.92", lw=0, zorder=0)
    ax_u.axhline(0, color="0.4", lw=0.8, ls=":")
    for jj in (0, delta):
        ax_u.axvline(jj, color="0.3", lw=1)
    ax_u.set_ylim(-1.05, 0.75)
    ax_u.set_ylabel("input")
    ax_u.legend(loc="lower right", fontsize=FONT - 1, framealpha=1, ncols=1)
    ticks = {0: text["t0"], delta: text["t1"], N: text["t0N"], delta + N: text["t1N"]}
    _symbolic_ticks(ax_u, ticks, range(-1, delta + N + 1))
    ax_u.set_xlim(-1, delta + N + 0.5)
    ax_u.set_xlabel("time step")
    ax_x.set_title(text["title"], fontsize=FONT + 1)
    return fig


def draw_event_based_mpc(horizon: int = 8, delta: int = 4) -> Figure:
    """Fig. 1-4, redrawn (schematic): event-based MPC, the main idea (Algorithm 2).

    The OCP solved at ``k_0`` gives a sequence ``u*(k|k_0)`` for the whole horizon and the
    predicted states ``x^(k|k_0)`` (1.1). The sequence is applied open loop, one input per
    step from the buffer, while the measured state drifts from the prediction under the
    disturbance; the error ``e(k|k_0) = ||x_k - x^(k|k_0)||`` is checked at every step. When
    it violates the triggering condition (at ``k_1 = k_0 + delta``) a new OCP is solved and
    the rest of the old buffer is discarded.

    The curves are illustrative shapes, not computed data (the page next to this figure
    shows the predictions and the trajectory of a computed run).

    Parameters
    ----------
    horizon : int
        The prediction horizon ``N`` drawn (3..12).
    delta : int
        Steps run open loop before the next solve, ``1 <= delta <= N - 1``.
    """
    return _open_loop_picture(horizon, delta, _CHAPTER1, mono=False)


def draw_event_triggered_nmpc(horizon: int = 8, delta: int = 4) -> Figure:
    """Fig. 3-1, redrawn (schematic): the event-triggered NMPC problem formulation.

    Chapter 3's notation: the OCP is solved at the triggering instants ``t_i``, a subset of
    the steps ``k_j``; over ``[t_i, t_{i+1})`` the inputs ``u*(k_{j+l}|t_i)`` run open loop
    and ``t_{i+1} - t_i = delta_i`` with ``1 <= delta_i <= N - 1``. As in the caption, the
    dotted line is the actual state sequence and the solid one the predicted sequence; the
    violation of the triggering condition defines ``t_{i+1}``. The caption prints
    ``t_{i+1} = k_{i+delta_i}``; the text's definitions give ``k_{j+delta_i}``, drawn here.

    The curves are illustrative shapes, not computed data.

    Parameters
    ----------
    horizon : int
        The prediction horizon ``N`` drawn (3..12).
    delta : int
        ``delta_i``, the steps run open loop, ``1 <= delta <= N - 1``.
    """
    return _open_loop_picture(horizon, delta, _CHAPTER3, mono=True)


# --------------------------------------------------------------------------- Fig 3-2


def draw_cost_decrease() -> Figure:
    """Fig. 3-2, redrawn (schematic): the costs behind the triggering condition (3.27)-(3.29b).

    At ``k-1`` an OCP is solved; its optimal cost ``J*_N(k-1)`` is the reference. At ``k`` and
    ``k+1`` the feasible (shifted) sequence (3.7) has the cost ``J_N(k+m)`` (black) and the
    optimal one ``J*_N(k+m) <= J_N(k+m)`` (blue). The rule keeps the plan while the differences
    ``Delta J_m`` (3.14), (3.16) stay negative and keep decreasing, (3.28): then the optimal cost
    decreases too and the closed loop converges.

    The cost values are illustrative, not computed; the axes carry no numeric scale.
    """
    fig, ax = plt.subplots(figsize=(WIDTH, 3.6), layout="constrained")
    k = np.array([0, 1, 2])
    feasible = np.array([1.0, 0.78, 0.6])
    optimal = np.array([1.0, 0.68, 0.5])
    ax.plot(k, feasible, "o-", color="k", lw=1.6, label=r"feasible cost $J_N(\cdot)$, sequence (3.7)")
    ax.plot(k, optimal, "o-", color=PREDICTED, lw=1.6, label=r"optimal cost $J^*_N(\cdot)$")
    ax.axhline(feasible[0], color="0.5", lw=0.8, ls=":")
    for m, x in enumerate((1, 2)):
        _arrow(ax, [(x - 0.06, feasible[0]), (x - 0.06, feasible[x])], color=APPLIED)
        _label(ax, (x - 0.1, (feasible[0] + feasible[x]) / 2), f"$\\Delta J_{m}$", ha="right", color=APPLIED)
    _label(ax, (0.05, 1.04), r"$J^*_N(k-1)$: OCP solved at $k-1$", ha="left", va="bottom")
    _label(ax, (-0.2, 0.32), "optimality: $J^*_N(k+m) \\leq J_N(k+m)$,\n"
           "so $\\Delta J^*_m \\leq \\Delta J_m$ (3.14), (3.16);\n"
           "(3.28): $\\Delta J^*_1 \\leq \\Delta J^*_0 < 0$,\n"
           "the optimal cost keeps decreasing", ha="left", va="bottom", fontsize=FONT - 0.5)
    ax.set_xticks(k, ["$k-1$", "$k$", "$k+1$"], fontsize=FONT)
    ax.set_yticks([])
    ax.spines[["top", "right"]].set_visible(False)
    ax.set_xlim(-0.25, 2.35)
    ax.set_ylim(0.3, 1.18)
    ax.set_xlabel("time step")
    ax.set_ylabel("cost (no scale)")
    ax.legend(loc="upper right", fontsize=FONT - 1, framealpha=1)
    ax.set_title("The triggering condition: feasible and optimal cost (redrawn, schematic)",
                 fontsize=FONT + 1)
    return fig


# --------------------------------------------------------------------------- Fig 4-1


#: The default team of :func:`draw_agent_team`: four agents, partially connected (chosen here).
DEFAULT_TEAM = {1: (2,), 2: (1, 3, 4), 3: (2, 4), 4: (2, 3)}


def _team_graph(graph: Mapping) -> dict:
    if not isinstance(graph, Mapping) or not graph:
        raise TypeError("graph must be a non-empty mapping of agent id to its neighbours G^i, e.g. {1: (2,), 2: (1,)}")
    out = {i: tuple(nbrs) for i, nbrs in graph.items()}
    if not 2 <= len(out) <= 6:
        raise ValueError(f"draw_agent_team draws 2 to 6 agents, got {len(out)}; draw a sub-team")
    for i, nbrs in out.items():
        missing = [j for j in nbrs if j not in out]
        if missing:
            raise ValueError(f"graph[{i!r}] names agents {missing} that have no entry; add them as keys")
        if i in nbrs:
            raise ValueError(f"graph[{i!r}] names agent {i!r} itself; G^i holds the other agents only")
    return out


def draw_agent_team(graph: Mapping[Hashable, Sequence] = DEFAULT_TEAM, *,
                    delays: Mapping[tuple, int] | None = None) -> Figure:
    """Fig. 4-1, redrawn: a team of agents, each with a local NMPC, exchanging states.

    Each agent ``A^i`` (4.1) runs a local NMPC (4.6a)-(4.6e) and its own triggering rule
    (4.24a)-(4.24b); it receives the states of its neighbours ``G^i``, stacked as
    ``w^i = col(x^j, j in G^i)`` (4.4). An arrow from ``j`` to ``i`` carries ``x^j``.

    The thesis's figure is not in the extracted text; this drawing follows Section 4.2.1.
    The team drawn is the one given: the default is a partially connected team of four
    chosen here, the Chapter 4 page passes its example's graph.

    Parameters
    ----------
    graph : mapping of id to sequence of ids
        ``G^i`` for every agent ``i`` (2 to 6 agents).
    delays : mapping of (i, j) to int, optional
        ``Delta_ij``, the steps by which ``x^j`` reaches agent ``i`` (Section 4.3.3); drawn on
        the arrows, which are dashed when delayed.
    """
    graph = _team_graph(graph)
    delays = {} if delays is None else {tuple(key): positive_int(f"delays[{key!r}]", d)
                                        for key, d in delays.items()}
    for i, j in delays:
        if j not in graph.get(i, ()):
            raise ValueError(f"delays names the link {j!r} -> {i!r}, which is not in graph; "
                             "a delay needs j in G^i")
    ids = list(graph)
    M = len(ids)
    box_w, box_h, radius = 2.3, 1.5, (1.9 if M == 2 else 2.3)
    angles = np.pi / 2 + 2 * np.pi * np.arange(M) / M if M > 2 else np.array([np.pi, 0.0])
    xy = radius * np.column_stack([1.45 * np.cos(angles), np.sin(angles)])
    y_lo, y_hi = xy[:, 1].min() - box_h / 2, xy[:, 1].max() + box_h / 2
    foot, head = 0.75, 0.55                    # room for the footnote and the heading
    width, height = 10.0, max(4.0, y_hi - y_lo + foot + head + 0.2)
    fig, ax = _canvas(width, height)
    xy += [width / 2, foot + 0.1 - y_lo]
    pos = {i: xy[n] for n, i in enumerate(ids)}
    boxes = {}
    for n, i in enumerate(ids):
        nbrs = ", ".join(map(str, graph[i])) or "none"
        text = f"agent $\\mathcal{{A}}^{{{i}}}$\nlocal NMPC (4.6)\nrule (4.24)\n$G^{{{i}}} = \\{{{nbrs}\\}}$"
        boxes[i] = _block(ax, tuple(pos[i]), text, box_w, box_h, color=AGENT_COLOURS[n % len(AGENT_COLOURS)],
                          fontsize=FONT - 0.5)
    for i in ids:                       # an arrow j -> i for every j in G^i, carrying x^j
        for j in graph[i]:
            a, b = pos[j], pos[i]
            u = (b - a) / np.linalg.norm(b - a)
            normal = np.array([-u[1], u[0]])
            two_way = i in graph[j]
            off = 0.17 * normal if two_way else 0.0 * normal
            _arrow(ax, [a + off, b + off], dashed=(i, j) in delays, patchA=boxes[j].patch, patchB=boxes[i].patch)
            text = f"$x^{{{j}}}$" + (f", $\\Delta_{{{i}{j}}} = {delays[(i, j)]}$" if (i, j) in delays else "")
            where = a + 0.5 * (b - a) + (0.42 if two_way else 0.3) * normal
            _label(ax, tuple(where), text, fontsize=FONT - 0.5)
    _label(ax, (width / 2, 0.3), r"agent $i$ receives $w^i = \mathrm{col}(x^j,\ j \in G^i)$ (4.4); "
                                 r"an arrow $j \to i$ carries $x^j$", fontsize=FONT)
    _heading(ax, "Team of agents (redrawn)")
    return fig
