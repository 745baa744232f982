# Jupyter Book 1.0.x configuration. Build with `./run book` (it passes -W -n --keep-going).
title: "travlib: learning ground traversability from simulation"
author: The travlib authors
copyright: "2026"
logo: ""
only_build_toc_files: true
exclude_patterns: [_build, _static, .venv, tests, benchmarks, tools, travlib, ".*", "**/.*", "**.ipynb_checkpoints", README.md, DEVELOPERS.md]

execute:
  execute_notebooks: cache
  timeout: 3600
  allow_errors: false
  stderr_output: show

parse:
  myst_enable_extensions: [dollarmath, colon_fence, deflist, substitution]

sphinx:
  # travlib.offline_book: no page loads anything from outside the book (a warning, so -W fails)
  extra_extensions: [travlib.offline_book]
  config:
    # html_static_path: Jupyter Book adds "_static" itself (listing it here too doubles it)
    # MathJax 3 from the book itself (relative to _static; see _static/mathjax/README.md), no CDN
    mathjax_path: mathjax/tex-chtml-full.js
    html_show_copyright: false
    nb_execution_show_tb: true
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]

html:
  use_repository_button: false
  home_page_in_navbar: true

launch_buttons:
  notebook_interface: classic
