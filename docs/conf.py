"""Sphinx configuration: the user guide (Markdown, MyST) and the API reference (autodoc + numpydoc).

Built by ``make docs`` with warnings as errors; nothing is fetched from the network (no intersphinx).
"""

import os
import sys

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "src")))
os.environ.setdefault("MPLBACKEND", "Agg")

from retrofit_control.version import __version__  # noqa: E402

project = "retrofit-control"
author = "the retrofit-control authors"
copyright = "2025, the retrofit-control authors"
release = version = __version__

extensions = ["sphinx.ext.autodoc", "sphinx.ext.mathjax", "numpydoc", "myst_parser"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# docs/README.md is the index for readers of the repository (it links pages that may not exist yet)
exclude_patterns = ["_build", "README.md"]

autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections give the types
# type aliases (Experiments, Realization) are described in their modules' docstrings
autodoc_default_options = {"members": True, "show-inheritance": True, "exclude-members": "Experiments, Realization"}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

myst_enable_extensions = ["dollarmath"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

html_theme = "alabaster"
html_title = f"retrofit-control {release}"
html_static_path = []


class _LinksOutsideDocs:
    """Drop MyST's warning about a link to a Markdown file outside ``docs/`` (``../README.md``): such links
    work in the repository browser, Sphinx cannot resolve them.  Broken links inside ``docs/`` still fail."""

    def filter(self, record) -> bool:
        if getattr(record, "type", None) != "myst" or getattr(record, "subtype", None) != "xref_missing":
            return True
        msg = record.getMessage()
        target = msg.split("'")[1] if msg.count("'") >= 2 else ""
        docs = os.path.dirname(os.path.abspath(__file__))
        return not (msg.startswith("Unknown source document") and not target.startswith(docs + os.sep))


def setup(app):
    import logging

    for handler in logging.getLogger("sphinx").handlers:
        handler.filters.insert(0, _LinksOutsideDocs())
