# Jupyter Book 1.x configuration (Sphinx based). See README.md for the two commands.
title: "etmpc-book: Event-Based Model Predictive Controllers, executable"
author: "The etmpc-book authors, after A. Eqtami (NTUA, 2013)"
copyright: "2026"
only_build_toc_files: true

exclude_patterns:
  - .venv
  - .venv/**
  - _build
  - _build/**
  - _vendor
  - _vendor/**
  - "**/.ipynb_checkpoints"
  - "**/__pycache__"
  - .hypothesis
  - README.md
  - tests
  - benchmarks
  - etmpc
  - .ci
  - book/_ext
  - book/_tools
  - book/_css
  - book/_js
  - book/ledger
  - book/results

execute:
  # The HTML is built from the committed, executed notebooks; the notebooks are
  # executed once per test run, by nbval in `make test`, which compares every
  # output with the committed one (so what the book shows is what a rerun gives).
  execute_notebooks: "off"
  timeout: 300            # seconds per notebook (when executed by hand with `execute_notebooks: force`)
  raise_on_error: true
  stderr_output: show
  run_in_temp: false      # notebooks run in book/, where etmpc.ledger finds book/ledger

parse:
  myst_enable_extensions:
    - amsmath
    - colon_fence
    - dollarmath
    - deflist
    - substitution

bibtex_bibfiles:
  - book/references.bib

html:
  use_issues_button: false
  use_repository_button: false
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: classic
  binderhub_url: ""
  colab_url: ""
  thebe: false

latex:
  latex_documents:
    targetname: etmpc-book.tex

sphinx:
  extra_extensions:
    - sphinx_proof
    - sphinx.ext.autodoc
    - sphinx.ext.napoleon
    - sphinx_codeautolink
  local_extensions:
    ledger_table: book/_ext
    record: book/_ext
    savings_table: book/_ext
    page_sources: book/_ext
    exec_record: book/_ext
    mutation_score: book/_ext
  config:
    # MathJax 3 served from the book itself (vendored in _vendor/mathjax): the book
    # must render offline. Relative paths are resolved against _static/.
    html_static_path: ["_vendor", "book/_css", "book/_js"]
    html_css_files: ["ledger.css", "layout.css"]
    html_js_files: ["ledger.js"]   # page_sources.js is added by its extension
    mathjax_path: mathjax/tex-chtml.js
    bibtex_reference_style: author_year
    nb_execution_show_tb: true
    # codeautolink.match_block: a docstring example whose "# doctest: +SKIP" flags
    # Sphinx trims from the HTML cannot be matched back (the block is left unlinked)
    suppress_warnings: ["myst.header", "codeautolink.match_block"]
    # a click on an etmpc name in a code cell opens its API entry; the cells of a
    # page are read as one script, so names imported in an early cell link later
    codeautolink_concat_default: true
    proof_minimal_theme: false
    # API reference (book/api/): numpydoc docstrings through napoleon; type names in
    # docstrings are prose ("(n,) ndarray"), not cross-references.
    napoleon_numpy_docstring: true
    napoleon_google_docstring: false
    napoleon_preprocess_types: false
    napoleon_use_param: false
    napoleon_use_rtype: false
    autodoc_typehints: none
    autodoc_member_order: bysource
    nitpick_ignore_regex: [["py:.*", ".*"]]
