"""The API reference covers the public API: every name sb3_rlap exports has an autodoc entry (the algorithms'
those docs/conf.py writes from the registry)."""

from __future__ import annotations

import pathlib
import re
import runpy

import sb3_rlap

API = pathlib.Path(__file__).resolve().parents[1] / "docs" / "api"


def test_every_export_is_documented() -> None:
    written = runpy.run_path(str(API.parent / "conf.py"))["algorithm_directives"]()
    text = "\n".join([written, *(path.read_text() for path in API.glob("*.rst"))])
    documented = set(re.findall(r"^\.\. auto(?:class|exception|function):: sb3_rlap\.(\w+)$", text, re.MULTILINE))
    assert set(sb3_rlap.__all__) - {"__version__"} <= documented
