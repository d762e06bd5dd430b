"""Generate the key reference of docs/scenarios.md from the configuration models.

Every table a scenario can contain is a pydantic model owned by its component;
this module renders each model's keys with their type, unit, default and
description, so the reference can never drift from the code. The generated part
of docs/scenarios.md sits between the ``BEGIN``/``END`` markers below.

    python -m factory.scenario.docgen docs/scenarios.md          # rewrite the reference
    python -m factory.scenario.docgen --check docs/scenarios.md  # exit 1 if out of date
"""

from __future__ import annotations

import argparse
import enum
import sys
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal, Union, get_args, get_origin

from pydantic import BaseModel
from pydantic.fields import FieldInfo
from pydantic_core import PydanticUndefined

from ..cells.core.downtime import CalendarConfig, CrewConfig, FailureModeConfig, MaintenanceConfig
from ..cells.core.node import NODE_KINDS
from ..cells.core.routing import RouteSpec
from ..cells.feeding.bowl import HopperConfig, JamConfig
from ..cells.feeding.components import FeederConfig
from ..cells.robotics.placer import PlaceConfig
from ..cells.robotics.robot import GripperConfig, PickConfig
from ..cells.stations.manual import OperatorPoolConfig
from ..cells.stations.source import ScheduleEntry
from ..cim.computers import COMPUTER_KINDS, CrashConfig
from ..cim.machine_files import ProgramConfig
from ..config import Config, DocType, Real, Whole
from ..faults.registry import FAULT_KINDS, NoParams
from ..faults.spec import FaultSpec, TriggerConfig
from ..network.topology import AreaConfig, LinkConfig, NetworkConfig, OutageConfig
from ..sim.distributions import Distribution
from ..urpp.config import TaskSpec
from ..urpp.diagnosis import DiagnosisConfig
from ..urpp.nodes import NodeConfig as UrppNodeConfig
from ..urpp.switching import SwitchingConfig
from .economics import EconomicsConfig
from .product import ProductConfig
from .schema import DEFAULT_KINDS, ResultsConfig, ScenarioMeta
from .urpp import UrppScenarioConfig

__all__ = ["BEGIN", "END", "model_table", "render_reference", "update_file"]

BEGIN = "<!-- BEGIN GENERATED KEY REFERENCE (python -m factory.scenario.docgen docs/scenarios.md) -->"
END = "<!-- END GENERATED KEY REFERENCE -->"

#: Shared sub-tables, documented once each.
SUBTABLES: tuple[type[Config], ...] = (
    FailureModeConfig,
    MaintenanceConfig,
    ScheduleEntry,
    PickConfig,
    GripperConfig,
    JamConfig,
    HopperConfig,
    FeederConfig,
    PlaceConfig,
    CrashConfig,
    TriggerConfig,
    AreaConfig,
    LinkConfig,
    OutageConfig,
)


def _doc_type(meta: list[Any]) -> DocType | None:
    for m in meta:
        if isinstance(m, DocType):
            return m
        if isinstance(m, Whole | Real):
            return m.doc
    return None


def _describe(annotation: Any, meta: list[Any] | None = None) -> tuple[str, str]:
    """(type, unit) of an annotation, for the reference tables."""
    meta = list(meta or [])
    if get_origin(annotation) is typing.Annotated:
        base, *extra = get_args(annotation)
        return _describe(base, [*meta, *extra])
    dt = _doc_type(meta)
    if dt is not None:
        return dt.type, dt.unit
    origin = get_origin(annotation)
    if origin in (Union, types.UnionType):
        parts = [a for a in get_args(annotation) if a is not type(None)]
        described = [_describe(a) for a in parts]
        units = {u for _, u in described if u}
        return " or ".join(t for t, _ in described), "/".join(sorted(units))
    if origin is Literal:
        return "one of " + ", ".join(f"`{v}`" for v in get_args(annotation)), ""
    if origin is list:
        (item,) = get_args(annotation)
        t, u = _describe(item)
        return f"list of {t}", u
    if origin is dict:
        k, v = get_args(annotation)
        kt, _ = _describe(k)
        vt, vu = _describe(v)
        return f"table {kt} = {vt}", vu
    if isinstance(annotation, type):
        if issubclass(annotation, BaseModel):
            title = annotation.doc_title if issubclass(annotation, Config) else annotation.__name__
            return f"table ({title})", ""
        if issubclass(annotation, bool):
            return "true or false", ""
        if issubclass(annotation, int):
            return "integer", ""
        if issubclass(annotation, float):
            return "number", ""
        if issubclass(annotation, str):
            return "string", ""
        if issubclass(annotation, Distribution):
            return "distribution", "s"
        if issubclass(annotation, RouteSpec):
            return "route", ""
        if issubclass(annotation, enum.Enum):
            return "one of " + ", ".join(f"`{m.value}`" for m in annotation), ""
    return str(annotation), ""


def _default(info: FieldInfo) -> str:
    if info.is_required():
        return "required"
    if info.default_factory is not None:
        value = info.default_factory()  # type: ignore[call-arg]
        if isinstance(value, BaseModel):
            return "see table"
        return "`[]`" if value == [] else "`{}`" if value == {} else f"`{value!r}`"
    value = info.default
    if value is PydanticUndefined or value is None:
        return "none"
    if isinstance(value, bool):
        return f"`{str(value).lower()}`"
    if isinstance(value, str):
        return f'`"{value}"`'
    return f"`{value:g}`" if isinstance(value, float) else f"`{value}`"


def _table(model: type[Config], title: str, intro: str = "") -> list[str]:
    out = [f"### {title}", ""]
    doc = (model.__doc__ or "").strip().splitlines()[0] if model.__doc__ else ""
    if intro or doc:
        out += [intro or doc, ""]
    out += ["| key | type | unit | default | meaning |", "|---|---|---|---|---|"]
    for name, info in model.model_fields.items():
        key = info.alias or name
        ftype, unit = _describe(info.annotation, list(info.metadata))
        desc = (info.description or ("Selects this kind." if key == "kind" else "")).replace("|", "\\|")
        out.append(f"| `{key}` | {ftype.replace('|', chr(92) + '|')} | {unit or '-'} | {_default(info)} | {desc} |")
    out.append("")
    return out


def model_table(model: type[Config], title: str, intro: str = "") -> list[str]:
    """The Markdown lines of one table's reference: a heading, a line of introduction
    (``intro`` or the model's docstring) and a row per key (type, unit, default, meaning)."""
    return _table(model, title, intro)


def render_reference() -> str:
    """The generated key reference (Markdown)."""
    lines: list[str] = [BEGIN, "", "## Key reference", ""]
    lines += _table(ScenarioMeta, "`[scenario]`")
    lines += _table(ResultsConfig, "`[results]`")
    lines += _table(CrewConfig, "`[crews.<name>]`")
    lines += _table(CalendarConfig, "`[calendars.<name>]`")
    lines += _table(OperatorPoolConfig, "`[operators.<name>]`")
    for section in ("sources", "stations", "sinks"):
        kinds = sorted(k for (s, k) in NODE_KINDS if s == section)
        for kind in kinds:
            cls = NODE_KINDS[(section, kind)]
            default = " (the default kind)" if kind == DEFAULT_KINDS[section] else ""
            lines += _table(cls.config_type, f"`[[{section}]]` kind `{kind}`{default}")
    lines += _table(NetworkConfig, "`[network]`")
    for kind in sorted(COMPUTER_KINDS):
        lines += _table(COMPUTER_KINDS[kind].config_type, f"`[[computers]]` kind `{kind}`")
    lines += _table(ProgramConfig, "`[[programs]]`")
    lines += _table(
        ProductConfig,
        "`[product]`",
        "The product data files (bill of materials, options, process plan, machine files); "
        "their columns are described in docs/bandit.md.",
    )
    lines += _table(FaultSpec, "`[[faults]]`", "An injected fault; see docs/faults.md for the kinds and their effects.")
    lines += _table(EconomicsConfig, "`[economics]`", "The robot investment valued with the run; see docs/reports.md.")
    lines += _table(
        UrppScenarioConfig,
        "`[urpp]`",
        'A URPP as the robots\' control computer (`controller = "urpp"`); see docs/urpp.md.',
    )
    urpp_tables: tuple[tuple[type[Config], str], ...] = (
        (TaskSpec, "`[[urpp.tasks]]`"),
        (UrppNodeConfig, "`[urpp.node]`"),
        (SwitchingConfig, "`[urpp.network]`"),
        (DiagnosisConfig, "`[urpp.diagnosis]`"),
    )
    for urpp_model, title in urpp_tables:
        lines += _table(urpp_model, title)
    lines += ["## Fault kinds", "", "| kind | target | effect |", "|---|---|---|"]
    for name in sorted(FAULT_KINDS):
        fault_kind = FAULT_KINDS[name]
        lines.append(f"| `{name}` | {fault_kind.target} | {fault_kind.description} |")
    lines.append("")
    for name in sorted(FAULT_KINDS):
        model = FAULT_KINDS[name].params_model
        if model is not NoParams:
            lines += _table(model, f"`params` of `{name}`")
    lines += ["## Sub-tables", ""]
    for model in SUBTABLES:
        lines += _table(model, model.doc_title)
    lines += [END]
    return "\n".join(lines) + "\n"


def update_file(
    path: Path,
    check: bool = False,
    *,
    render: Callable[[], str] = render_reference,
    begin: str = BEGIN,
    end: str = END,
) -> bool:
    """Rewrite the generated part of ``path`` (between ``begin`` and ``end``, as ``render``
    makes it; by default the scenario key reference); with ``check``, only compare.
    True if up to date."""
    text = path.read_text(encoding="utf-8")
    if begin not in text or end not in text:
        raise SystemExit(f"{path}: markers not found")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    new = head + render().rstrip("\n") + tail
    if new == text:
        return True
    if not check:
        path.write_text(new, encoding="utf-8")
    return False


def command(argv: list[str] | None, prog: str, update: Callable[[Path, bool], bool], what: str) -> int:
    """``python -m PROG [--check] FILE``: ``update(FILE, check)`` a generated ``what``; the exit code."""
    p = argparse.ArgumentParser(prog=prog)
    p.add_argument("file", type=Path)
    p.add_argument("--check", action="store_true", help="exit 1 if the file is out of date")
    args = p.parse_args(argv)
    ok = update(args.file, args.check)
    if args.check and not ok:
        sys.stderr.write(f"{args.file}: {what} is out of date; run {prog} {args.file}\n")
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m factory.scenario.docgen [--check] FILE``; returns the exit code."""
    return command(argv, "python -m factory.scenario.docgen", update_file, "key reference")


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
