"""Sphinx configuration of mocapflow's documentation (``make docs``; built by ``docs/api/build.py``).

Sphinx rather than MkDocs: the docstrings are numpydoc already (numpydoc renders their Parameters and
Returns sections and checks them), autodoc imports the real modules so a reference that drifts from
the code fails the build, and myst-nb reads both the Markdown pages in ``docs/`` and the example
notebooks. ``build.py`` assembles a source folder outside the repository (the pages of ``docs/``,
``docs/api/``, ``examples/notebooks/``) and runs Sphinx there with this file (``-c docs``), warnings
as errors.
"""

from __future__ import annotations

import os

project = "mocapflow"
author = "the mocapflow contributors"
copyright = "the mocapflow contributors, MIT licence"
release = version = "0.1.0"

extensions = ["sphinx.ext.autodoc", "sphinx.ext.viewcode", "numpydoc", "myst_nb"]
root_doc = "index"
exclude_patterns = ["_build", "**.ipynb_checkpoints"]
source_suffix = {".md": "myst-nb", ".ipynb": "myst-nb"}

# autodoc: members in source order, typed signatures; numpydoc renders the docstring sections
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_default_options = {"members": True, "show-inheritance": True}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# the pages of docs/ are GitHub Markdown: headings become anchors, bare code stays code
myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3

# the example notebooks are stored without outputs: run them here (MOCAPFLOW_DOCS_EXECUTE=0 to skip),
# and fail the build on any error in a cell
nb_execution_mode = "force" if os.environ.get("MOCAPFLOW_DOCS_EXECUTE", "1") != "0" else "off"
nb_execution_raise_on_error = True
nb_execution_timeout = 180
nb_merge_streams = True
# a page has no kernel to run a mocapflow.show widget: its output shows the still image it carries beside
# the widget view (image/png, mocapflow.display.still), and no widget manager is loaded from a CDN
nb_mime_priority_overrides = [("html", "application/vnd.jupyter.widget-view+json", None)]
nb_ipywidgets_js: dict[str, dict[str, str]] = {}

html_theme = "alabaster"
html_title = "mocapflow"
html_static_path: list[str] = []
suppress_warnings = ["myst.header"]    # pages of docs/ start at '##' sub-sections in places
