"""Sphinx configuration: the user guide (Markdown, MyST), the gallery of worked examples (sphinx-gallery) and the
API reference (autodoc + numpydoc), in the pydata-sphinx-theme.

Built by ``make docs`` with warnings as errors.  Nothing the build needs comes from the network: intersphinx
tries the numpy, scipy and python-control inventories online and falls back to small local inventories
written below (the objects the gallery and the guide use), so an offline build links the same names and
warns about nothing.  ``-D plot_gallery=0`` builds the gallery pages without running the examples.
"""

import os
import sys
import zlib

sys.path.insert(0, os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "src")))
os.environ.setdefault("MPLBACKEND", "Agg")

from retrofit_control.version import __version__  # noqa: E402

DOCS = os.path.dirname(os.path.abspath(__file__))

project = "retrofit-control"
author = "the retrofit-control authors"
copyright = "2025, the retrofit-control authors"
release = version = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "sphinx.ext.intersphinx",
    "numpydoc",
    "myst_parser",
    "sphinx_copybutton",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# docs/README.md is the index for readers of the repository (it links pages that may not exist yet); the
# gallery's own products besides its .rst pages are not sources
exclude_patterns = ["_build", "README.md", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.json"]

autodoc_member_order = "bysource"
autodoc_typehints = "none"  # the numpydoc sections give the types
# type aliases (Experiments, Realization) are described in their modules' docstrings
autodoc_default_options = {"members": True, "show-inheritance": True, "exclude-members": "Experiments, Realization"}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3
suppress_warnings = ["myst.header"]

# ---------------------------------------------------------------------------------------------- the gallery
sphinx_gallery_conf = {
    "examples_dirs": os.path.join(DOCS, "..", "examples", "gallery"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"plot_",
    "within_subsection_order": "FileNameSortKey",  # plot_01_…, plot_02_…: the order of the index page
    "abort_on_example_error": True,  # a failing example fails the build (and so the slow tests)
    "image_scrapers": ("matplotlib",),
    "matplotlib_animations": False,
    "download_all_examples": False,
    "show_signature": False,
    "remove_config_comments": True,
    "min_reported_time": 0,
    "junit": os.path.join("..", "gallery-junit.xml"),  # run times per example, beside the html folder
}

# ------------------------------------------------------------------------------------------ the theme, maths
html_theme = "pydata_sphinx_theme"
html_title = f"retrofit-control {release}"
html_static_path = ["_static"]
html_css_files = ["retrofit.css"]
html_theme_options = {
    "navbar_align": "left",
    "show_toc_level": 2,
    "header_links_before_dropdown": 5,
    "navigation_with_keys": False,
    "show_prev_next": True,
    "secondary_sidebar_items": ["page-toc", "sourcelink"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version", "theme-version"],
}
html_context = {"default_mode": "light"}
html_show_sourcelink = False
copybutton_prompt_text = r"\$ |>>> |\.\.\. "
copybutton_prompt_is_regexp = True

# --------------------------------------------------------------------------------------------- intersphinx
#: Local fallback inventories, for offline builds: the objects the gallery and the guide use, each with its role;
#: pages follow the projects' own Sphinx builds (numpy and scipy: reference/generated/NAME.html, python-control:
#: generated/NAME.html), only names documented on such a page are listed.  Online, the projects' complete
#: inventories are used instead (intersphinx tries the URL first; a failure there is logged, not warned).
_FALLBACK = {
    "numpy": ("https://numpy.org/doc/stable/", "NumPy", "reference/generated/{}.html", [
        ("numpy.ndarray", "class"), ("numpy.array", "function"), ("numpy.linspace", "function"),
        ("numpy.arange", "function"), ("numpy.eye", "function"), ("numpy.zeros", "function"),
        ("numpy.diag", "function"), ("numpy.block", "function"), ("numpy.vstack", "function"),
        ("numpy.hstack", "function"), ("numpy.sum", "function"),
        ("numpy.linalg.eigvals", "function")]),
    "scipy": ("https://docs.scipy.org/doc/scipy/", "SciPy", "reference/generated/{}.html", [
        ("scipy.linalg.block_diag", "function"), ("scipy.linalg.expm", "function"),
        ("scipy.linalg.solve_continuous_are", "function"), ("scipy.signal.lsim", "function"),
        ("scipy.integrate.solve_ivp", "function"), ("scipy.io.loadmat", "function"),
        ("scipy.io.savemat", "function")]),
    "control": ("https://python-control.readthedocs.io/en/latest/", "python-control", "generated/{}.html", [
        ("control.ss", "function"), ("control.StateSpace", "class"), ("control.tf", "function"),
        ("control.feedback", "function"), ("control.interconnect", "function"), ("control.bode_plot", "function"),
        ("control.forced_response", "function"),
        ("control.frequency_response", "function"), ("control.balred", "function"),
        ("control.hinfsyn", "function")]),
}


def _fallback_inventory(name: str, project_name: str, pattern: str, objects: list) -> str:
    """Write a Sphinx v2 inventory (objects.inv) of ``objects`` for ``name`` and return its path."""
    folder = os.path.join(DOCS, "_build", "inventories")
    os.makedirs(folder, exist_ok=True)
    lines = "".join(f"{obj} py:{role} 1 {pattern.format(obj)}#$ -\n" for obj, role in objects)
    header = f"# Sphinx inventory version 2\n# Project: {project_name}\n# Version: \n" \
             "# The remainder of this file is compressed using zlib.\n"
    path = os.path.join(folder, f"{name}.inv")
    with open(path + ".tmp", "wb") as fh:
        fh.write(header.encode() + zlib.compress(lines.encode()))
    os.replace(path + ".tmp", path)
    return path


intersphinx_mapping = {name: (url, (None, _fallback_inventory(name, title, pattern, objects)))
                       for name, (url, title, pattern, objects) in _FALLBACK.items()}
intersphinx_timeout = 10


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
