"""What ``import factory``, ``factory --help``, ``factory validate`` and a small run load.

The packages import their modules on first use (PEP 562) and the heavy libraries are
imported where a command needs them, so the command starts at once. Each check runs a
fresh interpreter and reads its ``sys.modules``; the lazy names must still resolve, and
every built-in kind must still be known once a scenario is loaded (compared with a
process that imported every module of the package).
"""

from __future__ import annotations

import ast
import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

import factory

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "factory"

#: Libraries no command imports unless it needs them.
HEAVY = ("pandas", "pyarrow", "scipy", "networkx", "pymunk", "zenoh", "dask", "distributed", "matplotlib", "tqdm")
#: What parsing the command line needs none of either.
MODEL = ("pydantic", "numpy", "simpy")

ONE_STATION = """\
[scenario]
name = "one-station"
until = "1h"
[[sources]]
name = "in"
part = "widget"
interarrival = { dist = "exponential", mean = "60s" }
to = "m1"
[[stations]]
name = "m1"
process = { dist = "exponential", mean = "50s" }
to = "out"
[[sinks]]
name = "out"
"""


def _modules(code: str, *args: str) -> set[str]:
    """The modules a fresh interpreter has loaded after running ``code`` (which may exit)."""
    wrapped = (
        "import json, sys\n"
        "try:\n" + "".join(f"    {line}\n" for line in code.splitlines()) + "except SystemExit:\n    pass\n"
        "sys.stdout.write('\\nMODULES ' + json.dumps(sorted(sys.modules)) + '\\n')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", wrapped, *args], cwd=ROOT, capture_output=True, text=True, timeout=120, check=True
    )
    line = out.stdout.rsplit("\nMODULES ", 1)[1]
    return set(json.loads(line))


def _loaded(modules: set[str], libraries: tuple[str, ...]) -> list[str]:
    return sorted(lib for lib in libraries if lib in modules or any(m.startswith(lib + ".") for m in modules))


@pytest.mark.timeout(120)
def test_import_factory_loads_nothing_but_the_package() -> None:
    modules = _modules("import factory")
    assert _loaded(modules, HEAVY + MODEL) == []
    assert {m for m in modules if m.startswith("factory")} == {"factory", "factory._lazy", "factory._version"}


@pytest.mark.timeout(120)
def test_help_loads_no_model_and_no_heavy_library() -> None:
    modules = _modules("from factory.cli import main\nmain(['--help'])")
    assert _loaded(modules, HEAVY + MODEL) == []
    assert not {m for m in modules if m.startswith(("factory.cells", "factory.cim", "factory.network", "factory.api"))}
    out = subprocess.run(
        [sys.executable, "-m", "factory", "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    for command in ("run", "validate", "campaign", "urpp", "watch", "inject", "agent", "report"):
        assert f"    {command} " in out.stdout, out.stdout


@pytest.mark.timeout(120)
def test_run_help_still_lists_every_transport_option() -> None:
    out = subprocess.run(
        [sys.executable, "-m", "factory", "run", "--help"], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "--bus {local,zenoh}" in out.stdout and "--zenoh-listen" in out.stdout, out.stdout


@pytest.mark.timeout(120)
def test_validate_loads_no_heavy_library(tmp_path: Path) -> None:
    for scenario in (ROOT / "scenarios" / "bandit.toml", tmp_path / "one.toml"):
        (tmp_path / "one.toml").write_text(ONE_STATION)
        modules = _modules(f"from factory.cli import main\nmain(['validate', {str(scenario)!r}])")
        assert _loaded(modules, HEAVY) == [], scenario


@pytest.mark.timeout(120)
def test_a_small_run_loads_only_what_it_uses(tmp_path: Path) -> None:
    (tmp_path / "one.toml").write_text(ONE_STATION)
    modules = _modules(f"from factory.cli import main\nmain(['run', {str(tmp_path / 'one.toml')!r}])")
    # pandas (and with it pyarrow) makes the result tables
    assert _loaded(modules, ("scipy", "networkx", "pymunk", "zenoh", "dask", "distributed", "matplotlib")) == []


def test_the_lazy_names_resolve() -> None:
    assert set(factory.__all__) <= set(dir(factory))
    for name in factory.__all__:
        assert getattr(factory, name) is not None, name
    assert factory.load_scenario is importlib.import_module("factory.scenario.loader").load
    assert factory.build is importlib.import_module("factory.scenario.build").build
    assert factory.cells is importlib.import_module("factory.cells")  # a sub-package, as an attribute
    with pytest.raises(AttributeError, match="no attribute 'nothing_here'"):
        _ = factory.nothing_here


def _packages() -> list[str]:
    return sorted(
        ".".join(p.relative_to(ROOT).parent.parts) for p in PACKAGE.rglob("__init__.py") if p.parent.name != "cli"
    )


@pytest.mark.parametrize("package", _packages())
def test_every_package_hands_out_its_public_names(package: str) -> None:
    """Each name of a package's ``__all__`` resolves (lazily) and is listed by ``dir``."""
    module = importlib.import_module(package)
    assert set(module.__all__) <= set(dir(module))
    for name in module.__all__:
        assert getattr(module, name) is not None, f"{package}.{name}"


def _registering_modules() -> set[str]:
    """The modules of factory that register a kind (a ``@register_*`` decorator or call), read from the source."""
    found = set()
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            target = node.func if isinstance(node, ast.Call) else node
            if isinstance(node, ast.ClassDef | ast.FunctionDef):
                names = [d.func if isinstance(d, ast.Call) else d for d in node.decorator_list]
            elif isinstance(node, ast.Call) and isinstance(target, ast.Name):
                names = [target]
            else:
                continue
            if any(isinstance(n, ast.Name) and n.id.startswith("register_") for n in names):
                found.add(".".join(path.relative_to(ROOT).with_suffix("").parts))
    return found


def test_the_built_in_kinds_module_imports_every_registering_module() -> None:
    from factory.scenario import kinds

    imported = {m.__name__ for m in kinds.MODULES}
    # kinds a scenario does not name: transports (factory.network.transport.transports() imports
    # zenoh_bus) and message types (all in messages, imported with the bus)
    elsewhere = {"factory.network.transport", "factory.network.zenoh_bus", "factory.network.messages"}
    found = _registering_modules()
    assert len(found) > 20, f"the source scan sees too little: {sorted(found)}"
    missing = found - imported - elsewhere
    assert not missing, f"register kinds but factory/scenario/kinds.py does not import them: {sorted(missing)}"


REGISTRIES = (
    "from factory.cells.core.node import NODE_KINDS as nodes\n"
    "from factory.cim.computers import COMPUTER_KINDS as computers\n"
    "from factory.faults.registry import FAULT_KINDS as faults\n"
    "from factory.urpp.voting import VOTERS as voters\n"
    "from factory.network.topology import LINK_KINDS as links\n"
    "from factory.network.transport import transports\n"
    "print(json.dumps({'nodes': sorted(map(list, nodes)), 'computers': sorted(computers), 'faults': sorted(faults),"
    " 'voters': sorted(voters), 'links': sorted(links), 'transports': sorted(transports())}))\n"
)


@pytest.mark.timeout(120)
def test_a_loaded_scenario_knows_every_kind_a_full_import_registers() -> None:
    """The registries after one load equal those of a process that imported every module of factory."""

    def registries(setup: str) -> dict[str, list[object]]:
        code = "import json\n" + setup + REGISTRIES
        out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        return dict(json.loads(out.stdout.splitlines()[-1]))

    everything = registries(
        "import importlib, pkgutil, factory\n"
        "for m in pkgutil.walk_packages(factory.__path__, 'factory.'):\n"
        "    if not m.name.endswith('__main__'):\n"
        "        importlib.import_module(m.name)\n"
    )
    loaded = registries(f"import factory\nfactory.loads_scenario({ONE_STATION!r})\n")
    assert loaded == everything
    assert ["stations", "machine"] in everything["nodes"] and "station-breakdown" in everything["faults"]
    top = registries("import factory\nfactory.NODE_KINDS, factory.FAULT_KINDS\n")
    assert top["nodes"] == everything["nodes"] and top["faults"] == everything["faults"]
