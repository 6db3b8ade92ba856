# Jupyter Book 1 configuration of the course site (`make site`, tests/tools/build_site.py).
# The builder copies this file into build/book/ with `repository.url` filled in (the git remote `origin`, or
# --repository), writes _toc.yml from tests/tools/course.py's COURSE and the home page from README.md.
title: "hexleg: the kinematics of a hexapod leg"
author: the hexleg course
copyright: "2026"
only_build_toc_files: true
exclude_patterns: [_build, "**.ipynb_checkpoints"]
execute:
  execute_notebooks: "off"          # the pages show the committed outputs, the ones nbval checks
parse:
  myst_enable_extensions: [amsmath, colon_fence, dollarmath]
html:
  use_download_button: true         # each page offers its .ipynb (and print to PDF)
  use_repository_button: false
  home_page_in_navbar: true
  baseurl: ""
  analytics:
    plausible_analytics_url: ""     # the default names a third-party script: nothing leaves the site
launch_buttons:
  binderhub_url: https://mybinder.org   # a link to Binder (reads .binder/); nothing is fetched from it
  notebook_interface: jupyterlab
  thebe: false
repository:
  url: ""                           # filled in by the builder
  path_to_book: notebooks
  branch: main
sphinx:
  config:
    # MathJax 2.7 from the jupyter-server-mathjax package, copied into the site's _static/ (no CDN); it carries
    # the STIX-Web fonts only, so MathJax is told to use those
    mathjax_path: mathjax/MathJax.js?config=TeX-AMS-MML_HTMLorMML-full,Safe
    mathjax2_config:
      tex2jax:
        # MyST marks each page tex2jax_ignore and each formula math (its MathJax 3 setting, said for MathJax 2)
        ignoreClass: tex2jax_ignore|mathjax_ignore
        processClass: tex2jax_process|mathjax_process|math|output_area
        inlineMath: [["\\(", "\\)"]]
        displayMath: [["\\[", "\\]"]]
        processRefs: false
        processEnvironments: false
      HTML-CSS: {availableFonts: [], preferredFont: null, webFont: STIX-Web, imageFont: null}
    mathjax3_config: null
    nb_render_markdown_format: myst   # Markdown outputs (tables of formulas) read like the text: $..$ typeset
    nb_ipywidgets_js: {}            # no widget manager from a CDN: widgets are shown as their static figure
    html_show_sourcelink: false
    suppress_warnings: [mystnb.unknown_mime_type]
