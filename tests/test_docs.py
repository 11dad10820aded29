"""The documentation is kept true: the API reference covers the public API, the user pages carry no study record
and no removed argument, and every Python example on them runs (at a tiny budget).

The user pages are the README, the site's landing page, the algorithm pages, the algorithm explained, the results,
the guide to your own env and the design. The study's record (phases, seed sets, commits) lives under
``docs/record/`` and is not checked here.

The examples: every ```python block of a user page runs, the blocks of one page in order in one namespace (as a
reader would paste them), in a fresh working directory, with every ``learn()`` cut to ``SB3_RLAP_DOCS_STEPS``
(150) steps and every planner to a population of 8 for 2 generations. A block whose first line starts with
``# sketch`` is shown, not run.
"""

from __future__ import annotations

import json
import os
import pathlib
import re
import runpy
import subprocess
import sys
import textwrap

import pytest

import sb3_rlap
from tests.conftest import PLANNER_KEYS, REMOVED_ARGUMENTS

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
API = DOCS / "api"

USER_PAGES = sorted(
    {
        ROOT / "README.md",
        DOCS / "index.md",
        DOCS / "algorithm.md",
        DOCS / "results.md",
        DOCS / "own_env.md",
        DOCS / "design.md",
        *(DOCS / "algorithms").glob("*.md"),
    }
)

#: What belongs on the record's pages only, with why.
STUDY_RECORD = {
    "a commit hash": re.compile(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b"),
    "a phase name": re.compile(r"\bphases?\s+[a-z]\b(?!')", re.IGNORECASE),
    "an issue number": re.compile(r"\bissues?\s+#?\d+|(?<![\w/&])#\d+\b", re.IGNORECASE),
    "a seed set's name": re.compile(r"\b(?:tuning|report|fresh)\s+seeds?\b", re.IGNORECASE),
    "the word session": re.compile(r"\bsessions?\b", re.IGNORECASE),
}

FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.MULTILINE | re.DOTALL)


def page_id(path: pathlib.Path) -> str:
    return str(path.relative_to(ROOT))


def code_blocks(path: pathlib.Path, language: str | None = None) -> list[tuple[int, str]]:
    """(line, code) of the page's fenced blocks, of one language or all."""
    text = path.read_text()
    return [
        (text.count("\n", 0, match.start()) + 2, match[2])
        for match in FENCE.finditer(text)
        if language is None or match[1] == language
    ]


def without_planner_kwargs(text: str) -> str:
    """The text with every ``planner_kwargs=dict(...)`` / ``planner_kwargs: "dict(...)"`` call cut out."""
    out, i = [], 0
    for match in re.finditer(r"planner_kwargs\s*[=:]\s*\"?dict\(", text):
        if match.start() < i:
            continue
        out.append(text[i : match.start()])
        depth, j = 1, match.end()
        while j < len(text) and depth:
            depth += {"(": 1, ")": -1}.get(text[j], 0)
            j += 1
        i = j
    out.append(text[i:])
    return "".join(out)


def offending_lines(text: str, pattern: re.Pattern[str]) -> list[str]:
    return [f"line {n}: {line.strip()}" for n, line in enumerate(text.split("\n"), 1) if pattern.search(line)]


def test_every_export_is_documented() -> None:
    written = runpy.run_path(str(API.parent / "conf.py"))["algorithm_directives"]()
    text = "\n".join([written, *(path.read_text() for path in API.glob("*.rst"))])
    documented = set(re.findall(r"^\.\. auto(?:class|exception|function):: sb3_rlap\.(\w+)$", text, re.MULTILINE))
    assert set(sb3_rlap.__all__) - {"__version__"} <= documented


@pytest.mark.parametrize("page", USER_PAGES, ids=page_id)
def test_user_pages_carry_no_study_record(page: pathlib.Path) -> None:
    text = page.read_text()
    found = {what: offending_lines(text, pattern) for what, pattern in STUDY_RECORD.items()}
    found = {what: lines for what, lines in found.items() if lines}
    assert not found, f"{page_id(page)} carries the study's record (it belongs under docs/record/): {found}"


@pytest.mark.parametrize("page", USER_PAGES, ids=page_id)
def test_user_pages_name_no_removed_argument(page: pathlib.Path) -> None:
    text = page.read_text()
    removed = offending_lines(text, re.compile(r"\b(?:" + "|".join(REMOVED_ARGUMENTS) + r")\b"))
    flat = offending_lines(without_planner_kwargs(text), re.compile(r"\b(?:" + "|".join(PLANNER_KEYS) + r")\s*=(?!=)"))
    assert not removed, f"{page_id(page)} names arguments the library no longer takes: {removed}"
    assert not flat, f"{page_id(page)} passes planner settings outside planner_kwargs: {flat}"


@pytest.mark.parametrize("page", USER_PAGES, ids=page_id)
def test_examples_use_the_readme_env_version(page: pathlib.Path) -> None:
    stale = [f"block at line {line}" for line, code in code_blocks(page) if "MOCartPole-v0" in code]
    assert not stale, f"{page_id(page)}: examples on MOCartPole-v0, the README's is -v1: {stale}"


@pytest.mark.parametrize("page", USER_PAGES, ids=page_id)
def test_images_exist(page: pathlib.Path) -> None:
    images = re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", page.read_text())
    missing = [image for image in images if not (page.parent / image).is_file()]
    assert not missing, f"{page_id(page)} shows images that are not there: {missing}"


def test_readme_first_screen() -> None:
    readme = (ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 100, "the README's first screen is its whole: at most 100 lines"
    ci = (ROOT / ".ci" / "run").read_text()
    command = next(line for line in ci.splitlines() if line.startswith("python3 -m venv .venv") and "pytest" in line)
    assert command in readme, "CI runs the README's test command verbatim: keep the two the same"


#: Run before a page's blocks: cut every training to a tiny budget and every planner to a tiny search.
PRELUDE = textwrap.dedent(
    """
    import functools, inspect, os
    import torch as th
    from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
    import sb3_rlap

    th.set_num_threads(1)
    STEPS = int(os.environ.get("SB3_RLAP_DOCS_STEPS", "150"))
    _learn = OffPolicyAlgorithm.learn

    def _tiny_learn(self, total_timesteps, *args, **kwargs):
        return _learn(self, min(int(total_timesteps), STEPS), *args, **kwargs)

    OffPolicyAlgorithm.learn = _tiny_learn

    def _tiny_planner(init):
        @functools.wraps(init)
        def __init__(self, *args, **kwargs):
            small = {"population_size": 8, "n_generations": 2}
            kwargs["planner_kwargs"] = {**(kwargs.get("planner_kwargs") or {}), **small}
            init(self, *args, **kwargs)
        return __init__

    for _name in sb3_rlap.__all__:
        _cls = getattr(sb3_rlap, _name)
        if isinstance(_cls, type) and "planner_kwargs" in inspect.signature(_cls).parameters:
            _cls.__init__ = _tiny_planner(_cls.__init__)
    """
)

#: Runs every page's blocks, each page in its own namespace and folder; writes {page: error or None} as JSON.
RUNNER = textwrap.dedent(
    """
    import json, os, sys, tempfile, traceback, warnings
    warnings.simplefilter("ignore")
    pages = json.load(open(sys.argv[1]))
    exec(compile(pages.pop("__prelude__"), "prelude", "exec"), {})
    results, home = {}, os.getcwd()
    for page, blocks in pages.items():
        os.chdir(tempfile.mkdtemp(prefix="docs_"))
        namespace = {"__name__": "__main__"}
        results[page] = None
        for line, code in blocks:
            try:
                exec(compile(code, f"{page}, block at line {line}", "exec"), namespace)
            except BaseException:
                results[page] = traceback.format_exc(limit=6)
                break
        os.chdir(home)
    json.dump(results, open(sys.argv[2], "w"))
    """
)


def runnable_blocks(page: pathlib.Path) -> list[tuple[int, str]]:
    return [(line, code) for line, code in code_blocks(page, "python") if not code.lstrip().startswith("# sketch")]


def test_python_examples_run(tmp_path: pathlib.Path) -> None:
    """Every page's examples in one process (one import of torch and SB3), each page in a fresh namespace."""
    pages = {page_id(page): runnable_blocks(page) for page in USER_PAGES if runnable_blocks(page)}
    assert pages, "no example found"
    (tmp_path / "pages.json").write_text(json.dumps({"__prelude__": PRELUDE, **pages}))
    (tmp_path / "runner.py").write_text(RUNNER)
    package_root = str(pathlib.Path(sb3_rlap.__file__).resolve().parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([package_root, os.environ.get("PYTHONPATH", "")])}
    completed = subprocess.run(
        [sys.executable, str(tmp_path / "runner.py"), str(tmp_path / "pages.json"), str(tmp_path / "results.json")],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert completed.returncode == 0, completed.stderr[-4000:]
    failed = {page: error for page, error in json.loads((tmp_path / "results.json").read_text()).items() if error}
    assert not failed, "examples that do not run:\n\n" + "\n\n".join(f"{p}:\n{e}" for p, e in failed.items())
