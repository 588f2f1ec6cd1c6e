# Two commands set everything up from a fresh machine (see README.md):
#   make book   build the book (HTML in _build/html)
#   make test   unit tests + etmpc's docstring examples + nbval over book/ + the browser test
# Both create .venv if missing and install the pinned requirements and etmpc.

PYTHON ?= python3
VENV   ?= .venv
PY      = $(VENV)/bin/python
STAMP   = $(VENV)/.etmpc-installed
JB      = $(VENV)/bin/jupyter-book

.PHONY: book book-strict test lint unit nbval browser bench pdf sweeps reproduce mutants clean

$(STAMP): requirements.txt pyproject.toml etmpc/__init__.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	touch $(STAMP)

# Warnings fail the build. The HTML is rendered from the committed, executed
# notebooks (execute_notebooks: off); `make test` re-executes each one once (nbval).
book: $(STAMP)
	$(JB) build . -W -n --keep-going

# What CI runs in addition: rebuild every page, warnings fail.
book-strict: $(STAMP)
	$(JB) build . --all -W -n --keep-going

# The whole suite, on both cores (pytest-xdist, one file per worker: a notebook runs
# in one kernel). The notebooks are collected first, so the longest files start first.
# The browser test reads _build/html, so the book is built first; ruff first of all.
test: lint book
	$(PY) -m pytest book tests etmpc --doctest-modules --nbval --nbval-current-env --nbval-cell-timeout=600 \
		-q -rs -n 2 --dist loadfile --ignore=tests/test_pdf.py

# ruff: pyflakes, bugbear, blind except, line length (configuration in pyproject.toml).
lint: $(STAMP)
	$(VENV)/bin/ruff check .

unit: $(STAMP)
	$(PY) -m pytest tests etmpc --doctest-modules -q --ignore=tests/test_browser.py --ignore=tests/test_pdf.py

nbval: $(STAMP)
	$(PY) -m pytest book --nbval --nbval-current-env --nbval-cell-timeout=600 -q

browser: book
	$(PY) -m pytest tests/test_browser.py -q -rs

# A PDF of the whole book, offline: Sphinx singlehtml printed by Debian's chromium
# (book/_tools/build_pdf.py) -> _build/pdf/etmpc-book.pdf; then its text is checked.
pdf: $(STAMP)
	$(PY) book/_tools/build_pdf.py
	$(PY) -m pytest tests/test_pdf.py -q -rs

# The heavy sweeps (etmpc.examples.sweeps.SWEEPS) -> book/results/sweeps/<name>.json with their
# provenance (grid, seeds, hashes of the etmpc source and of the sweep's code, versions, commit);
# joblib workers here, or the dask cluster of ETMPC_DASK_ADDRESS. A notebook that reads a file older
# than the code fails: rerun after changing etmpc. make test spot-checks every file bit for bit.
# SWEEPS_ARGS="--only ch07_schemes --n-jobs 1" etc.
SWEEPS_ARGS ?=
sweeps: $(STAMP)
	$(PY) book/_tools/make_sweeps.py $(SWEEPS_ARGS)

# Everything from scratch: the sweeps (their wall time recorded in book/results/sweeps/_reproduce.json),
# then every notebook re-executed and compared (nbval).
reproduce: $(STAMP)
	$(PY) book/_tools/make_sweeps.py --reproduce $(SWEEPS_ARGS)
	$(MAKE) nbval

# Mutation score of the formula-level ledger checks (book/_tools/mutants.py): seeded mutations of
# the thesis formulas in etmpc/theory/, each chapter notebook re-executed under each one ->
# book/results/mutants.json, shown on the ledger page. Every mutant: about 30 min on 2 workers.
# MUTANTS_ARGS="--chapters 2 --budget 5" etc.
MUTANTS_ARGS ?=
mutants: $(STAMP)
	$(PY) book/_tools/mutants.py $(MUTANTS_ARGS)

# Benchmarks (not part of `make test`): ratios within one run of interleaved repeats, written to
# benchmarks/results/*.json; re-execute book/benchmarks.ipynb after a run. `--quick`: a smoke run.
bench: $(STAMP)
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements-bench.txt
	$(PY) benchmarks/run.py --out benchmarks/results

clean:
	rm -rf _build
