"""Sphinx configuration of the bh-dyn-env docs.

Build: ``MUJOCO_GL=egl sphinx-build -W -b html docs docs/_build/html``.
Env pages, robot images and API pages are generated at build time by ``_ext/bh_docs.py``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")
sys.path.insert(0, str(Path(__file__).parent / "_ext"))

import bh_dyn_env  # noqa: E402

project = "bh-dyn-env"
author = "bh-dyn-env developers"
copyright = "bh-dyn-env developers"
release = version = bh_dyn_env.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "bh_docs",
]

source_suffix = {".md": "markdown"}
exclude_patterns = ["_build"]
root_doc = "index"

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_default_options = {"exclude-members": "__init__, __new__"}
# Overridden Gymnasium methods (step, reset) would inherit Gymnasium's docstrings, which are
# written for MyST, not reST: document only what this package writes.
autodoc_inherit_docstrings = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False

html_theme = "furo"
html_title = f"bh-dyn-env {release}"
html_static_path = []

# Set BH_DOCS_NO_IMAGES=1 for a quick text-only build (no rendering, no image files).
bh_render_images = os.environ.get("BH_DOCS_NO_IMAGES", "") != "1"
