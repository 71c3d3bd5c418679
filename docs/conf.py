"""Sphinx configuration of optframe's documentation (build: ``sphinx-build -W -b html docs docs/_build/html``).

No network: no intersphinx inventories are fetched and no link is checked. The gallery
(``examples/``) runs during the build (sphinx-gallery); its figures land in ``docs/auto_examples``.
"""

from __future__ import annotations

import os
from typing import Any

import optframe

project = "optframe"
author = "optframe developers"
copyright = "optframe developers"  # noqa: A001 - Sphinx's name
release = version = optframe.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = [
    "_build",
    "auto_examples/*.ipynb",
    "auto_examples/*.py",
    "auto_examples/*.zip",
    "auto_examples/*.md5",
    "auto_examples/*.json",
]

# The API reference: one page per public name of optframe (its __all__), from the docstrings.
autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": False, "show-inheritance": True}
autodoc_typehints = "none"  # numpydoc shows the types written in the docstrings
numpydoc_show_class_members = False  # autodoc's members: lists each method once
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

# MyST: the pages include sections of README.md and studies/README.md (one source for each fact).
myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3
myst_all_links_external = True  # the READMEs link to repository files, not to pages of this site
suppress_warnings = ["myst.header"]  # an included section starts at its README's heading level

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "within_subsection_order": "FileNameSortKey",
    "image_scrapers": ("matplotlib",),
    "abort_on_example_error": True,
    "show_memory": False,
}

html_theme = "pydata_sphinx_theme"
html_title = f"optframe {version}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "use_edit_page_button": False,
    "icon_links": [],
}
html_static_path: list[str] = []
html_show_sourcelink = False

os.environ.setdefault("MPLBACKEND", "Agg")

#: Repository files the site includes as pages: an included README's link to one (written for
#: GitHub, so an external link here) goes to its page instead of to a file the site lacks.
INCLUDED_PAGES = {"CONTRIBUTING.md": "contributing"}


def _link_included_pages(app: Any, doctree: Any, docname: str) -> None:
    from docutils import nodes

    for ref in doctree.findall(nodes.reference):
        page = INCLUDED_PAGES.get(ref.get("refuri", ""))
        if page is not None:
            ref["refuri"] = app.builder.get_relative_uri(docname, page)


def setup(app: Any) -> None:
    app.connect("doctree-resolved", _link_included_pages)
