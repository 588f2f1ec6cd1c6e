"""Heavy sweeps as files: computed once by ``make sweeps``, read by the notebooks, spot-checked by ``make test``.

A sweep of many closed loops (perturbed seeds over schemes, a grid of
thresholds, ...) is declared once, as a :class:`SweepSpec` (in
:mod:`etmpc.examples.sweeps`, the registry of the book's sweeps). Then

* :func:`compute_sweep` runs it with :func:`~etmpc.analysis.run_sweep`
  (serially, on joblib workers or on a dask cluster) and
  :func:`write_artifact` writes ``book/results/sweeps/<name>.json``: one record
  per run (parameters, seed, metrics, failure) and its provenance;
* :func:`read_sweep` reads it back as a table, and **fails** if the file was
  computed with other code (a hash of the etmpc source, a hash of the sweep's
  own code) or another grid or other seeds than the spec declares now;
* :func:`check_sweep` runs a few (grid point, seed) pairs of the file again in
  this process and compares them with the file bit for bit.

:mod:`etmpc.examples.sweeps` names the book's sweeps: its ``load_sweep(name)`` and
``spot_check(name)`` are :func:`read_sweep` and :func:`check_sweep` of a registered spec.

The file is JSON with sorted keys; floats are written as their ``repr``
(shortest round-trip text, read back to the same bits); NaN and infinities are
refused. It has two parts:

``content``
    What the code, the grid and the seeds determine: the records, the grid,
    the seeds, the headline point, the two hashes, the package versions. It is
    byte-identical whichever backend or worker count computed it.
``volatile``
    What describes one computation: wall time, backend and worker count, the
    git commit (and whether the tree was clean), the machine (platform, CPU
    count, the BLAS libraries and the kernel they picked, from threadpoolctl).

Bit-for-bit agreement is a property of one machine: OpenBLAS picks its kernels
by CPU, so a spot check on another CPU may differ in the last bits. On a CPU
whose BLAS kernel is not the file's, a spot check therefore compares floats to
:data:`CROSS_CPU_RTOL` (integers, booleans and failures still exactly), and its
report says so, naming both kernels (:func:`sweep_rtol`).
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import inspect
import json
import math
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Mapping, Sequence

import numpy as np

from .._validation import check_callable, nonnegative_int, positive_int

if TYPE_CHECKING:
    import pandas as pd
    from distributed import Client

__all__ = ["CROSS_CPU_RTOL", "SpotCheck", "SpotCheckReport", "StaleSweepError", "SweepArtifact", "SweepSpec",
           "check_sweep", "compute_sweep", "etmpc_source_hash", "metrics_agree", "read_sweep", "seed_summaries",
           "spec_summaries", "sweep_code_hash", "sweep_rtol", "sweeps_dir", "write_artifact"]

FORMAT = 1
"""The version of the file layout (``content["format"]``)."""

VERSIONED = ("numpy", "scipy", "casadi", "cvxpy", "pandas")
"""The packages whose versions the provenance records (with Python's)."""

_REMAKE = "make sweeps"


class StaleSweepError(RuntimeError):
    """A sweep file that does not belong to the code running now (recompute it: ``make sweeps``)."""


# ---------------------------------------------------------------------------------------------- the spec


@dataclass(frozen=True)
class SweepSpec:
    """A sweep of the book, declared once.

    Attributes
    ----------
    name : str
        The file's name, ``book/results/sweeps/<name>.json`` (letters, digits, ``_``, ``-``).
    run : callable
        ``run(**params, seed=seed) -> {metric: number}``, a module-level
        function of an importable module (it travels to joblib and dask
        workers by reference).
    grid : mapping of str to sequence
        ``{parameter: values}`` as for :func:`~etmpc.analysis.run_sweep`
        (the last parameter changes fastest); stored as a tuple of
        ``(name, values)`` pairs.
    seeds : int or sequence of int
        A count (``0, 1, ...``) or the seeds; stored as a tuple.
    headline : mapping of str to value
        The grid point the page leads with (always spot-checked, at its first seed).
    metrics : sequence of str, optional
        The metrics ``run`` returns; if given, :func:`compute_sweep` checks them.
    failed_if : callable, optional
        ``failed_if(metrics) -> reason or None`` (module-level, as ``run``), see
        :func:`~etmpc.analysis.run_sweep`.
    page : str
        Where the book reads the sweep (e.g. ``"book/ch07_self_triggered_nonholonomic.ipynb"``).
    """

    name: str
    run: Callable[..., Mapping[str, Any]]
    grid: Any
    seeds: Any
    headline: Mapping[str, Any]
    metrics: tuple[str, ...] | None = None
    failed_if: Callable[[Mapping[str, Any]], str | None] | None = None
    page: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or not all(ch.isalnum() or ch in "_-" for ch in self.name) \
                or self.name.startswith("_"):
            raise ValueError(f"name must be letters, digits, '_' or '-' and not start with '_' (a file name), "
                             f"got {self.name!r}")
        check_callable("run", self.run)
        check_callable("failed_if", self.failed_if, required=False)
        for what, fn in (("run", self.run), ("failed_if", self.failed_if)):
            if fn is not None and ("<" in getattr(fn, "__qualname__", "<")
                                   or getattr(fn, "__module__", "__main__") in (None, "__main__")):
                raise ValueError(f"{what} must be a module-level function of an importable module (it is hashed "
                                 f"and sent to workers by reference), got {fn!r}: define it at module level")
        if not isinstance(self.grid, (Mapping, tuple, list)):
            raise TypeError(f"grid must be a mapping of parameter name -> values, got {type(self.grid).__name__}")
        pairs = tuple(self.grid.items()) if isinstance(self.grid, Mapping) else tuple(self.grid)
        for k, vals in pairs:
            if isinstance(vals, (str, bytes, Mapping, set, frozenset)) or not hasattr(vals, "__iter__"):
                raise TypeError(f"grid[{k!r}] must be a list of values, got {type(vals).__name__} ({vals!r}); "
                                f"write [{vals!r}] for a single value")
        grid = tuple((str(k), tuple(_plain(v, f"grid[{k!r}]") for v in vals)) for k, vals in pairs)
        for k, vals in grid:
            if not vals:
                raise ValueError(f"grid[{k!r}] is empty: give at least one value")
        object.__setattr__(self, "grid", grid)
        if isinstance(self.seeds, (int, np.integer)) and not isinstance(self.seeds, bool):
            seeds = tuple(range(positive_int("seeds", self.seeds)))
        else:
            seeds = tuple(nonnegative_int("seed", s) for s in self.seeds)
        if not seeds or len(set(seeds)) != len(seeds):
            raise ValueError(f"seeds must be distinct and not empty, got {self.seeds!r}")
        object.__setattr__(self, "seeds", seeds)
        head = {str(k): _plain(v, f"headline[{k!r}]") for k, v in dict(self.headline).items()}
        values = dict(grid)
        if set(head) != set(values) or any(head[k] not in values[k] for k in head):
            raise ValueError(f"headline must be a point of the grid (one value of each parameter "
                             f"{list(values)}), got {head!r}")
        object.__setattr__(self, "headline", head)
        if self.metrics is not None:
            object.__setattr__(self, "metrics", tuple(str(m) for m in self.metrics))

    @property
    def grid_dict(self) -> dict[str, list]:
        """The grid as :func:`~etmpc.analysis.run_sweep` takes it."""
        return {k: list(v) for k, v in self.grid}

    @property
    def n_runs(self) -> int:
        return math.prod(len(v) for _, v in self.grid) * len(self.seeds)


# ---------------------------------------------------------------------------------------------- hashes


def _package_root() -> Path:
    import etmpc

    return Path(etmpc.__file__).resolve().parent


def etmpc_source_hash(root: str | os.PathLike[str] | None = None) -> str:
    """sha256 of the etmpc package source: every ``**/*.py`` under ``root`` (default: the imported etmpc).

    The files are taken in sorted order of their paths relative to ``root``;
    each contributes its path, its length and its bytes, so that no two trees
    hash alike by a shift of bytes between files.
    """
    base = _package_root() if root is None else Path(root).resolve()
    digest = hashlib.sha256()
    files = sorted((p.relative_to(base).as_posix(), p) for p in base.rglob("*.py") if "__pycache__" not in p.parts)
    if not files:
        raise FileNotFoundError(f"no .py files under {base}: root must be the etmpc package folder")
    for rel, path in files:
        data = path.read_bytes()
        digest.update(f"{rel}\0{len(data)}\0".encode())
        digest.update(data)
    return digest.hexdigest()


def sweep_code_hash(spec: SweepSpec) -> str:
    """sha256 of the sweep's own code: the source of ``run`` (and ``failed_if``) and of the modules defining them."""
    digest = hashlib.sha256()
    for fn in (spec.run, spec.failed_if):
        if fn is None:
            continue
        module = sys.modules.get(fn.__module__) or inspect.getmodule(fn)
        for text in (inspect.getsource(fn), inspect.getsource(module)):
            data = text.encode()
            digest.update(f"{fn.__module__}.{fn.__qualname__}\0{len(data)}\0".encode())
            digest.update(data)
    return digest.hexdigest()


def _versions() -> dict[str, str]:
    out = {"python": platform.python_version()}
    for name in VERSIONED:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _git(*args: str) -> str | None:
    try:
        done = subprocess.run(["git", "-C", str(_package_root().parent), *args], capture_output=True, text=True,
                              timeout=20, check=True)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout.strip()


def _machine() -> dict[str, Any]:
    from threadpoolctl import threadpool_info

    keep = ("internal_api", "version", "architecture", "num_threads")
    blas = [{k: d[k] for k in keep if k in d} for d in threadpool_info()]
    return {"platform": platform.platform(), "machine": platform.machine(), "cpu_count": os.cpu_count(),
            "blas": sorted(blas, key=lambda d: json.dumps(d, sort_keys=True))}


def _blas_kernels(machine: Mapping[str, Any]) -> list[str]:
    return sorted({str(d.get("architecture")) for d in machine.get("blas", []) if d.get("architecture")})


# ---------------------------------------------------------------------------------------------- JSON


def _plain(value: Any, where: str) -> Any:
    """``value`` as a JSON value of its own kind: bool, int, float (finite), str, None; lists of those."""
    if value is None or isinstance(value, (bool, np.bool_)):
        return None if value is None else bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        if not math.isfinite(v):
            raise ValueError(f"{where} is {v!r}: NaN and infinities are not written to a sweep file "
                             f"(a failed run has its failure string instead)")
        return v
    if isinstance(value, str):
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    raise TypeError(f"{where} is a {type(value).__name__} ({value!r}): a sweep file holds numbers, bools and "
                    f"strings; return plain numbers from run")


def _compact(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, allow_nan=False, ensure_ascii=False, separators=(", ", ": "))


def _dumps(obj: Any, indent: int = 0) -> str:
    """Deterministic JSON: sorted keys, floats as repr, NaN refused. The dicts of the top two levels have one key a
    line, a list of dicts (the records) one dict a line, anything else is on one line."""
    pad = " " * (indent + 1)
    if isinstance(obj, dict) and indent < 2:
        items = [f"{pad}{_compact(str(k))}: {_dumps(obj[k], indent + 1).strip()}" for k in sorted(obj)]
        text = "{\n" + ",\n".join(items) + "\n" + " " * indent + "}" if items else "{}"
    elif isinstance(obj, list) and obj and all(isinstance(v, dict) for v in obj):
        text = "[\n" + ",\n".join(pad + _compact(v) for v in obj) + "\n" + " " * indent + "]"
    else:
        text = _compact(obj)
    return text + "\n" if indent == 0 else text


# ---------------------------------------------------------------------------------------------- the artifact


@dataclass(frozen=True)
class SweepArtifact:
    """A computed sweep: what its file holds.

    Attributes
    ----------
    name : str
    content : mapping
        The deterministic part (see the module docstring): ``format``,
        ``name``, ``run`` (``module:qualname``), ``grid`` (``[[parameter,
        values], ...]``), ``seeds``, ``headline``, ``params``, ``metrics``,
        ``records`` (``{"params", "seed", "metrics", "failure"}`` per run, grid
        point major, seed minor; a failed run keeps only its finite metrics),
        ``etmpc_source_sha256``, ``sweep_code_sha256``, ``versions``.
    volatile : mapping
        ``wall_time_s``, ``backend``, ``n_jobs``, ``git_commit``, ``git_clean``, ``machine``.
    """

    name: str
    content: Mapping[str, Any]
    volatile: Mapping[str, Any] = field(default_factory=dict)

    @property
    def records(self) -> list[dict]:
        return self.content["records"]

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(self.content["seeds"])

    @property
    def provenance(self) -> dict[str, Any]:
        """Everything but the records: the content's provenance and the volatile fields."""
        return {**{k: v for k, v in self.content.items() if k != "records"}, **self.volatile}

    @property
    def table(self) -> pd.DataFrame:
        """The runs as :func:`~etmpc.analysis.run_sweep` returns them: ``<parameters> | seed | <metrics> |
        failure`` (NaN where a failed run has no value)."""
        import pandas as pd

        names, metrics = list(self.content["params"]), list(self.content["metrics"])
        rows = [{**r["params"], "seed": r["seed"], **r["metrics"], "failure": r["failure"]} for r in self.records]
        return pd.DataFrame.from_records(rows, columns=[*names, "seed", *metrics, "failure"])

    @property
    def n_failed(self) -> int:
        return sum(1 for r in self.records if r["failure"])

    def content_bytes(self) -> bytes:
        """The content as it is written (byte-identical across backends and worker counts)."""
        return _dumps(self.content).encode()

    def to_bytes(self) -> bytes:
        """The whole file."""
        return _dumps({"content": self.content, "volatile": self.volatile}).encode()


def _records(df: pd.DataFrame, names: Sequence[str], metrics: Sequence[str]) -> list[dict]:
    out = []
    for i, row in enumerate(df.to_dict("records")):
        failure = str(row["failure"])
        values = {}
        for m in metrics:
            v = row[m]
            if failure and isinstance(v, (float, np.floating)) and not math.isfinite(float(v)):
                continue      # a failed run's missing or NaN metric: its failure says why
            values[m] = _plain(v, f"run {i} ({failure or 'no failure'}): metric {m!r}")
        out.append({"params": {k: _plain(row[k], f"parameter {k!r}") for k in names},
                    "seed": int(row["seed"]), "metrics": values, "failure": failure})
    return out


def _content(spec: SweepSpec, df: pd.DataFrame) -> dict[str, Any]:
    from .sweep import _layout

    names, metrics = _layout(df)
    if spec.metrics is not None and list(metrics) != list(spec.metrics):
        raise ValueError(f"sweep {spec.name!r}: run returned the metrics {list(metrics)}, the spec declares "
                         f"{list(spec.metrics)}: update SweepSpec.metrics or run")
    return {"format": FORMAT, "name": spec.name, "run": f"{spec.run.__module__}:{spec.run.__qualname__}",
            "grid": [[k, list(v)] for k, v in spec.grid], "seeds": list(spec.seeds), "headline": dict(spec.headline),
            "params": list(names), "metrics": list(metrics), "records": _records(df, names, metrics),
            "etmpc_source_sha256": etmpc_source_hash(), "sweep_code_sha256": sweep_code_hash(spec),
            "versions": _versions()}


def compute_sweep(spec: SweepSpec, *, backend: str | None = None, n_jobs: int | None = None,
                  address: str | None = None, client: Client | None = None,
                  progress: bool | None = None) -> SweepArtifact:
    """Run a sweep with :func:`~etmpc.analysis.run_sweep` and collect its records and provenance.

    Parameters
    ----------
    spec : SweepSpec
    backend, n_jobs, address, client, progress
        As for :func:`~etmpc.analysis.run_sweep` (the content does not depend on them).

    Returns
    -------
    SweepArtifact

    Raises
    ------
    ValueError
        A metric that is NaN or infinite in a run that did not fail, or metrics other than ``spec.metrics``.
    """
    from .sweep import run_sweep

    if not isinstance(spec, SweepSpec):
        raise TypeError(f"spec must be a SweepSpec, got {type(spec).__name__}")
    t0 = time.perf_counter()
    df = run_sweep(spec.run, spec.grid_dict, list(spec.seeds), backend=backend, n_jobs=n_jobs, address=address,
                   client=client, failed_if=spec.failed_if, progress=progress)
    wall = time.perf_counter() - t0
    content = _content(spec, df)
    if backend is None:
        backend = "dask" if (address is not None or client is not None) else ("serial" if n_jobs == 1 else "joblib")
    if backend == "serial":
        n_jobs = 1
    elif backend == "joblib" and n_jobs is None:
        n_jobs = os.cpu_count() or 1
    commit = _git("rev-parse", "HEAD")
    status = _git("status", "--porcelain", "--untracked-files=no") if commit else None
    volatile = {"wall_time_s": round(wall, 3), "backend": backend, "n_jobs": n_jobs, "git_commit": commit,
                "git_clean": None if status is None else status == "", "machine": _machine()}
    return SweepArtifact(spec.name, content, volatile)


def sweeps_dir() -> Path:
    """``book/results/sweeps``: beside the ledger folder (found as :func:`etmpc.ledger.results_dir` finds it:
    from the working directory upwards, or ``ETMPC_LEDGER_DIR``)."""
    from ..ledger.savings import results_dir

    return results_dir() / "sweeps"


def _path(name: str, folder: str | os.PathLike[str] | None) -> Path:
    return (sweeps_dir() if folder is None else Path(folder)) / f"{name}.json"


def write_artifact(artifact: SweepArtifact, folder: str | os.PathLike[str] | None = None) -> Path:
    """Write ``<folder>/<name>.json`` (default folder :func:`sweeps_dir`); returns its path."""
    if not isinstance(artifact, SweepArtifact):
        raise TypeError(f"artifact must be a SweepArtifact (of compute_sweep), got {type(artifact).__name__}")
    data = artifact.to_bytes()        # refuses NaN before anything is written
    path = _path(artifact.name, folder)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)
    return path


def _spec(spec: SweepSpec) -> SweepSpec:
    if not isinstance(spec, SweepSpec):
        raise TypeError(f"spec must be a SweepSpec, got {type(spec).__name__}; to name one of the book's sweeps, "
                        f"use etmpc.examples.sweeps.load_sweep / spot_check")
    return spec


def _short(h: Any) -> str:
    return f"{str(h)[:12]}..." if h else repr(h)


def read_sweep(spec: SweepSpec, folder: str | os.PathLike[str] | None = None) -> SweepArtifact:
    """Read a sweep's file, checked against the code running now.

    Parameters
    ----------
    spec : SweepSpec
        The sweep (the book's, by name: :func:`etmpc.examples.sweeps.load_sweep`).
    folder : path-like, optional
        Default :func:`sweeps_dir` (``book/results/sweeps``).

    Returns
    -------
    SweepArtifact
        With :attr:`~SweepArtifact.table` and :attr:`~SweepArtifact.provenance`.

    Raises
    ------
    FileNotFoundError
        No file: compute it with ``make sweeps``.
    StaleSweepError
        The file was computed with another etmpc source, other sweep code, another grid, other seeds or
        another headline than the spec declares now: recompute it with ``make sweeps``.
    """
    spec = _spec(spec)
    path = _path(spec.name, folder)
    remake = f"recompute it with `{_REMAKE}` (python book/_tools/make_sweeps.py --only {spec.name})"
    if not path.is_file():
        raise FileNotFoundError(f"no sweep file {path}: {remake}")
    data = json.loads(path.read_text(encoding="utf-8"))
    content, volatile = data.get("content", {}), data.get("volatile", {})
    if content.get("format") != FORMAT or content.get("name") != spec.name:
        raise StaleSweepError(f"{path} is not a sweep file of format {FORMAT} named {spec.name!r}: {remake}")
    problems = []
    for key, now, what in (("etmpc_source_sha256", etmpc_source_hash(), "the etmpc source"),
                           ("sweep_code_sha256", sweep_code_hash(spec), "the sweep's code")):
        if content.get(key) != now:
            problems.append(f"{what} has changed (sha256 {_short(content.get(key))} in the file, {_short(now)} now)")
    for key, now in (("grid", [[k, list(v)] for k, v in spec.grid]), ("seeds", list(spec.seeds)),
                     ("headline", dict(spec.headline))):
        if content.get(key) != now:
            problems.append(f"the {key} {'differ' if key == 'seeds' else 'differs'} (file {content.get(key)!r}, "
                            f"spec {now!r})")
    if problems:
        raise StaleSweepError(f"{path} was computed with other code or another spec: {'; '.join(problems)}: "
                              f"{remake}")
    return SweepArtifact(spec.name, content, volatile)


# ---------------------------------------------------------------------------------------------- spot checks


@dataclass(frozen=True)
class SpotCheck:
    """One run of the file done again: ``same`` when every metric has the same bits and the failure reads the same."""

    params: Mapping[str, Any]
    seed: int
    expected: Mapping[str, Any]
    got: Mapping[str, Any]
    same: bool
    differences: tuple[str, ...] = ()


@dataclass(frozen=True)
class SpotCheckReport:
    """The spot checks of one sweep file (:func:`check_sweep`)."""

    name: str
    checks: tuple[SpotCheck, ...]
    note: str = ""

    @property
    def ok(self) -> bool:
        return all(c.same for c in self.checks)

    def text(self) -> str:
        n_bad = sum(not c.same for c in self.checks)
        how = "to a tolerance" if "rtol" in self.note else "bit for bit"
        lines = [f"sweep {self.name!r}: {len(self.checks) - n_bad} of {len(self.checks)} spot checks {how} "
                 f"the same as the file"]
        for c in self.checks:
            if not c.same:
                lines.append(f"  {c.params} seed {c.seed}: " + "; ".join(c.differences))
        if self.note:
            lines.append(self.note)
        return "\n".join(lines)


CROSS_CPU_RTOL = 1e-6
"""Relative tolerance of a float metric compared on a CPU whose BLAS kernel is not the file's.

Measured: the Chapter 7 closed loops under OpenBLAS's Sandybridge kernel differ from the
Haswell-computed file by at most 2e-8 (relative); 1e-6 leaves a margin and is far below
anything a page prints.
"""


def _same_value(a: Any, b: Any, rtol: float = 0.0) -> bool:
    """Equality of two metric values: bit for bit (``rtol = 0``), or floats to ``rtol``
    (integers and booleans exactly; an int column read as floats compares by value)."""
    if isinstance(a, bool) or isinstance(b, bool):
        return type(a) is type(b) and a == b
    if isinstance(a, int) and isinstance(b, int):
        return a == b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if float(a).hex() == float(b).hex():
            return True
        both_int = float(a).is_integer() and float(b).is_integer()
        return bool(rtol) and not both_int and abs(float(a) - float(b)) <= rtol * max(abs(float(a)), abs(float(b)))
    return a == b


def metrics_agree(expected: Mapping[str, Any], got: Mapping[str, Any], rtol: float = 0.0) -> bool:
    """Whether two runs' metrics agree: the same names, and each value per :func:`_same_value`
    (bit for bit when ``rtol = 0``; see :func:`sweep_rtol`)."""
    return set(expected) == set(got) and all(_same_value(expected[m], got[m], rtol) for m in expected)


def sweep_rtol(artifact: SweepArtifact) -> float:
    """0 (bit for bit) when this process uses the BLAS kernel(s) that computed ``artifact``, else
    :data:`CROSS_CPU_RTOL`."""
    then, now = _blas_kernels(artifact.volatile.get("machine", {})), _blas_kernels(_machine())
    return 0.0 if then == now else CROSS_CPU_RTOL


def _compare(expected: Mapping[str, Any], got: Mapping[str, Any], rtol: float = 0.0) -> tuple[str, ...]:
    diffs = []
    if expected["failure"] != got["failure"]:
        diffs.append(f"failure {expected['failure']!r} in the file, {got['failure']!r} now")
    e, g = expected["metrics"], got["metrics"]
    for m in sorted(set(e) | set(g)):
        if m not in e or m not in g:
            diffs.append(f"{m!r} {'missing in the file' if m not in e else 'missing now'}")
        elif not _same_value(e[m], g[m], rtol):
            diffs.append(f"{m} = {e[m]!r} in the file, {g[m]!r} now")
    return tuple(diffs)


def _pick(artifact: SweepArtifact, spec: SweepSpec, n: int, seed: int) -> list[int]:
    """Indices of the records to check: the headline point's first seed, then ``n`` others drawn with ``seed``."""
    records = artifact.records
    head = next(i for i, r in enumerate(records) if r["params"] == spec.headline and r["seed"] == spec.seeds[0])
    others = [i for i in range(len(records)) if i != head]
    rng = np.random.default_rng(seed)
    drawn = rng.choice(len(others), size=min(n, len(others)), replace=False) if others else []
    return [head, *sorted(others[int(j)] for j in drawn)]


def check_sweep(spec: SweepSpec, n: int = 3, seed: int = 0,
               folder: str | os.PathLike[str] | None = None) -> SpotCheckReport:
    """Run ``n`` seeded random (grid point, seed) pairs of a sweep's file again, plus the headline point's first
    seed, in this process, and compare them with the file bit for bit.

    Parameters
    ----------
    spec : SweepSpec
        The sweep (the book's, by name: :func:`etmpc.examples.sweeps.spot_check`); the file is read with
        :func:`read_sweep` (which fails if it is stale).
    n : int
        How many pairs besides the headline (all of them if the sweep has fewer).
    seed : int
        Seed of the draw of the pairs.
    folder : path-like, optional
        Default :func:`sweeps_dir`.

    Returns
    -------
    SpotCheckReport
        ``.ok`` when every check agrees; ``.text()`` lists the differences.
    """
    from .sweep import _layout, run_sweep

    spec = _spec(spec)
    n = nonnegative_int("n", n)
    seed = nonnegative_int("seed", seed)
    artifact = read_sweep(spec, folder)
    rtol = sweep_rtol(artifact)
    checks = []
    for i in _pick(artifact, spec, n, seed):
        rec = artifact.records[i]
        df = run_sweep(spec.run, {k: [v] for k, v in rec["params"].items()}, [rec["seed"]], backend="serial",
                       failed_if=spec.failed_if, progress=False)
        got = _records(df, *_layout(df))[0]
        diffs = _compare(rec, got, rtol)
        checks.append(SpotCheck(rec["params"], rec["seed"], rec["metrics"], got["metrics"], not diffs, diffs))
    then, now = _blas_kernels(artifact.volatile.get("machine", {})), _blas_kernels(_machine())
    note = ""
    if then != now:
        note = (f"the file was computed with the BLAS kernel(s) {then}, this process uses {now}: floats were "
                f"compared to rtol {CROSS_CPU_RTOL:g}, not bit for bit (last bits differ between CPUs); "
                f"recompute the file on this machine (`{_REMAKE}`) for a bit-for-bit check")
    elif artifact.content.get("versions") != _versions():
        note = f"the package versions differ from the file's ({artifact.content.get('versions')}, now {_versions()})"
    return SpotCheckReport(spec.name, tuple(checks), note)


# ---------------------------------------------------------------------------------------------- summaries


def seed_summaries(table: pd.DataFrame, by: str, *, together: bool = True) -> dict[Any, Any]:
    """One :class:`~etmpc.analysis.SeedSummary` per value of the parameter ``by`` of a sweep's table.

    Parameters
    ----------
    table : pandas.DataFrame
        A table of :func:`~etmpc.analysis.run_sweep` or :attr:`SweepArtifact.table` with one parameter ``by``
        (and seeds).
    by : str
        The parameter (e.g. ``"scheme"``), in the order of the table.
    together : bool
        Common random numbers: a seed that fails at one value counts as failed at every value (its failure
        reads ``"<value>: <failure>"`` there), so that every summary has the same seeds and ratios of two
        values pair the same draws.

    Returns
    -------
    dict
        ``{value: SeedSummary}``.
    """
    from .seeds import SeedRun, SeedSummary, failure_kind
    from .sweep import _layout

    names, metrics = _layout(table)
    if names != [by]:
        raise ValueError(f"by must be the table's only parameter, got by={by!r} for the parameters {names}")
    first_failure: dict[int, tuple[str, str]] = {}
    for value, seed, failure in zip(table[by], table["seed"], table["failure"]):
        if failure and int(seed) not in first_failure:
            kind = failure_kind(failure)
            first_failure[int(seed)] = (f"{value}: {failure}", f"{value}: {kind}" if kind else "")
    out: dict[Any, list] = {}
    for rec in table.to_dict("records"):
        s, failure = int(rec["seed"]), str(rec["failure"])
        kind = failure_kind(failure)
        values = {m: rec[m] for m in metrics if not (isinstance(rec[m], float) and math.isnan(rec[m]))}
        if not failure and together and s in first_failure:
            failure, kind = first_failure[s]
        out.setdefault(rec[by], []).append(SeedRun(s, values, failure, kind))
    return {k: SeedSummary(tuple(v)) for k, v in out.items()}


def spec_summaries(spec: SweepSpec, by: str, *, seeds: int | None = None, overrides: tuple = (),
                   together: bool = False, n_jobs: int | None = None) -> dict[Any, Any]:
    """The sweep ``spec`` as one :class:`~etmpc.analysis.SeedSummary` per value of ``by``.

    From its file (:func:`read_sweep`, checked against the code) when the page
    asks for the declared sweep: no ``overrides`` of the example and ``seeds``
    the declared count (``None``: the declared seeds). Otherwise (a reader
    changed a parameter and reruns the page) the sweep is computed here, live,
    by the same ``run`` with ``overrides=...``, on ``n_jobs`` worker processes.

    Parameters
    ----------
    by : str
        The sweep's parameter (e.g. ``"case"``).
    together : bool
        See :func:`seed_summaries` (``False``: the values are independent runs,
        a failure counts only where it happened).
    """
    overrides = tuple(overrides)
    seed_list = spec.seeds if seeds is None else tuple(range(positive_int("seeds", seeds)))
    if not overrides and seed_list == spec.seeds:
        table = read_sweep(spec).table
    else:
        import functools

        from .sweep import run_sweep

        run = functools.partial(spec.run, overrides=overrides) if overrides else spec.run
        table = run_sweep(run, spec.grid_dict, list(seed_list), failed_if=spec.failed_if, n_jobs=n_jobs)
    return seed_summaries(table, by, together=together)
