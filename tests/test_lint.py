"""The code style and typing rules of pyproject.toml hold (ruff and mypy)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", *args], cwd=ROOT, capture_output=True, text=True, timeout=240)


@pytest.mark.timeout(300)
def test_ruff_check() -> None:
    out = _run("ruff", "check", "factory", "tests", "benchmarks")
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.timeout(300)
def test_ruff_format() -> None:
    out = _run("ruff", "format", "--check", "factory", "tests", "benchmarks")
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.timeout(300)
def test_mypy() -> None:
    out = _run("mypy")
    assert out.returncode == 0, out.stdout + out.stderr


#: The attribute probes (``getattr``/``hasattr`` with a literal name on something other than
#: ``self``) that stay, each with its reason. Anything else is a probe between objects: declare
#: the interface (a typed attribute, a method or a Protocol of the room that owns the behaviour).
ALLOWED_PROBES = {
    # SimPy has no public count of the events it has processed; constraints.txt pins the version
    # and events_processed() says -1 when a SimPy without these is installed.
    ("factory/sim/simulation.py", "_eid"),
    ("factory/sim/simulation.py", "_queue"),
    # a voter's program names the function it runs (any callable; its module and name, if any)
    ("factory/urpp/voting.py", "__module__"),
    ("factory/urpp/voting.py", "__qualname__"),
    # concurrent.futures has no public way to kill a pool's worker processes (Ctrl-C)
    ("factory/campaign/runner.py", "_processes"),
}


def _probes(package: Path) -> set[tuple[str, str, int]]:
    """(file relative to the package's parent, attribute name, line) of every probe in ``package``."""
    import ast

    found = set()
    for path in sorted(package.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)):
                continue
            if node.func.id not in ("getattr", "hasattr") or len(node.args) < 2:
                continue
            obj, name = node.args[0], node.args[1]
            if not (isinstance(name, ast.Constant) and isinstance(name.value, str)):
                continue
            if isinstance(obj, ast.Name) and obj.id in ("self", "cls"):
                continue
            found.add((path.relative_to(package.parent).as_posix(), name.value, node.lineno))
    return found


def test_no_attribute_probes_on_other_objects() -> None:
    found = _probes(ROOT / "factory")
    extra = sorted(p for p in found if p[:2] not in ALLOWED_PROBES)
    assert not extra, "probes on other objects (declare the interface instead): " + ", ".join(
        f"{f}:{line} {name!r}" for f, name, line in extra
    )
    gone = ALLOWED_PROBES - {p[:2] for p in found}
    assert not gone, f"allowed probes no longer in the code (drop them from ALLOWED_PROBES): {sorted(gone)}"


def test_the_probe_check_sees_probes_and_lets_self_be(tmp_path: Path) -> None:
    pkg = tmp_path / "factory"
    pkg.mkdir()
    (pkg / "m.py").write_text(
        "def f(x, self):\n"
        "    a = getattr(x.bus, 'endpoint', None)\n"
        "    b = hasattr(x, 'n_in')\n"
        "    c = getattr(self, 'to', None)\n"
        "    return getattr(x, a), a, b, c\n"
    )
    assert _probes(pkg) == {("factory/m.py", "endpoint", 2), ("factory/m.py", "n_in", 3)}
