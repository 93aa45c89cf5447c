# Jupyter Book 1.x configuration
title: "Robust H-infinity control of the GHAME hypersonic vehicle, rebuilt in Python"
author: "The GHAME book authors"
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, .venv, .pytest_cache, .git, .ci, "**.ipynb_checkpoints", README.md, tests, ghame_lib]

execute:
  execute_notebooks: cache
  timeout: 900
  allow_errors: false
  exclude_patterns: []

bibtex_bibfiles:
  - book/references.bib

sphinx:
  extra_extensions:
    - sphinxcontrib.bibtex
  config:
    numfig: true
    nb_render_markdown_format: myst   # tables displayed with IPython Markdown render as tables
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_copyright: false

parse:
  myst_enable_extensions:
    - amsmath
    - dollarmath
    - colon_fence

html:
  use_repository_button: false

latex:
  latex_documents:
    targetname: book.tex
