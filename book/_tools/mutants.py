"""``make mutants``: can the formula-level checks of the ledger fail? (issue 22, part 6)

A check that no wrong formula can move is not evidence. This tool applies a
fixed, seeded set of small mutations to the thesis formulas in
``etmpc/theory/`` and re-executes the chapter notebook under each one, with the
ledger written to a scratch folder. A formula-level claim is *killed* when some
mutation changes its status; a claim that no mutation moves is an *insensitive
check*, listed by name. Apart from the score, a claim whose recorded value
("ours") changed under a mutation while its status did not is reported: its
value sees the formula, its status does not (a ``differs`` verdict that a wrong
formula also gives, for instance).

The mutations (``OPERATORS``), each at one site of one function:

``sign``
    ``a + b`` <-> ``a - b``; ``-a`` -> ``a``.
``factor``
    a numeric constant ``c`` -> ``c + 1`` and ``c - 1``.
``drop``
    ``a + b`` or ``a - b`` -> ``a`` (a term dropped).
``swap``
    ``min`` <-> ``max`` (also ``amin``/``amax``, ``argmin``/``argmax``,
    ``fmin``/``fmax``, ``minimum``/``maximum``, ``lambda_min``/``lambda_max``):
    an eigenvalue or an extremum swapped; the order of a ``norm`` changed
    (none or 2 -> 1, 1 -> 2, ``inf`` -> 2, ``"fro"`` -> 2).

Only functions that the unmutated notebook executes are mutated (found by a
profile hook in the baseline run), validation code (a test whose branch raises,
``raise``, ``assert``, the argument checks of ``etmpc._validation``, f-strings,
docstrings) and constants used as indices are left alone. By default every
mutant of those functions runs. With ``--budget`` a sample is drawn per chapter
with a seeded generator, round-robin over the executed functions, so that every
function gets a mutant before any gets a second.

A mutation is applied in the kernel, before the notebook's first cell: the
mutated function is compiled into its module and every reference to the old
function held by an ``etmpc`` module is rebound. The files on disk are not
touched, so the sweep files stay fresh: closed-loop results read from them are
the unmutated ones (formula-level claims do not read sweeps).

A notebook that raises under a mutant leaves the claims it did not record
"errored": reported apart, not counted as killed.

Which claims are formula-level: entries whose declared evidence kind is
``derivation`` or ``sample-in-hypothesis`` and whose status is a verdict on the
thesis (not ``not-given-in-thesis``). Chapters whose evidence kinds are not
declared yet are not scored.

Usage::

    python book/_tools/mutants.py                 # chapters 2 and 3, every mutant (about 30 min)
    python book/_tools/mutants.py --chapters 2 --budget 5 --jobs 1   # a seeded sample of 5

Writes ``book/results/mutants.json`` (the ledger page shows its score): the
chapters run replace theirs, the others are kept; each chapter records the hash
of its theory modules, so a test can tell a stale chapter.
"""

from __future__ import annotations

import argparse
import ast
import copy
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

REPO = Path(__file__).resolve().parents[2]
BOOK = REPO / "book"
LEDGER = BOOK / "ledger"
OUT = BOOK / "results" / "mutants.json"
OPERATORS = ("sign", "factor", "drop", "swap")
FORMULA_KINDS = ("derivation", "sample-in-hypothesis")
SEED = 0
BUDGET = None        # mutants per chapter: None runs every one (no sample, no choice to declare)
TIMEOUT_S = 180      # per cell (the longest cell of Chapters 2-3 takes about 20 s)

# chapter -> (notebook, theory modules whose formulas it evaluates)
CHAPTERS: dict[int, tuple[str, tuple[str, ...]]] = {
    2: ("ch02_event_triggered_discrete_time.ipynb", ("etmpc.theory.ch02", "etmpc.theory.ch02_lyapunov",
                                                      "etmpc.theory._common")),
    3: ("ch03_event_based_nmpc_discrete_time.ipynb", ("etmpc.theory.ch03", "etmpc.theory._common")),
    4: ("ch04_event_based_nmpc_cooperating_agents.ipynb", ("etmpc.theory.ch04",)),
    5: ("ch05_aperiodic_mpc_perturbation.ipynb", ("etmpc.theory.ch05",)),
    6: ("ch06_event_based_nmpc_continuous_time.ipynb", ("etmpc.theory.ch06",)),
    7: ("ch07_self_triggered_nonholonomic.ipynb", ("etmpc.theory.ch07",)),
    8: ("ch08_self_triggered_cooperating_agents.ipynb", ("etmpc.theory.ch08",)),
}
DEFAULT_CHAPTERS = (2, 3)   # the chapters whose ledger entries declare their evidence kinds

_SWAPS = {"min": "max", "amin": "amax", "argmin": "argmax", "fmin": "fmax", "minimum": "maximum",
          "lambda_min": "lambda_max", "nanmin": "nanmax"}
_SWAPS.update({v: k for k, v in list(_SWAPS.items())})


# --------------------------------------------------------------------------
# mutation sites
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Mutant:
    """One mutation at one site of one function.

    ``qualname`` is ``function`` or ``Class.method`` (the unit that is recompiled);
    ``site`` numbers the sites of that unit in source order, ``variant`` the
    mutations of one site (``factor``: 0 is ``+ 1``, 1 is ``- 1``).
    """

    module: str
    qualname: str
    site: int
    variant: int
    operator: str
    lineno: int
    description: str

    @property
    def key(self) -> str:
        return f"{self.module}:{self.qualname}:{self.site}.{self.variant}"


def _module_path(module: str) -> Path:
    return REPO / (module.replace(".", "/") + ".py")


def _units(tree: ast.Module) -> Iterator[tuple[str, ast.FunctionDef | ast.AsyncFunctionDef]]:
    """Top-level functions and methods of top-level classes, as ``(qualname, node)``."""
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            yield node.name, node
        elif isinstance(node, ast.ClassDef):
            for sub in node.body:
                if isinstance(sub, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    yield f"{node.name}.{sub.name}", sub


def _skipped(fn: ast.AST) -> set[int]:
    """ids of the nodes (and their descendants) that are never mutated."""
    skip: set[int] = set()

    def mark(n: ast.AST) -> None:
        for d in ast.walk(n):
            skip.add(id(d))

    body = getattr(fn, "body", [])
    if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant):
        mark(body[0])                                        # the docstring
    for n in ast.walk(fn):
        if isinstance(n, (ast.Raise, ast.Assert, ast.JoinedStr)):
            mark(n)
        elif isinstance(n, ast.If) and any(isinstance(s, ast.Raise) for s in n.body):
            mark(n.test)                                     # validation: "if bad: raise"
            for s in n.body:
                mark(s)
        elif isinstance(n, ast.Subscript):
            mark(n.slice)                                    # indices
        elif isinstance(n, ast.keyword) and n.arg in ("axis", "dtype", "key"):
            mark(n.value)
        elif isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            mark(n.args)                                     # defaults and annotations
            for a in [*getattr(n, "decorator_list", []), getattr(n, "returns", None)]:
                if a is not None:
                    mark(a)
        elif isinstance(n, ast.AnnAssign):
            mark(n.annotation)
        elif isinstance(n, ast.Call) and _callee(n) is not None and (
                _callee(n) in ("range", "len", "print") or _callee(n).startswith(_VALIDATION)):
            mark(n)                                          # argument checks, loop bounds
    return skip


_VALIDATION = ("check_", "positive_", "nonnegative_", "as_matrix", "as_vector", "as_square", "_check")


def _callee(call: ast.Call) -> str | None:
    f = call.func
    return f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else None


def _norm_ord(call: ast.Call) -> tuple[str, ast.AST | None]:
    """Where a ``norm`` call's order is: ``("kw", node)``, ``("arg", node)`` or ``("none", None)``."""
    for k in call.keywords:
        if k.arg == "ord":
            return "kw", k.value
    if len(call.args) >= 2:
        return "arg", call.args[1]
    return "none", None


def _ord_value(node: ast.AST | None):
    if node is None:
        return None
    if isinstance(node, ast.Constant):
        return node.value
    if isinstance(node, ast.Attribute) and node.attr == "inf":
        return float("inf")
    return "?"


def _ord_swap(value):
    return {None: 1, 2: 1, 1: 2, float("inf"): 2, "fro": 2}.get(value)


def _candidates(fn: ast.AST) -> list[tuple[ast.AST, str, int, str]]:
    """``(node, operator, n_variants, text)`` for every mutable site of ``fn``, in source order."""
    skip = _skipped(fn)
    out = []
    for n in ast.walk(fn):
        if id(n) in skip:
            continue
        if isinstance(n, ast.BinOp) and isinstance(n.op, (ast.Add, ast.Sub)):
            out.append((n, "sign", 1, ast.unparse(n)))
            out.append((n, "drop", 1, ast.unparse(n)))
        elif isinstance(n, ast.UnaryOp) and isinstance(n.op, ast.USub) and not isinstance(n.operand, ast.Constant):
            out.append((n, "sign", 1, ast.unparse(n)))
        elif (isinstance(n, ast.Constant) and type(n.value) in (int, float) and not isinstance(n.value, bool)):
            out.append((n, "factor", 2, ast.unparse(n)))
        elif isinstance(n, ast.Name) and n.id in _SWAPS:
            out.append((n, "swap", 1, n.id))
        elif isinstance(n, ast.Attribute) and n.attr in _SWAPS:
            out.append((n, "swap", 1, ast.unparse(n)))
        elif (isinstance(n, ast.Call) and isinstance(n.func, (ast.Attribute, ast.Name))
              and (n.func.attr if isinstance(n.func, ast.Attribute) else n.func.id) == "norm"
              and _ord_swap(_ord_value(_norm_ord(n)[1])) is not None):
            out.append((n, "swap", 1, ast.unparse(n)))
    out.sort(key=lambda c: (getattr(c[0], "lineno", 0), getattr(c[0], "col_offset", 0), OPERATORS.index(c[1])))
    return out


def sites(module: str) -> list[Mutant]:
    """Every mutant of ``module`` (deterministic order)."""
    tree = ast.parse(_module_path(module).read_text(encoding="utf-8"))
    out = []
    for qualname, fn in _units(tree):
        for site, (node, op, n_var, text) in enumerate(_candidates(fn)):
            for variant in range(n_var):
                out.append(Mutant(module, qualname, site, variant, op, node.lineno,
                                  _describe(op, variant, text, node)))
    return out


def _describe(op: str, variant: int, text: str, node: ast.AST) -> str:
    text = text if len(text) <= 60 else text[:57] + "..."
    if op == "sign":
        if isinstance(node, ast.UnaryOp):
            return f"`{text}`: minus dropped"
        return f"`{text}`: {'+ -> -' if isinstance(node.op, ast.Add) else '- -> +'}"
    if op == "drop":
        return f"`{text}`: right term dropped"
    if op == "factor":
        return f"constant `{text}` {'+ 1' if variant == 0 else '- 1'}"
    if isinstance(node, ast.Call):
        old = _ord_value(_norm_ord(node)[1])
        return f"`{text}`: norm order {old!r} -> {_ord_swap(old)!r}"
    name = node.id if isinstance(node, ast.Name) else node.attr
    return f"`{text}`: {name} -> {_SWAPS[name]}"


class _Apply(ast.NodeTransformer):
    def __init__(self, target: ast.AST, op: str, variant: int) -> None:
        self.target, self.op, self.variant = target, op, variant

    def visit(self, node):
        if node is not self.target:
            return super().visit(node)
        op, v = self.op, self.variant
        if op == "sign" and isinstance(node, ast.BinOp):
            return ast.BinOp(node.left, ast.Sub() if isinstance(node.op, ast.Add) else ast.Add(), node.right)
        if op == "sign":
            return node.operand
        if op == "drop":
            return node.left
        if op == "factor":
            return ast.Constant(node.value + (1 if v == 0 else -1))
        if isinstance(node, ast.Name):
            return ast.Name(_SWAPS[node.id], node.ctx)
        if isinstance(node, ast.Attribute):
            return ast.Attribute(node.value, _SWAPS[node.attr], node.ctx)
        where, _ = _norm_ord(node)
        new = ast.Constant(_ord_swap(_ord_value(_norm_ord(node)[1])))
        call = copy.copy(node)
        if where == "kw":
            call.keywords = [ast.keyword("ord", new) if k.arg == "ord" else k for k in node.keywords]
        elif where == "arg":
            call.args = [node.args[0], new, *node.args[2:]]
        else:
            call.keywords = [*node.keywords, ast.keyword("ord", new)]
        return call


def mutated_source(m: Mutant) -> str:
    """The source of ``m.qualname``'s unit with the mutation applied (``from __future__`` first)."""
    tree = ast.parse(_module_path(m.module).read_text(encoding="utf-8"))
    for qualname, fn in _units(tree):
        if qualname == m.qualname:
            cands = _candidates(fn)
            node, op, n_var, _ = cands[m.site]
            if op != m.operator or m.variant >= n_var:
                raise ValueError(f"{m.key}: the source changed since the mutant was drawn")
            new_fn = _Apply(node, op, m.variant).visit(fn)
            ast.fix_missing_locations(new_fn)
            return "from __future__ import annotations\n" + ast.unparse(new_fn) + "\n"
    raise ValueError(f"{m.key}: no unit {m.qualname!r} in {m.module}")


def patch_code(m: Mutant) -> str:
    """Code for the kernel's first cell: compile the mutated unit into its module and rebind it."""
    cls, _, name = m.qualname.rpartition(".")
    return f"""
import importlib as _il, sys as _sys
_mod = _il.import_module({m.module!r})
_ns = {{}}
exec(compile({mutated_source(m)!r}, _mod.__file__, "exec"), _mod.__dict__, _ns)
_new = _ns[{name!r}]
_owner = getattr(_mod, {cls!r}) if {cls!r} else _mod
_old = _owner.__dict__[{name!r}]
setattr(_owner, {name!r}, _new)
for _m in list(_sys.modules.values()):
    if getattr(_m, "__name__", "").startswith("etmpc"):
        for _k, _v in list(vars(_m).items()):
            if _v is _old:
                setattr(_m, _k, _new)
del _il, _sys, _mod, _ns, _new, _owner, _old
"""


_PROFILE_CODE = """
import sys as _sys, json as _json, atexit as _atexit
_ETMPC_CALLED = set()
def _etmpc_profile(frame, event, arg):
    if event == "call" and frame.f_code.co_filename.endswith(tuple({files!r})):
        _ETMPC_CALLED.add((frame.f_code.co_filename, frame.f_code.co_qualname))
_sys.setprofile(_etmpc_profile)
import threading as _th
_th.setprofile(_etmpc_profile)
"""

_PROFILE_DUMP = """
import sys as _sys, json as _json
_sys.setprofile(None)
print("ETMPC_CALLED=" + _json.dumps(sorted(_ETMPC_CALLED)))
"""


# --------------------------------------------------------------------------
# running a notebook
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Outcome:
    """The ledger statuses and values one execution recorded (``errors``: the cells that raised)."""

    statuses: dict
    errors: tuple
    seconds: float
    called: tuple = ()
    ours: dict | None = None       # id -> the recorded "ours" (JSON text)


def run_notebook(chapter: int, mutant: Mutant | None, *, profile: bool = False,
                 timeout: float = TIMEOUT_S) -> Outcome:
    """Execute the chapter's notebook (mutated by ``mutant``) and read the statuses it recorded."""
    import nbformat
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    name, modules = CHAPTERS[chapter]
    nb = nbformat.read(BOOK / name, as_version=4)
    pre = []
    if profile:
        files = [str(_module_path(mod).relative_to(REPO)) for mod in modules]
        pre.append(nbformat.v4.new_code_cell(_PROFILE_CODE.format(files=files)))
    if mutant is not None:
        pre.append(nbformat.v4.new_code_cell(patch_code(mutant)))
    nb.cells = pre + nb.cells
    if profile:
        nb.cells.append(nbformat.v4.new_code_cell(_PROFILE_DUMP))
    t0 = time.perf_counter()
    stopped = None
    with tempfile.TemporaryDirectory(prefix="etmpc-mutant-") as tmp:
        # a scratch copy of book/ledger and book/results: the run writes only there
        ledger = Path(tmp) / "ledger"
        shutil.copytree(LEDGER, ledger)
        shutil.copytree(BOOK / "results", Path(tmp) / "results")
        (ledger / f"ch{chapter:02d}.json").unlink()
        env_before = os.environ.get("ETMPC_LEDGER_DIR")
        os.environ["ETMPC_LEDGER_DIR"] = str(ledger)
        try:
            client = NotebookClient(nb, timeout=timeout, kernel_name="python3", allow_errors=True,
                                    resources={"metadata": {"path": str(BOOK)}})
            try:
                client.execute()
            except (CellTimeoutError, DeadKernelError) as exc:   # a mutant that hangs or kills
                stopped = f"{type(exc).__name__}: {str(exc)[:120]}"
        finally:
            if env_before is None:
                os.environ.pop("ETMPC_LEDGER_DIR", None)
            else:
                os.environ["ETMPC_LEDGER_DIR"] = env_before
        out = ledger / f"ch{chapter:02d}.json"
        entries = json.loads(out.read_text(encoding="utf-8")) if out.is_file() else []
        statuses = {e["id"]: e["status"] for e in entries}
        ours = {e["id"]: json.dumps(e["ours"], sort_keys=True) for e in entries}
    errors, called = ([stopped] if stopped else []), ()
    for i, cell in enumerate(nb.cells):
        for o in cell.get("outputs", []):
            if o.get("output_type") == "error":
                errors.append(f"cell {i - len(pre)}: {o.get('ename')}: {str(o.get('evalue'))[:120]}")
            text = o.get("text", "") if o.get("output_type") == "stream" else ""
            if "ETMPC_CALLED=" in text:
                called = tuple(tuple(x) for x in json.loads(text.split("ETMPC_CALLED=", 1)[1].splitlines()[0]))
    return Outcome(statuses, tuple(errors), round(time.perf_counter() - t0, 1), called, ours)


# --------------------------------------------------------------------------
# the sample, the score
# --------------------------------------------------------------------------

def candidates(chapter: int, called: tuple) -> dict[tuple[str, str], list[Mutant]]:
    """The mutants of the functions the notebook executed, per ``(module, function)``."""
    _, modules = CHAPTERS[chapter]
    by_unit: dict[tuple[str, str], list[Mutant]] = {}
    for mod in modules:
        rel = str(_module_path(mod))
        for m in sites(mod):
            if any(rel.endswith(f) and (q == m.qualname) for f, q in called):
                by_unit.setdefault((mod, m.qualname), []).append(m)
    return by_unit


def select(chapter: int, called: tuple, budget: int, seed: int = SEED) -> list[Mutant]:
    """Up to ``budget`` mutants of the functions the notebook executed, round-robin over them (seeded)."""
    by_unit = candidates(chapter, called)
    rng = np.random.default_rng([seed, chapter])
    units = sorted(by_unit)
    rng.shuffle(units)
    queues = {u: [by_unit[u][i] for i in rng.permutation(len(by_unit[u]))] for u in units}
    chosen: list[Mutant] = []
    while len(chosen) < budget and any(queues.values()):
        for u in units:
            if queues[u] and len(chosen) < budget:
                chosen.append(queues[u].pop(0))
    return chosen


def formula_claims(chapter: int) -> list[str]:
    """The ids of the chapter's formula-level claims (see the module docstring)."""
    entries = json.loads((LEDGER / f"ch{chapter:02d}.json").read_text(encoding="utf-8"))
    return [e["id"] for e in entries
            if (e.get("check") or {}).get("evidence_kind") in FORMULA_KINDS
            and e["status"] != "not-given-in-thesis"]


def theory_hash(chapters) -> str:
    h = hashlib.sha256()
    for ch in sorted(chapters):
        for mod in CHAPTERS[ch][1]:
            h.update(mod.encode())
            h.update(_module_path(mod).read_bytes())
    return h.hexdigest()[:16]


def _commit() -> str:
    """The commit, with ``+changes`` when ``etmpc`` or ``book`` differ from it."""
    from etmpc.analysis.artifacts import _git   # the sweeps' provenance reads git the same way

    head = _git("rev-parse", "--short", "HEAD")
    if not head:
        return "unknown"
    return head + ("+changes" if _git("status", "--porcelain", "--", "etmpc", "book") else "")


def _run_one(args):
    chapter, mutant = args
    return mutant, run_notebook(chapter, mutant)


def score(chapter: int, baseline: Outcome, results: list[tuple[Mutant, Outcome]]) -> dict:
    """Per claim: killed by which mutants, errored under which; the chapter's score."""
    claims = formula_claims(chapter)
    per_claim = {}
    for cid in claims:
        base = baseline.statuses.get(cid)
        killers = [m.key for m, o in results if cid in o.statuses and o.statuses[cid] != base]
        errored = [m.key for m, o in results if cid not in o.statuses]
        moved = [m.key for m, o in results if cid in o.statuses and o.statuses[cid] == base
                 and (o.ours or {}).get(cid) != (baseline.ours or {}).get(cid)]
        per_claim[cid] = {"baseline": base, "killed_by": killers, "errored_under": errored,
                          "value_moved_under": moved}
    killed = [c for c, v in per_claim.items() if v["killed_by"]]
    return {"claims": per_claim, "n_claims": len(claims), "n_killed": len(killed),
            "insensitive": [c for c in claims if not per_claim[c]["killed_by"]]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--chapters", default=",".join(map(str, DEFAULT_CHAPTERS)),
                    help="comma-separated chapter numbers (default: %(default)s)")
    ap.add_argument("--budget", type=int, default=BUDGET,
                    help="at most this many mutants per chapter, a seeded sample (default: all of them)")
    ap.add_argument("--seed", type=int, default=SEED)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--out", type=Path, default=OUT)
    a = ap.parse_args(argv)
    chapters = [int(c) for c in a.chapters.split(",") if c]
    for ch in chapters:
        if ch not in CHAPTERS:
            ap.error(f"--chapters: no theory module is mapped for chapter {ch}; known: {sorted(CHAPTERS)}")
    if a.budget is not None and a.budget < 1:
        ap.error("--budget must be >= 1")
    t0 = time.perf_counter()
    # the chapters run now replace theirs in the file; the others are kept (each with its own hash)
    old = json.loads(a.out.read_text(encoding="utf-8")) if a.out.is_file() else {}
    if old and (old.get("seed"), old.get("operators")) != (a.seed, list(OPERATORS)):
        old = {}
    report = {"seed": a.seed, "operators": list(OPERATORS),
              "chapters": {k: v for k, v in old.get("chapters", {}).items() if int(k) not in chapters}}
    for ch in chapters:
        base = run_notebook(ch, None, profile=True)
        recorded = {e["id"]: e["status"] for e in json.loads((LEDGER / f"ch{ch:02d}.json").read_text())}
        if base.errors or base.statuses != recorded:
            diff = {k: (recorded.get(k), base.statuses.get(k)) for k in set(recorded) | set(base.statuses)
                    if recorded.get(k) != base.statuses.get(k)}
            print(f"chapter {ch}: the unmutated run does not reproduce the ledger: errors {base.errors}, "
                  f"statuses (recorded, run) {diff}", file=sys.stderr)
            return 1
        n_cand = sum(len(v) for v in candidates(ch, base.called).values())
        chosen = select(ch, base.called, n_cand if a.budget is None else a.budget, a.seed)
        print(f"chapter {ch}: baseline {base.seconds} s, {len(base.called)} theory functions executed, "
              f"{len(chosen)} mutants", flush=True)
        with ProcessPoolExecutor(max_workers=a.jobs) as pool:
            results = list(pool.map(_run_one, [(ch, m) for m in chosen]))
        for m, o in results:
            flips = sorted(k for k in o.statuses if o.statuses[k] != base.statuses.get(k))
            print(f"  {m.key:55s} {m.operator:6s} {o.seconds:6.1f} s  flips {flips}"
                  + (f"  errors {len(o.errors)}" if o.errors else ""), flush=True)
        sc = score(ch, base, results)
        sc["mutants"] = [{**asdict(m), "key": m.key,
                          "flips": sorted(k for k in o.statuses if o.statuses[k] != base.statuses.get(k)),
                          "errors": list(o.errors)} for m, o in results]
        sc["functions_executed"] = len(base.called)
        sc["theory_hash"], sc["commit"] = theory_hash([ch]), _commit()
        sc["budget"], sc["candidates"] = a.budget, sum(len(v) for v in candidates(ch, base.called).values())
        sc["wall_s"] = round(sum(o.seconds for _, o in results) + base.seconds)
        report["chapters"][str(ch)] = sc
    n = sum(c["n_claims"] for c in report["chapters"].values())
    k = sum(c["n_killed"] for c in report["chapters"].values())
    report["n_claims"], report["n_killed"] = n, k
    report["score"] = round(k / n, 4) if n else None
    report["chapters"] = dict(sorted(report["chapters"].items(), key=lambda kv: int(kv[0])))
    print(f"{round(time.perf_counter() - t0)} s")
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps(report, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"mutation score: {k} of {n} formula-level claims killed -> {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
