"""The shape of etmpc: imports point down the layers, and there is no import cycle.

The layers (``etmpc/__init__.py`` and ``../shared/design/architecture.md``), from
the bottom::

    0  errors, ledger, report        leaves
    1  _validation                   argument checks
    2  models                        plants
    3  linalg                        dare / dlyap / dlqr
    4  theory                        constants of the theorems (no solver)
    5  analysis                      sets, Lipschitz, terminal, checks
    6  control                       controllers (no triggering rule)
    7  triggering                    rules
    8  simulate                      the loops
    9  plotting                      figures
    10 examples                      assembled examples for the notebooks

A module may import from a lower layer and from its own subpackage; never from a
higher one. Imports under ``if TYPE_CHECKING:`` are annotations only and are not
counted. Function-level imports *are* counted (a lazy upward import is still an
upward arrow), except the entries of ``ALLOWED`` below, each with its reason.
"""

from __future__ import annotations

import ast
import textwrap
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "etmpc"

LAYERS = {
    "errors": 0, "ledger": 0, "report": 0, "_determinism": 0,
    "_validation": 1, "_lazy": 1,
    "models": 2,
    "linalg": 3,
    "theory": 4,
    "analysis": 5,
    "control": 6,
    "triggering": 7,
    "simulate": 8,
    "plotting": 9,
    "examples": 10,
}

# (importing module, imported top-level part): why the upward arrow is acceptable.
ALLOWED = {
    ("etmpc.simulate.result", "plotting"):
        "ClosedLoopResult.plot() delegates to etmpc.plotting lazily, inside the method "
        "(python-control's TimeResponseData.plot() does the same); plotting sees results "
        "only under TYPE_CHECKING",
}


def _module_name(path: Path, root: Path) -> str:
    rel = path.relative_to(root.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST, module: str, is_package: bool) -> list[tuple[str, int]]:
    """Absolute names of the etmpc modules imported at runtime, with line numbers."""
    out: list[tuple[str, int]] = []
    package = module if is_package else module.rpartition(".")[0]

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child.test):
                for sub in child.orelse:
                    visit(sub)
                continue
            if isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")
                    base = base[: len(base) - (child.level - 1)]
                    target = ".".join(base + ([child.module] if child.module else []))
                else:
                    target = child.module or ""
                if target == "etmpc" or target.startswith("etmpc."):
                    if child.module is None or target == "etmpc":
                        # "from . import x" / "from etmpc import x": x may be a submodule
                        out.extend((f"{target}.{a.name}", child.lineno) for a in child.names)
                    else:
                        out.append((target, child.lineno))
            elif isinstance(child, ast.Import):
                out.extend((a.name, child.lineno) for a in child.names if a.name.startswith("etmpc"))
            visit(child)

    visit(tree)
    return out


class Graph(dict):
    """``module -> [(imported module, line)]``, plus the set of package modules."""

    packages: set


def _graph(root: Path = PKG) -> Graph:
    graph = Graph()
    graph.packages = set()
    for path in sorted(root.rglob("*.py")):
        name = _module_name(path, root)
        tree = ast.parse(path.read_text(), filename=str(path))
        graph[name] = _imports(tree, name, path.name == "__init__.py")
        if path.name == "__init__.py":
            graph.packages.add(name)
    return graph


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def layer_violations(graph: dict[str, list[tuple[str, int]]]) -> list[str]:
    """Upward imports: ``importer (layer a) -> imported (layer b > a)``."""
    bad = []
    for module, imports in graph.items():
        src = _part(module)
        if src == "":  # etmpc/__init__.py re-exports everything
            continue
        if src not in LAYERS:
            bad.append(f"{module}: not in any layer; add it to LAYERS in tests/test_layers.py")
            continue
        for target, line in imports:
            dst = _part(target)
            if dst in ("", src) or (module, dst) in ALLOWED:
                continue
            if dst not in LAYERS:
                bad.append(f"{module}:{line} imports {target}, which is in no layer")
            elif LAYERS[dst] > LAYERS[src]:
                bad.append(f"{module}:{line} imports {target}: layer {dst} ({LAYERS[dst]}) is above "
                           f"{src} ({LAYERS[src]})")
    return bad


def import_cycles(graph: Graph) -> list[list[str]]:
    """Cycles among etmpc's modules (a package's ``__init__`` excluded, it only re-exports)."""
    known = set(graph)
    edges = {}
    for module, imports in graph.items():
        targets = set()
        for target, _ in imports:
            while target not in known and "." in target:  # "from .x import name" -> module x
                target = target.rpartition(".")[0]
            if target in known and target != module:
                targets.add(target)
        edges[module] = targets
    # ignore edges *into* package __init__ modules that only re-export (they would make
    # every sibling import a cycle through the package)
    packages = graph.packages
    cycles, state, stack = [], {}, []

    def dfs(node: str) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in edges.get(node, ()):
            if nxt in packages:
                continue
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif state.get(nxt) is None:
                dfs(nxt)
        stack.pop()
        state[node] = 2

    for module in sorted(edges):
        if state.get(module) is None and module not in packages:
            dfs(module)
    return cycles


def test_every_part_of_etmpc_has_a_layer():
    parts = {p.stem if p.is_file() else p.name for p in PKG.iterdir()
             if (p.suffix == ".py" and p.name != "__init__.py") or (p.is_dir() and (p / "__init__.py").exists())}
    assert parts <= set(LAYERS), f"parts without a layer: {sorted(parts - set(LAYERS))}"


def test_imports_point_down():
    assert layer_violations(_graph()) == []


def test_no_import_cycle():
    assert import_cycles(_graph()) == []


def test_allowed_upward_imports_are_still_needed():
    """An ALLOWED entry that no longer occurs is dead and must go."""
    graph = _graph()
    used = {(m, _part(t)) for m, imps in graph.items() for t, _ in imps}
    assert set(ALLOWED) <= used, f"unused ALLOWED entries: {set(ALLOWED) - used}"


# ------------------------------------------------------- the checker itself

def _fake_package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "etmpc"
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(textwrap.dedent(text))
    for d in [root, *[p for p in root.rglob("*") if p.is_dir()]]:
        (d / "__init__.py").touch()
    return root


def test_checker_flags_an_upward_import(tmp_path):
    root = _fake_package(tmp_path, {
        "theory/ch02.py": "from ..control.linear import LinearMPC\n",
        "control/linear.py": "from ..theory.ch02 import x\n",
    })
    bad = layer_violations(_graph(root))
    assert len(bad) == 1 and "etmpc.theory.ch02" in bad[0] and "control" in bad[0]


def test_checker_ignores_type_checking_but_not_function_level_imports(tmp_path):
    root = _fake_package(tmp_path, {
        "analysis/checks.py": """
            from typing import TYPE_CHECKING
            if TYPE_CHECKING:
                from ..simulate.result import ClosedLoopResult

            def f():
                from ..plotting import plot_closed_loop
            """,
    })
    bad = layer_violations(_graph(root))
    assert len(bad) == 1 and "plotting" in bad[0]


def test_checker_finds_a_cycle(tmp_path):
    root = _fake_package(tmp_path, {
        "control/a.py": "from .b import y\n",
        "control/b.py": "from .a import x\n",
    })
    cycles = import_cycles(_graph(root))
    assert cycles and {"etmpc.control.a", "etmpc.control.b"} <= set(cycles[0])


@pytest.mark.parametrize("module", sorted(LAYERS))
def test_layer_names_exist_or_are_planned(module):
    planned = {"examples"}
    assert module in planned or (PKG / module).exists() or (PKG / f"{module}.py").exists()
