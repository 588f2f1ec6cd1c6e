# Table of contents (Jupyter Book 1.x, sphinx-external-toc format)
format: jb-book
root: book/intro
parts:
  - caption: Chapters
    chapters:
      - file: book/ch01_overview
      - file: book/ch02_event_triggered_discrete_time
      - file: book/ch03_event_based_nmpc_discrete_time
  - caption: Reproduction
    chapters:
      - file: book/ledger
      - file: book/notation
