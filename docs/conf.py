"""Sphinx configuration: the API reference (autodoc, napoleon) and the Markdown pages
(MyST). Build: ``sphinx-build -W -b html docs docs/_build/html`` (``.ci/run`` does)."""

# The documented package is the installed one (its compiled engine included): build the
# docs after `pip install .` (the source tree alone has no utube._core).
project = "utube"
author = "the utube developers"
copyright = "2026, the utube developers"
try:
    import utube

    release = utube.__version__
except ImportError:  # pragma: no cover - the docs need the built package
    release = "unknown"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "campaign/runs", "**/.ipynb_checkpoints"]
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]
napoleon_google_docstring = False
napoleon_numpy_docstring = True
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"members": True, "undoc-members": False, "show-inheritance": True}
html_theme = "alabaster"
html_static_path: list = []
# The Markdown pages link to source files of the repository (cpp/..., tests/...), which
# are not pages of the documentation.
suppress_warnings = ["myst.xref_missing"]
