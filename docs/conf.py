"""Sphinx configuration of stocoll's documentation site.

Build: ``pip install -e ".[docs]" && python -m sphinx -W --keep-going -b html docs docs/_build/html``.
The examples under ``examples/`` are executed by the build (sphinx-gallery) at the sizes in
``docs/_ext/stocoll_docs.py``; the API reference is generated from the docstrings (autodoc, autosummary,
napoleon for the NumPy-style sections); the pages are MyST Markdown.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "_ext"))

import stocoll  # noqa: E402

# the configuration reference is generated from the schema, so it cannot fall behind it
sys.path.insert(0, str(ROOT / "scripts"))
import make_config_docs  # noqa: E402

if (HERE / "configuration.md").read_text() != make_config_docs.render():
    make_config_docs.main()

project = "stocoll"
author = "the stocoll developers"
copyright = "2026, the stocoll developers"
release = version = stocoll.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx_gallery.gen_gallery",
    "sphinx_copybutton",
    "stocoll_docs",
]

templates_path = ["_templates"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
exclude_patterns = ["_build", "_templates", "Thumbs.db", ".DS_Store", "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.json", "auto_examples/*.md5",
                    "validation/reproduce-full/report.html", "validation/reproduce-table3/report.html",
                    # the reruns' files are data beside the report (comparisons, logs), not pages
                    "validation/reproduce-full/reruns/**",
                    "**/sg_execution_times.rst"]

# MyST: $...$ and $$...$$ maths, heading anchors for links within and between pages
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# every reference must resolve; types of other libraries are not linked (no inventories offline)
nitpicky = True
nitpick_ignore_regex = [
    ("py:class", r"(numpy|np|xarray|xr|pathlib|collections|typing|mpi4py|h5py|numba|scipy|concurrent|pydantic)\..*"),
    ("py:class", r"(optional|array_like|array|ndarray|callable|iterable|sequence|mapping|mpi4py-fft|"
                 r"float|int|str|bool|dict|list|tuple|None|path-like|file-like|array-like|object)"),
    ("py:class", r"(NDArray|ArrayLike|Path|Any|Callable|Iterator|Iterable|Mapping|Sequence|Self|TextIO)"),
    ("py:class", r"stocoll\..*\._[A-Za-z].*"),  # private helpers named in signatures
    # NumPy-style type fields hold shapes, units and value sets ("(3, n)", "[m/s]", '{"slab", "pencil"}'),
    # which the Python domain splits into would-be class names: only identifiers are references
    ("py:class", r".*[^\w.].*"),
    ("py:class", r"[A-Za-z]|\d+|float64|float32|int64|int32|complex128|Number"),
]

autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "show-inheritance": True, "member-order": "bysource"}
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autodoc_class_signature = "separated"
napoleon_numpy_docstring = True
napoleon_google_docstring = False
napoleon_use_rtype = False
napoleon_use_ivar = True  # "Attributes" sections as fields: no second description beside the autodoc one
napoleon_preprocess_types = False

# equations: MathJax 3 from its CDN; for reading offline, point this at a local MathJax 3 ``tex-chtml.js``
# (MathJax 2, as Debian's libjs-mathjax, ignores MyST's math markup)
if os.environ.get("STOCOLL_DOCS_MATHJAX"):
    mathjax_path = os.environ["STOCOLL_DOCS_MATHJAX"]

html_theme = "pydata_sphinx_theme"
html_title = "stocoll"
html_theme_options = {
    "navigation_depth": 3,
    "show_toc_level": 2,
    "navbar_align": "left",
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_show_sourcelink = False

# --- the examples, executed by the build (their arguments: stocoll_docs.EXAMPLE_ARGUMENTS) ------------------
sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    # every script but the MPI one (it needs mpiexec; tests/integration/test_examples.py runs it on 2 ranks)
    "filename_pattern": r"/(?!mpi_)[^/]+\.py$",
    "reset_argv": "stocoll_docs.example_arguments",  # the small sizes of the examples' runs
    "within_subsection_order": "FileNameSortKey",
    "download_all_examples": False,
    "plot_gallery": os.environ.get("STOCOLL_DOCS_RUN_EXAMPLES", "1") == "1",
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "show_memory": False,
    "remove_config_comments": True,
    "write_computation_times": False,
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "first_notebook_cell": None,
    "line_numbers": False,
}
