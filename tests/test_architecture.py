"""docs/architecture.md follows the code: it names every module and sub-package of
``factory``, nothing else, and its import rules hold; and no module grows past 600 lines."""

from __future__ import annotations

import ast
import re
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "factory"
DOC = ROOT / "docs" / "architecture.md"

#: Most lines a module may have (the house rule: a longer one is asking to be split).
MAX_LINES = 600


def _section(text: str, heading: str) -> str:
    m = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, re.M | re.S)
    assert m is not None, f"docs/architecture.md has no section '## {heading}'"
    return m.group(1)


def documented_modules(text: str) -> set[str]:
    """Paths named in the module map: ``- `cells/core/node.py` ...`` (a file) or ``cells/core/`` (a package)."""
    return set(re.findall(r"^\s*- `([A-Za-z0-9_/]+(?:\.py|/))`", _section(text, "Modules"), re.M))


def package_modules(package: Path) -> set[str]:
    """Every module (``x/y.py``) and sub-package (``x/``) of ``package``, relative to it; ``__init__.py`` files
    are their packages."""
    out: set[str] = set()
    for path in package.rglob("*.py"):
        rel = path.relative_to(package)
        if path.name == "__init__.py":
            out.add(rel.parent.as_posix() + "/" if rel.parent != Path(".") else "__init__.py")
        else:
            out.add(rel.as_posix())
    return out


def declared_imports(text: str) -> dict[str, set[str]]:
    """``room -> a, b`` lines of the ``imports`` block of the section *Imports*."""
    block = re.search(r"```imports\n(.*?)```", _section(text, "Imports"), re.S)
    assert block is not None, "the section '## Imports' has no ```imports block"
    rules: dict[str, set[str]] = {}
    for line in block.group(1).splitlines():
        line = line.split("#")[0].strip()
        if not line:
            continue
        room, _, targets = line.partition("->")
        names = {t.strip() for t in targets.split(",") if t.strip() and t.strip() != "(nothing of ours)"}
        rules[room.strip()] = names
    return rules


def _room(module: str) -> str:
    """``factory.cells.core.node`` -> ``cells``; ``factory.api`` -> ``api``; ``factory`` -> ``factory``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "factory"


def actual_imports(package: Path) -> dict[str, set[str]]:
    """Room -> the other rooms its modules import (at run time: ``if TYPE_CHECKING`` blocks excluded)."""
    edges: dict[str, set[str]] = defaultdict(set)
    for path in package.rglob("*.py"):
        rel = path.relative_to(package.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
            pkg = parts
        else:
            pkg = parts[:-1]
        module = ".".join(parts)
        tree = ast.parse(path.read_text(encoding="utf-8"))
        typing_only = {
            id(n)
            for block in ast.walk(tree)
            if isinstance(block, ast.If) and "TYPE_CHECKING" in ast.unparse(block.test)
            for n in ast.walk(block)
        }
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            targets: list[str] = []
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = pkg[: len(pkg) - (node.level - 1)]
                    targets = [".".join([*base, *([node.module] if node.module else [])])]
                elif node.module:
                    targets = [node.module]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            for target in targets:
                if target.split(".")[0] == package.name and _room(target) != _room(module):
                    edges[_room(module)].add(_room(target))
    return edges


def test_every_module_and_sub_package_is_in_the_map() -> None:
    doc = documented_modules(DOC.read_text(encoding="utf-8"))
    code = package_modules(PACKAGE)
    assert code - doc == set(), f"docs/architecture.md does not name: {sorted(code - doc)}"
    assert doc - code == set(), f"docs/architecture.md names what is not in factory/: {sorted(doc - code)}"


def test_imports_run_as_the_map_says() -> None:
    rules = declared_imports(DOC.read_text(encoding="utf-8"))
    edges = actual_imports(PACKAGE)
    rooms = {
        _room("factory." + m.rstrip("/").removesuffix(".py").replace("/", ".")) if m != "__init__.py" else "factory"
        for m in package_modules(PACKAGE)
    }
    assert rooms - set(rules) == set(), f"rooms without an import rule: {sorted(rooms - set(rules))}"
    wrong = {room: sorted(targets - rules.get(room, set())) for room, targets in edges.items()}
    wrong = {room: t for room, t in wrong.items() if t}
    assert not wrong, f"imports the map does not allow: {wrong}"


def test_the_station_core_builds_on_nothing_else_of_cells() -> None:
    """``cells/core`` is what the other rooms of ``cells`` build on: it imports none of them at run time."""
    edges = actual_imports(PACKAGE / "cells")  # rooms of the cells package: core, stations, feeding, ...
    assert edges.get("core", set()) <= set(), f"cells/core imports {sorted(edges['core'])}"
    assert "core" in set().union(*edges.values()), "no room of cells imports core: the check sees nothing"


def test_no_module_is_over_the_limit() -> None:
    long = {
        p.relative_to(ROOT).as_posix(): n
        for p in PACKAGE.rglob("*.py")
        if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_LINES
    }
    assert not long, f"modules over {MAX_LINES} lines (split them by idea): {long}"


def test_the_checks_see_what_they_check(tmp_path: Path) -> None:
    """The helpers find a module missing from a map and an import against the rules."""
    pkg = tmp_path / "factory"
    (pkg / "low").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "low" / "__init__.py").write_text("")
    (pkg / "low" / "a.py").write_text("from ..high import x\n")
    (pkg / "high.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .low import a\n")
    assert package_modules(pkg) == {"__init__.py", "low/", "low/a.py", "high.py"}
    assert actual_imports(pkg) == {"low": {"high"}}  # the typing-only import does not count
    text = "## Modules\n- `__init__.py` w\n- `low/` x\n- `low/a.py` y\n## Imports\n```imports\nlow -> (nothing of ours)\nhigh -> low\n```\n"
    assert package_modules(pkg) - documented_modules(text) == {"high.py"}
    assert declared_imports(text) == {"low": set(), "high": {"low"}}
