"""Sphinx configuration of the pz_faultyrobots documentation (``make docs``: warnings are errors)."""

import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, os.path.join(HERE, "_ext"))

project = "pz_faultyrobots"
author = "the pz_faultyrobots developers"
copyright = "2026, " + author
extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.napoleon", "generated_pages"]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "README.md", "results/experiments_cpu/trials", "**/soccer_tournament_videos_*"]
html_theme = "furo"
html_title = "pz_faultyrobots"
myst_enable_extensions = ["colon_fence", "deflist"]
myst_heading_anchors = 3
autodoc_member_order = "bysource"
autodoc_default_options = {"members": True, "show-inheritance": False}
autodoc_typehints = "description"
napoleon_google_docstring = False
# the result pages are written by scripts for GitHub as well: their heading levels are theirs
suppress_warnings = ["myst.header", "myst.xref_missing"]
nitpicky = False
