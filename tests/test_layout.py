"""The package's layers (docs/design.md, "Layout"): what may import what, and no import cycle, counting the
imports inside functions."""

from __future__ import annotations

import ast
import pathlib
import sys

import sb3_rlap
from sb3_rlap.registry import exported_variants

PACKAGE = pathlib.Path(sb3_rlap.__file__).parent
#: The algorithm folders: the registry's exported entries.
ALGORITHMS = {entry.path.partition(":")[0].split(".")[1] for entry in exported_variants().values()}
#: The layers each layer may import (besides itself); the package's own ``__init__`` is the layer ``sb3_rlap``.
ALLOWED = {
    "planners": set(),
    "common": set(),
    "registry": set(),
    "envs": {"common"},
    "rlap": {"common", "planners"},
    **{name: {"rlap", "common", "planners"} for name in ALGORITHMS},
    "sb3_rlap": {"registry", "common", "planners", "envs", "rlap", *ALGORITHMS},
    "experiments": {"sb3_rlap", "registry", "common", "planners", "envs", "rlap", *ALGORITHMS},
}


def module_name(path: pathlib.Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: pathlib.Path, modules: set[str]) -> set[str]:
    """The package's modules ``path`` imports, anywhere in it (a ``from package import submodule`` counts the
    submodule)."""
    name = module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = package.split(".")[: len(package.split(".")) - node.level + 1] if node.level else []
            source = ".".join([*base, node.module] if node.module else base)
            found |= {
                f"{source}.{alias.name}" if f"{source}.{alias.name}" in modules else source for alias in node.names
            }
    return {module for module in found if module in modules and module != name}


def graph() -> dict[str, set[str]]:
    paths = {module_name(path): path for path in PACKAGE.rglob("*.py")}
    return {name: imports(path, set(paths)) for name, path in paths.items()}


def layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "sb3_rlap"


def test_every_import_stays_within_the_layers_it_may_use() -> None:
    edges = graph()
    assert {layer(module) for module in edges} <= set(ALLOWED), "a new layer: add it to ALLOWED and docs/design.md"
    crossing = sorted(
        f"{module} imports {target}"
        for module, targets in edges.items()
        for target in targets
        if layer(target) != layer(module) and layer(target) not in ALLOWED[layer(module)]
    )
    assert not crossing


def test_no_module_imports_itself_through_others() -> None:
    edges = graph()
    cycles = []
    for start in edges:  # depth-first search from each module for a path back to it
        stack, seen = [(start, [start])], set()
        while stack:
            module, path = stack.pop()
            for target in edges[module]:
                if target == start:
                    cycles.append(" -> ".join([*path, start]))
                elif target not in seen:
                    seen.add(target)
                    stack.append((target, [*path, target]))
    assert not cycles


def test_the_checks_see_a_crossing_and_a_cycle(tmp_path, monkeypatch) -> None:
    # The checks above must be able to fail: a planner module importing the RLAP layer crosses a layer, and two
    # modules importing each other (inside a function) make a cycle.
    edges = {"sb3_rlap.planners.x": {"sb3_rlap.rlap.y"}, "sb3_rlap.rlap.y": {"sb3_rlap.planners.x"}}
    monkeypatch.setattr(sys.modules[__name__], "graph", lambda: edges)
    for check in (test_every_import_stays_within_the_layers_it_may_use, test_no_module_imports_itself_through_others):
        try:
            check()
        except AssertionError:
            continue
        raise AssertionError(f"{check.__name__} passed on a bad graph")
    source = tmp_path / "sb3_rlap" / "planners" / "x.py"
    source.parent.mkdir(parents=True)
    source.write_text("def f():\n    from sb3_rlap.rlap import y\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", tmp_path / "sb3_rlap")
    assert imports(source, {"sb3_rlap.rlap", "sb3_rlap.rlap.y"}) == {"sb3_rlap.rlap.y"}
