"""Sphinx configuration: the Markdown guides under docs/ (myst-parser) and the API reference (autodoc).

Build: ``sphinx-build -W --keep-going -b html docs docs/_build/html`` (the docs extra: ``pip install ".[docs]"``).
"""

from __future__ import annotations

import os
import re
from typing import Any

import sb3_rlap
import sb3_rlap.registry

project = "sb3_rlap"
author = "the sb3_rlap developers"
copyright = author
release = version = sb3_rlap.__version__

extensions = ["myst_parser", "sphinx.ext.autodoc", "sphinx.ext.viewcode"]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build"]

# Headings get anchors, so that the guides' links to each other's sections resolve.
myst_heading_anchors = 3
# A guide may start at "##" (it reads the same on GitHub); the page then takes that heading as its title.
suppress_warnings = ["myst.header"]

autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"
autodoc_default_options = {"members": True, "show-inheritance": True}
# Methods that only override a base's (gymnasium's step, SB3's learn) are documented there, in their format.
autodoc_inherit_docstrings = False

html_theme = "furo"
html_title = f"sb3_rlap {release}"

#: A Markdown link (not an image) to a relative path.
RELATIVE_LINK = re.compile(r"(?<!!)\[([^\]]+)\]\(((?:\.\./)+[^)\s#]+)\)")


def outside_links_as_paths(app: Any, docname: str, source: list[str]) -> None:
    """Render a guide's links to repository files outside docs/ (``../benchmarks/...``, which GitHub follows)
    as the file's path: the site does not contain those files."""
    folder = os.path.dirname(os.path.join(app.srcdir, docname))

    def replace(match: re.Match[str]) -> str:
        text, target = match[1], match[2]
        if os.path.normpath(os.path.join(folder, target)).startswith(os.path.join(str(app.srcdir), "")):
            return match[0]
        path = os.path.relpath(os.path.join(folder, target), os.path.dirname(str(app.srcdir)))
        return f"`{path}`" if text.strip("`") in (target, path) else f"{text} (`{path}`)"

    source[0] = RELATIVE_LINK.sub(replace, source[0])


#: Where the API page of the algorithms lists them (an rst comment there).
ALGORITHMS_MARKER = "registry-algorithms:"


def algorithm_directives() -> str:
    """One autoclass directive per class the registry exports, in its order."""
    return "".join(f".. autoclass:: sb3_rlap.{name}\n\n" for name in sb3_rlap.registry.exported_variants())


def registry_algorithms(app: Any, docname: str, source: list[str]) -> None:
    """The algorithms' API page lists the registry's classes: a new variant needs no edit there."""
    if docname == "api/algorithms":
        lines = source[0].split("\n")
        at = next(i for i, line in enumerate(lines) if ALGORITHMS_MARKER in line)
        source[0] = "\n".join([*lines[: at - 1], algorithm_directives(), *lines[at + 1 :]])


def setup(app: Any) -> None:
    app.connect("source-read", outside_links_as_paths)
    app.connect("source-read", registry_algorithms)
