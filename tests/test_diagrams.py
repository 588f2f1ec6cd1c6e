"""The redrawn diagrams (etmpc.plotting.diagrams): each returns one Figure holding its labelled
blocks, no text leaves its axes or the figure, no two texts overlap, global settings are left
alone, and every figure is closed. Agg backend (tests/conftest.py).
"""

from __future__ import annotations

import itertools

import matplotlib
import matplotlib.pyplot as plt
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

from etmpc.plotting import diagrams

#: Each function, a call, and texts the drawing must show (substrings of its text artists).
DIAGRAMS = {
    "draw_receding_horizon": (lambda: diagrams.draw_receding_horizon(),
                              ["prediction horizon $N$", "past", "future", "terminal set $X_f$",
                               r"applied $u_k = u^*(k\mid k)$", "$k+N$"]),
    "draw_time_triggered_loop": (lambda: diagrams.draw_time_triggered_loop(),
                                 ["MPC controller", "actuator", "plant (1.1)", "clock",
                                  "measured $x_k$", "every step"]),
    "draw_event_triggered_loop": (lambda: diagrams.draw_event_triggered_loop(),
                                  ["MPC controller", "actuator", "plant (1.1)", "event generator",
                                   "measured $x_k$", "prediction", "the events $t_i$"]),
    "draw_event_based_mpc": (lambda: diagrams.draw_event_based_mpc(),
                             ["open loop", "condition violated", "$k_0$", "$k_1$",
                              r"error $e(k\mid k_0)", "never applied"]),
    "draw_event_triggered_nmpc": (lambda: diagrams.draw_event_triggered_nmpc(),
                                  ["(dotted)", "(solid)", "$t_i = k_j$", r"k_{j+\delta_i}",
                                   r"$[t_i, t_{i+1})$: open loop", "triggering condition"]),
    "draw_cost_decrease": (lambda: diagrams.draw_cost_decrease(),
                           ["feasible cost", "optimal cost", "$\\Delta J_0$", "$\\Delta J_1$",
                            "(3.28)", "$k-1$", "$k+1$"]),
    "draw_agent_team": (lambda: diagrams.draw_agent_team(),
                        ["local NMPC (4.6)", "rule (4.24)", "$G^{2} = \\{1, 3, 4\\}$", "(4.4)"]),
    "draw_agent_team_delays": (lambda: diagrams.draw_agent_team({1: (2, 3), 2: (1, 3), 3: (1, 2)},
                                                                delays={(1, 2): 3}),
                               ["$\\Delta_{12} = 3$", "$G^{3} = \\{1, 2\\}$"]),
}


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def _texts(fig: Figure) -> list:
    """The visible, non-empty texts of a figure: in the axes, titles, axis and tick labels, legends."""
    out = list(fig.texts)
    for ax in fig.axes:
        out += list(ax.texts) + [ax.title, ax._left_title, ax._right_title]
        if ax.axison:                                  # hidden axes (a canvas) draw no tick or axis labels
            out += [ax.xaxis.label, ax.yaxis.label] + ax.get_xticklabels() + ax.get_yticklabels()
        if ax.get_legend() is not None:
            out += list(ax.get_legend().get_texts())
    return [t for t in out if t.get_visible() and t.get_text().strip()]


def _all_text(fig: Figure) -> str:
    return "\n".join(t.get_text() for t in _texts(fig))


def test_every_diagram_is_covered():
    assert set(diagrams.__all__) <= {name.removesuffix("_delays") for name in DIAGRAMS}


@pytest.mark.parametrize("name", sorted(DIAGRAMS))
def test_one_figure_with_its_labelled_blocks(name):
    before = dict(matplotlib.rcParams)
    call, expected = DIAGRAMS[name]
    fig = call()
    assert isinstance(fig, Figure)
    assert plt.get_fignums() == [fig.number]          # no stray figure left open
    text = _all_text(fig)
    missing = [e for e in expected if e not in text]
    assert not missing, f"{name}: texts not drawn: {missing}"
    assert dict(matplotlib.rcParams) == before
    plt.close(fig)
    assert not plt.get_fignums()


@pytest.mark.parametrize("name", sorted(DIAGRAMS))
def test_texts_stay_inside_and_do_not_overlap(name):
    fig = DIAGRAMS[name][0]()
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    tol = 1.0                                          # pixels
    fig_box = fig.bbox
    for ax in fig.axes:
        ax_box = ax.get_window_extent(renderer)
        for t in ax.texts:
            if not t.get_text().strip():
                continue
            b = t.get_window_extent(renderer)
            assert (b.x0 >= ax_box.x0 - tol and b.x1 <= ax_box.x1 + tol and b.y0 >= ax_box.y0 - tol
                    and b.y1 <= ax_box.y1 + tol), f"{name}: {t.get_text()!r} leaves its axes"
    boxes = []
    for t in _texts(fig):
        b = t.get_window_extent(renderer)
        assert (b.x0 >= fig_box.x0 - tol and b.x1 <= fig_box.x1 + tol and b.y0 >= fig_box.y0 - tol
                and b.y1 <= fig_box.y1 + tol), f"{name}: {t.get_text()!r} leaves the figure"
        boxes.append((t, b))
    for ax in fig.axes:                                # a legend overlaps no other text
        lg = ax.get_legend()
        if lg is not None:
            lb = lg.get_window_extent(renderer)
            inside = set(map(id, lg.get_texts()))
            for t, b in boxes:
                if id(t) not in inside:
                    assert not b.shrunk(0.98, 0.98).overlaps(lb), f"{name}: {t.get_text()!r} under the legend"
    for (t1, b1), (t2, b2) in itertools.combinations(boxes, 2):
        if b1.width and b2.width:
            overlap = (min(b1.x1, b2.x1) - max(b1.x0, b2.x0), min(b1.y1, b2.y1) - max(b1.y0, b2.y0))
            assert not (overlap[0] > tol and overlap[1] > tol), \
                f"{name}: {t1.get_text()!r} overlaps {t2.get_text()!r}"


def test_blocks_and_arrows_of_the_team():
    graph = {1: (2, 3), 2: (1,), 3: (1, 2)}
    fig = diagrams.draw_agent_team(graph)
    ax = fig.axes[0]
    assert not ax.axison                               # a schematic: no data axes
    blocks = [p for p in ax.patches if isinstance(p, FancyBboxPatch)]
    arrows = [p for p in ax.patches if isinstance(p, FancyArrowPatch)]
    assert len(blocks) == 3
    assert len(arrows) == sum(len(n) for n in graph.values())   # one arrow j -> i per j in G^i
    labels = [t.get_text() for t in ax.texts]
    for _i, nbrs in graph.items():
        for j in nbrs:
            assert f"$x^{{{j}}}$" in labels


def test_loops_differ_only_in_the_gate():
    tt, et = diagrams.draw_time_triggered_loop(), diagrams.draw_event_triggered_loop()
    blocks = [sum(isinstance(p, FancyBboxPatch) for p in f.axes[0].patches) for f in (tt, et)]
    assert blocks == [4, 4]
    gate = [p for p in et.axes[0].patches if isinstance(p, FancyBboxPatch)][-1]
    assert gate.get_linestyle() == "--"                # the event generator is drawn dashed


def test_time_pictures_have_symbolic_axes():
    for fig in (diagrams.draw_receding_horizon(), diagrams.draw_event_based_mpc(),
                diagrams.draw_event_triggered_nmpc(), diagrams.draw_cost_decrease()):
        bottom = fig.axes[-1]
        assert bottom.get_xlabel() == "time step"
        assert all(ax.get_yticks().size == 0 for ax in fig.axes)   # no numeric scale: schematic values
        assert all(ax.get_ylabel() for ax in fig.axes)


def test_parameters_move_the_drawing():
    fig = diagrams.draw_event_triggered_nmpc(horizon=6, delta=2)
    labels = {int(round(x)): t.get_text() for x, t in zip(fig.axes[-1].get_xticks(),
                                                        fig.axes[-1].get_xticklabels())}
    assert labels[0] == "$t_i = k_j$" and labels[2] == r"$t_{i+1} = k_{j+\delta_i}$" and labels[6] == "$k_{j+N}$"
    fig = diagrams.draw_receding_horizon(horizon=4, past=2)
    labels = [t.get_text() for t in fig.axes[-1].get_xticklabels()]
    assert labels[0] == "$k-2$" and labels[-1] == "$k+N$" and len(labels) == 7


@pytest.mark.parametrize("call,error,match", [
    (lambda: diagrams.draw_event_based_mpc(horizon=8, delta=8), ValueError, "delta must lie in 1..N-1"),
    (lambda: diagrams.draw_event_triggered_nmpc(delta=0), ValueError, "delta must lie in"),
    (lambda: diagrams.draw_event_based_mpc(horizon=2), ValueError, "horizon must lie in"),
    (lambda: diagrams.draw_receding_horizon(horizon=1), ValueError, "horizon must lie in"),
    (lambda: diagrams.draw_receding_horizon(past=0), ValueError, "past must lie in"),
    (lambda: diagrams.draw_agent_team({}), TypeError, "non-empty mapping"),
    (lambda: diagrams.draw_agent_team({1: (2,)}), ValueError, "2 to 6 agents"),
    (lambda: diagrams.draw_agent_team({1: (3,), 2: (1,)}), ValueError, r"graph\[1\] names agents \[3\]"),
    (lambda: diagrams.draw_agent_team({1: (1,), 2: (1,)}), ValueError, "itself"),
    (lambda: diagrams.draw_agent_team({1: (2,), 2: ()}, delays={(2, 1): 1}), ValueError, "not in graph"),
    (lambda: diagrams.draw_agent_team({1: (2,), 2: ()}, delays={(1, 2): 0}), ValueError, "delays"),
])
def test_bad_arguments_are_refused_before_drawing(call, error, match):
    with pytest.raises(error, match=match):
        call()
    assert not plt.get_fignums()
