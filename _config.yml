# Jupyter Book 1.x configuration
title: "Robust H-infinity control of the GHAME hypersonic vehicle, rebuilt in Python"
author: "The GHAME book authors"
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, _assets, .venv, .pytest_cache, .git, .ci, "**.ipynb_checkpoints", README.md, tests, ghame_lib]

execute:
  execute_notebooks: cache
  timeout: 1800   # per notebook: tuning a design takes minutes, longer on a loaded machine
  allow_errors: false
  exclude_patterns: []

bibtex_bibfiles:
  - book/references.bib

sphinx:
  extra_extensions:
    - sphinxcontrib.bibtex
  config:
    numfig: true
    bibtex_default_style: plain   # numbered labels: the GHAME report has no year to build an alpha label from
    nb_render_markdown_format: myst   # tables displayed with IPython Markdown render as tables
    suppress_warnings: ["mystnb.unknown_mime_type"]
    html_show_copyright: false
    # Static files come from _assets/ (copied to _static/ in the output). Not a folder named _static:
    # Jupyter Book would add every .js file in it to every page. MathJax 3 ships with the build
    # (tools/install_mathjax.py copies it into _assets/mathjax): formulas typeset with no network.
    html_static_path: [_assets]
    html_css_files: [book.css]
    mathjax_path: mathjax/tex-mml-chtml.js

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
