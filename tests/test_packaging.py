"""Packaging: one version string, and a package list that is every subpackage (issue 20, section 5).

The full check (build the wheel, install it in a clean venv outside the tree, import everything, run a
closed loop) is ``.ci/check_wheel.py``, run by ``.ci/run``; these are its fast, static halves.
"""

from __future__ import annotations

import importlib.metadata
import tomllib
from pathlib import Path

import etmpc

REPO = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())


def _package_dirs() -> set[str]:
    """Dotted names of the directories under etmpc/ that hold Python modules."""
    dirs = {p.parent for p in (REPO / "etmpc").rglob("*.py") if "__pycache__" not in p.parts}
    return {".".join(d.relative_to(REPO).parts) for d in dirs}


def test_the_version_is_written_once_in_etmpc_and_read_by_pyproject():
    project = PYPROJECT["project"]
    assert "version" not in project, "pyproject.toml must not repeat the version: it reads etmpc.__version__"
    assert "version" in project["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "etmpc.__version__"}


def test_installed_metadata_has_the_version_of_etmpc():
    installed = importlib.metadata.version("etmpc")
    assert installed == etmpc.__version__, (
        f"the installed etmpc metadata says {installed}, etmpc.__version__ is {etmpc.__version__}: "
        "reinstall (`.venv/bin/python -m pip install --no-deps --no-build-isolation -e .`)")


def test_every_directory_of_modules_is_a_regular_package():
    # namespaces = false: a directory without __init__.py would be left out of the wheel silently.
    no_init = sorted(d for d in _package_dirs() if not (REPO / d.replace(".", "/") / "__init__.py").is_file())
    assert not no_init, f"add an __init__.py to {no_init} (or it is not in the wheel)"


def test_package_discovery_finds_every_subpackage():
    from setuptools import find_packages

    setuptools_cfg = PYPROJECT["tool"]["setuptools"]
    assert "packages" not in setuptools_cfg or "find" in setuptools_cfg["packages"], (
        "an explicit package list in pyproject.toml goes stale (it once shipped etmpc without its subpackages)")
    find = setuptools_cfg["packages"]["find"]
    found = set(find_packages(where=str(REPO), include=find["include"], exclude=find.get("exclude", ())))
    assert found == _package_dirs()
    assert {"etmpc.control", "etmpc.examples.readings_ch02", "etmpc.simulate", "etmpc.theory"} <= found


def test_the_package_ships_no_data_files_that_packaging_would_drop():
    # The wheel carries .py files only (no package-data configured); a data file read by the code would be lost.
    data = sorted(str(p.relative_to(REPO)) for p in (REPO / "etmpc").rglob("*")
                  if p.is_file() and p.suffix not in {".py", ".pyc"})
    assert not data, f"declare these in [tool.setuptools.package-data] in pyproject.toml: {data}"
