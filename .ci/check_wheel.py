"""CI: the wheel built from the clone installs and runs outside the tree (issue 20, section 5).

The editable install (``pip install -e .``) imports from the work tree, so it cannot show a wheel that
leaves modules out. This script:

1. copies the clone's files (``git ls-files``: tracked plus untracked-not-ignored, as a fresh clone of the
   working tree would have) to a temporary directory outside the tree, and builds the wheel there
   (``pip wheel --no-deps --no-build-isolation``, with the setuptools of ``.venv``; nothing is written into
   the tree: no ``build/``, no ``*.egg-info``);
2. checks that the wheel holds every module of ``etmpc/`` (and nothing else under ``etmpc/``);
3. creates a fresh venv outside the tree that sees *only* the wheel's declared runtime dependencies
   (``Requires-Dist`` without extras, and their own dependencies, transitively), at the pinned versions
   already installed in ``.venv``: a directory of symlinks to those distributions' files, put on the path
   by a ``.pth`` file. Neither the editable ``etmpc`` nor any package that ``etmpc`` does not declare is
   visible, so an undeclared import fails here as it would after ``pip install etmpc``;
4. installs the wheel into that venv with pip (``--no-deps --no-index``);
5. from a temporary directory, with ``python -I`` (no PYTHONPATH, no script directory on the path):
   imports every module of the installed ``etmpc``, checks that it comes from the venv and not from the
   repository, that the installed metadata's version is ``etmpc.__version__``, and runs two small closed
   loops through :func:`etmpc.simulate` (an LQR state feedback, and a ``LinearMPC`` for 5 steps).

Exit status 0 and a one-line summary ``check_wheel: OK ...`` on success; non-zero and ``check_wheel: FAIL``
with the reason otherwise. Usage (from anywhere)::

    .venv/bin/python .ci/check_wheel.py [--keep]

``--keep`` leaves the temporary directory for inspection.
"""

from __future__ import annotations

import argparse
import importlib.metadata as md
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import time
import zipfile
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name

REPO = Path(__file__).resolve().parent.parent
PACKAGE = "etmpc"

# Run by the clean venv's interpreter, from a directory outside the tree (argv: repo root, venv root).
SMOKE = r'''
import importlib, importlib.metadata, pkgutil, sys
from pathlib import Path

repo, venv = Path(sys.argv[1]).resolve(), Path(sys.argv[2]).resolve()
import etmpc

where = Path(etmpc.__file__).resolve()
assert where.is_relative_to(venv), f"etmpc imported from {where}, not from the clean venv {venv}"
assert not where.is_relative_to(repo), f"etmpc imported from the repository ({where})"
assert importlib.metadata.version("etmpc") == etmpc.__version__, (
    f"installed metadata says {importlib.metadata.version('etmpc')}, etmpc.__version__ is {etmpc.__version__}")

expected = {"analysis", "control", "errors", "examples", "examples.readings_ch02", "ledger", "linalg", "models",
            "plotting", "report", "simulate", "theory", "triggering"}
modules = [m.name for m in pkgutil.walk_packages(etmpc.__path__, "etmpc.", onerror=lambda name: None)]
for name in modules:
    mod = importlib.import_module(name)
    assert Path(mod.__file__).resolve().is_relative_to(venv), f"{name} imported from {mod.__file__}"
missing = {f"etmpc.{e}" for e in expected} - set(modules)
assert not missing, f"subpackages/modules missing from the installed wheel: {sorted(missing)}"
leaked = sorted(m for m in sys.modules if m.split(".")[0] in {"pandas", "distributed", "dask", "joblib"})
assert not leaked, f"importing etmpc pulled in optional packages at import time: {leaked[:5]}"

import numpy as np
from etmpc import LinearMPC, PeriodicTrigger, dlqr, simulate, state_feedback

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.005], [0.1]])
x0 = np.array([1.0, -0.5])


def plant(x, u):
    return A @ x + B @ u


lqr = dlqr(A, B, np.eye(2), np.eye(1))
fb = simulate(plant, state_feedback(lqr.K), PeriodicTrigger(1), x0, 20)
assert np.isfinite(fb.x).all() and np.linalg.norm(fb.x[-1]) < np.linalg.norm(x0), "LQR loop did not converge"
mpc = LinearMPC(A, B, np.eye(2), 0.1 * np.eye(1), 10, P=lqr.P, u_bounds=(-1.0, 1.0))
run = simulate(plant, mpc.controller("hold-first"), PeriodicTrigger(1), x0, 5)
assert run.x.shape == (6, 2) and run.n_evaluations == 5, (run.x.shape, run.n_evaluations)
assert np.isfinite(run.x).all() and np.abs(run.u).max() <= 1.0 + 1e-6, "MPC loop: non-finite or out of bounds"
assert np.linalg.norm(run.x[-1]) < np.linalg.norm(x0), "MPC loop did not move the state towards 0"
print(f"{len(modules)} modules imported; etmpc {etmpc.__version__} from {where.parent}; "
      f"LQR 20 steps, LinearMPC 5 steps")
'''


class CheckFailed(RuntimeError):
    """A step of the wheel check failed (the message says which and why)."""


def _run(cmd: list[str], **kw) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        raise CheckFailed(f"{' '.join(map(str, cmd[:4]))} ... exited {proc.returncode}:\n{proc.stdout}\n{proc.stderr}")
    return proc.stdout


def copy_clone(dest: Path) -> None:
    """Copy the files a clone of the working tree would have (tracked + untracked, not ignored)."""
    out = _run(["git", "-C", str(REPO), "ls-files", "-z", "--cached", "--others", "--exclude-standard"])
    for rel in filter(None, out.split("\0")):
        src = REPO / rel
        if src.is_file():   # a tracked file deleted in the work tree is not in the clone either
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / rel)


def build_wheel(src: Path, out: Path) -> Path:
    _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--disable-pip-version-check", "--no-deps",
          "--no-build-isolation", "--no-index", "-w", str(out), "."], cwd=src)
    wheels = list(out.glob(f"{PACKAGE}-*.whl"))
    if len(wheels) != 1:
        raise CheckFailed(f"expected one {PACKAGE} wheel in {out}, found {wheels}")
    return wheels[0]


def check_wheel_contents(wheel: Path, src: Path) -> int:
    """Every ``etmpc/**/*.py`` of the clone is in the wheel, and no other ``.py`` under ``etmpc/``."""
    with zipfile.ZipFile(wheel) as zf:
        shipped = {n for n in zf.namelist() if n.startswith(f"{PACKAGE}/") and n.endswith(".py")}
    tree = {p.relative_to(src).as_posix() for p in (src / PACKAGE).rglob("*.py")}
    if tree - shipped:
        raise CheckFailed(f"the wheel leaves out {len(tree - shipped)} modules, e.g. {sorted(tree - shipped)[:5]}")
    if shipped - tree:
        raise CheckFailed(f"the wheel has modules that the clone has not: {sorted(shipped - tree)[:5]}")
    return len(shipped)


def runtime_requirements(wheel: Path) -> list[Requirement]:
    with zipfile.ZipFile(wheel) as zf:
        meta_name = next(n for n in zf.namelist() if n.endswith(".dist-info/METADATA"))
        meta = zf.read(meta_name).decode()
    reqs = [Requirement(line.split(":", 1)[1].strip()) for line in meta.splitlines()
            if line.startswith("Requires-Dist:")]
    return [r for r in reqs if r.marker is None or r.marker.evaluate({"extra": ""})]


def dependency_closure(reqs: list[Requirement]) -> dict[str, md.Distribution]:
    """The installed distributions of ``.venv`` that ``reqs`` need, transitively (base deps, no extras)."""
    found: dict[str, md.Distribution] = {}
    todo = list(reqs)
    while todo:
        req = todo.pop()
        key = canonicalize_name(req.name)
        if key in found:
            continue
        try:
            dist = md.distribution(req.name)
        except md.PackageNotFoundError:
            raise CheckFailed(f"{req} is required but not installed in {sys.prefix}: pin it in requirements.txt") \
                from None
        if dist.version not in req.specifier:
            raise CheckFailed(f"{req} is required but {sys.prefix} has {req.name} {dist.version}")
        found[key] = dist
        for line in dist.requires or []:
            sub = Requirement(line)
            if sub.marker is None or sub.marker.evaluate({"extra": ""}):
                todo.append(sub)
    return found


def _top_entries(dist: md.Distribution) -> set[str]:
    entries = {Path(str(f)).parts[0] for f in dist.files or [] if not str(f).startswith("..")}
    entries.discard("__pycache__")
    if not entries:
        raise CheckFailed(f"{dist.metadata['Name']}: no file list (RECORD) to link into the clean venv")
    return entries


def make_deps_view(dists: dict[str, md.Distribution], view: Path) -> None:
    """Symlink the site-packages entries of exactly these distributions into ``view``."""
    view.mkdir()
    site = Path(sysconfig.get_paths()["purelib"])
    for dist in dists.values():
        base = Path(dist.locate_file(""))
        for entry in _top_entries(dist):
            target, link = base / entry, view / entry
            if target.exists() and not link.exists():
                link.symlink_to(target, target_is_directory=target.is_dir())
    if (view / PACKAGE).exists() or any(view.glob(f"{PACKAGE}-*.dist-info")) or site == view:
        raise CheckFailed("the dependency view would contain etmpc itself")


def make_clean_venv(venv: Path, view: Path) -> Path:
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    py = venv / "bin" / "python"
    site = Path(_run([str(py), "-I", "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).strip())
    (site / "_etmpc_runtime_deps.pth").write_text(f"{view}\n")
    return py


def install_wheel(py: Path, wheel: Path) -> None:
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--quiet", "--disable-pip-version-check",
          "--no-deps", "--no-index", str(wheel)])


def smoke(py: Path, venv: Path, workdir: Path) -> str:
    script = workdir / "smoke.py"
    script.write_text(SMOKE)
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTHON")}
    env["MPLBACKEND"] = "Agg"
    return _run([str(py), "-I", str(script), str(REPO), str(venv)], cwd=workdir, env=env).strip()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--keep", action="store_true", help="keep the temporary directory")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    tmp = Path(tempfile.mkdtemp(prefix="etmpc-wheel-")).resolve()
    try:
        if tmp.is_relative_to(REPO):
            raise CheckFailed(f"the temporary directory {tmp} is inside the repository; set TMPDIR elsewhere")
        (tmp / "clone").mkdir()
        (tmp / "run").mkdir()
        copy_clone(tmp / "clone")
        wheel = build_wheel(tmp / "clone", tmp / "dist")
        n_modules = check_wheel_contents(wheel, tmp / "clone")
        dists = dependency_closure(runtime_requirements(wheel))
        make_deps_view(dists, tmp / "deps")
        py = make_clean_venv(tmp / "venv", tmp / "deps")
        install_wheel(py, wheel)
        report = smoke(py, tmp / "venv", tmp / "run")
    except CheckFailed as exc:
        print(f"check_wheel: FAIL ({time.perf_counter() - start:.1f} s): {exc}", file=sys.stderr)
        return 1
    finally:
        if args.keep:
            print(f"check_wheel: kept {tmp}", file=sys.stderr)
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"check_wheel: OK in {time.perf_counter() - start:.1f} s: {wheel.name} ({n_modules} modules) in a clean "
          f"venv with its {len(dists)} runtime dependencies only; {report}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
