"""Load and validate product data files: BOM, variants, process plan, machine files.

``[product]`` in a scenario names a folder (relative to the scenario file) with

* ``bom.csv`` — ``part_number, description, qty, presentation, key, operation,
  options, supplier_ppm``; ``options`` is empty or ``name=value`` (``;``
  between several): the line is used only in variants with those values;
* ``variants.toml`` — ``[options.<name>]`` with ``values`` and ``mix`` (shares
  of orders, summing to 1);
* ``process_plan.csv`` — ``seq, operation, device, program, description``;
  ``program`` may name options (``RF-{band}``);
* ``machine_files.csv`` — ``device, program, version, size_bytes, load_s,
  capability, calibration``.

Every problem is one :class:`ScenarioError` naming the data file, its line and
the column: a missing or unknown column, a bad value, an operation or option
that does not exist, a program of the plan missing from the machine files.

Each file is read once; the sha256 of the very bytes parsed is kept as one of
the scenario's inputs (:mod:`factory.provenance`).
"""

from __future__ import annotations

import csv
import math
import os
import tomllib
from collections.abc import Iterator
from pathlib import Path, PurePath

from pydantic import Field

from ..cim.machine_files import ProgramConfig
from ..cim.product import BomLine, OptionSpec, PlanStep, Product
from ..config import MAX_COUNT, MAX_REAL, MAX_SECONDS, MAX_UNITS, NAME_PATTERN, Config, bound_text
from ..provenance import Input
from .errors import ScenarioError
from .locate import locate, nearest_line

__all__ = ["ProductConfig", "load_product"]

PRESENTATIONS = ("pallet", "tape", "magazine", "bowl", "tray")


class ProductConfig(Config):
    """The `[product]` table: where the product data files are."""

    doc_title = "product"

    name: str = Field(description="Name of the product.")
    unit: str = Field("unit", description="What one unit is called (`pager`: the KPI `pagers_per_hour`).")
    dir: str = Field(".", description="Folder of the data files, relative to the scenario file.")
    bom: str = Field("bom.csv", description="Bill of materials (CSV).")
    variants: str = Field("variants.toml", description="Options and their order mix (TOML).")
    plan: str = Field("process_plan.csv", description="Process plan (CSV).")
    machine_files: str = Field("machine_files.csv", description="Machine files: device programs (CSV).")


class _Files:
    """Reads the product's data files, each once, and keeps every file read as an input."""

    def __init__(self, folder: Path, rel_dir: str) -> None:
        self.folder = folder  # the data folder
        self.rel_dir = rel_dir  # the same, relative to the scenario's folder
        self.inputs: dict[str, Input] = {}

    def text(self, name: str, what: str) -> tuple[Path, str]:
        """``(path, text)`` of the data file ``name``; records the hash of the bytes it decodes."""
        path = self.folder / name
        shown = str(path)
        try:
            data = path.read_bytes()
        except FileNotFoundError:
            raise ScenarioError(shown, 0, "", f"no such file (expected {what})") from None
        except IsADirectoryError:
            raise ScenarioError(shown, 0, "", f"is a folder (expected {what})") from None
        except OSError as exc:
            raise ScenarioError(shown, 0, "", f"cannot read: {exc.strerror}") from None
        rel = PurePath(os.path.normpath(os.path.join(self.rel_dir, name))).as_posix()
        self.inputs.setdefault(rel, Input.of(rel, data))
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            kind = "TOML" if path.suffix == ".toml" else "CSV"
            raise ScenarioError(shown, 0, "", f"not UTF-8 text (expected a {kind} file in UTF-8)") from None
        return path, text.replace("\r\n", "\n").replace("\r", "\n")  # as text-mode reading does


def _rows(path: Path, text: str, columns: tuple[str, ...]) -> Iterator[tuple[int, dict[str, str]]]:
    name = str(path)
    reader = csv.DictReader(text.splitlines())
    header = reader.fieldnames or []
    for col in header:
        if col not in columns:
            raise ScenarioError(name, 1, col, f"unknown column (expected: {', '.join(columns)})")
    for col in columns:
        if col not in header:
            raise ScenarioError(name, 1, col, "missing column (expected a header with it)")
    for row in reader:
        if None in row:
            raise ScenarioError(name, reader.line_num, "", "more values than columns (expected one per column)")
        yield reader.line_num, {k: (v or "").strip() for k, v in row.items()}


def _fail(name: str, line: int, col: str, message: str) -> ScenarioError:
    return ScenarioError(name, line, col, message)


BOM_COLUMNS = ("part_number", "description", "qty", "presentation", "key", "operation", "options", "supplier_ppm")
PLAN_COLUMNS = ("seq", "operation", "device", "program", "description")
MF_COLUMNS = ("device", "program", "version", "size_bytes", "load_s", "capability", "calibration")


def _int(name: str, line: int, col: str, value: str, minimum: int, maximum: int = MAX_COUNT) -> int:
    try:
        v = int(value)
    except ValueError:
        raise ScenarioError(name, line, col, f"got {value[:40]!r} (expected a whole number >= {minimum})") from None
    if v < minimum:
        raise ScenarioError(name, line, col, f"got {v} (expected a whole number >= {minimum})")
    if v > maximum:
        raise ScenarioError(name, line, col, f"got {value[:40]} (expected a whole number <= {bound_text(maximum)})")
    return v


def _float(name: str, line: int, col: str, value: str, maximum: float = MAX_REAL) -> float:
    try:
        v = float(value)
    except ValueError:
        raise ScenarioError(name, line, col, f"got {value[:40]!r} (expected a number >= 0)") from None
    if not (math.isfinite(v) and v >= 0):
        raise ScenarioError(name, line, col, f"got {value[:40]!r} (expected a number >= 0)")
    if v > maximum:
        raise ScenarioError(name, line, col, f"got {value[:40]} (expected a number <= {bound_text(maximum)})")
    return v


def _options(path: Path, text: str) -> tuple[OptionSpec, ...]:
    name = str(path)
    try:
        doc = tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError) as exc:  # ValueError: an integer of over 4300 digits
        raise ScenarioError(name, 1, "document", f"malformed TOML: {exc} (expected valid TOML)") from None
    pos = locate(text)
    for key in doc:
        if key != "options":
            raise ScenarioError(name, nearest_line(pos, (key,)), key, "unknown table (expected [options.<name>])")
    out = []
    for opt, table in (doc.get("options") or {}).items():
        where = ("options", opt)
        line = nearest_line(pos, where)
        if not isinstance(table, dict) or set(table) - {"values", "mix"}:
            raise ScenarioError(name, line, f"options.{opt}", "expected a table with values and mix")
        values, mix = table.get("values"), table.get("mix")
        if (
            not isinstance(values, list)
            or not values
            or not all(isinstance(v, str) and NAME_PATTERN.match(v) for v in values)
        ):
            raise ScenarioError(
                name, nearest_line(pos, (*where, "values")), f"options.{opt}.values", "expected a list of names"
            )
        if len(set(values)) != len(values):
            raise ScenarioError(
                name, nearest_line(pos, (*where, "values")), f"options.{opt}.values", "duplicate values"
            )
        if (
            not isinstance(mix, list)
            or len(mix) != len(values)
            or not all(isinstance(m, int | float) and not isinstance(m, bool) and m >= 0 for m in mix)
        ):
            raise ScenarioError(
                name, nearest_line(pos, (*where, "mix")), f"options.{opt}.mix", "expected one share >= 0 per value"
            )
        if abs(math.fsum(mix) - 1.0) > 1e-9:
            raise ScenarioError(
                name,
                nearest_line(pos, (*where, "mix")),
                f"options.{opt}.mix",
                f"shares sum to {math.fsum(mix):g} (expected 1)",
            )
        out.append(OptionSpec(opt, tuple(values), tuple(float(m) for m in mix)))
    if not out:
        raise ScenarioError(name, 1, "options", "no options (expected at least one [options.<name>])")
    return tuple(out)


def load_product(cfg: ProductConfig, scenario_path: str) -> tuple[Product, tuple[Input, ...]]:
    """Read and validate the product data files named by ``cfg``.

    Returns:
        The product, and the files read (paths relative to the folder of
        ``scenario_path``, or to the current folder for ``"<memory>"``), sorted by path.
    """
    base = Path(scenario_path).parent / cfg.dir if scenario_path != "<memory>" else Path(cfg.dir)
    files = _Files(base, cfg.dir)
    options = _options(*files.text(cfg.variants, "the product's variants.toml"))
    known = {o.name: set(o.values) for o in options}

    plan_path, plan_text = files.text(cfg.plan, "a product data file")
    plan: list[PlanStep] = []
    plan_lines: dict[str, int] = {}
    devices: dict[str, int] = {}
    for line, row in _rows(plan_path, plan_text, PLAN_COLUMNS):
        n = str(plan_path)
        seq = _int(n, line, "seq", row["seq"], 1)
        if plan and seq <= plan[-1].seq:
            raise ScenarioError(n, line, "seq", f"got {seq} (expected more than {plan[-1].seq}, in order)")
        op = row["operation"]
        if not op:
            raise ScenarioError(n, line, "operation", "empty (expected an operation name)")
        if op in plan_lines:
            raise ScenarioError(n, line, "operation", f"duplicate operation {op!r} (also line {plan_lines[op]})")
        if not NAME_PATTERN.match(row["device"]):
            raise ScenarioError(n, line, "device", f"got {row['device']!r} (expected a device name)")
        if row["device"] in devices:
            raise ScenarioError(
                n, line, "device", f"{row['device']!r} already does an operation (line {devices[row['device']]})"
            )
        try:
            row["program"].format(**{k: "x" for k in known})
        except (KeyError, IndexError, ValueError) as exc:
            raise ScenarioError(
                n,
                line,
                "program",
                f"{row['program']!r} names an unknown option {exc} (expected one of: {', '.join(known)})",
            ) from None
        plan_lines[op] = line
        devices[row["device"]] = line
        plan.append(PlanStep(seq, op, row["device"], row["program"], row["description"]))
    if not plan:
        raise ScenarioError(str(plan_path), 1, "", "no operations (expected at least one row)")

    bom_path, bom_text = files.text(cfg.bom, "a product data file")
    bom: list[BomLine] = []
    seen_parts: dict[str, int] = {}
    for line, row in _rows(bom_path, bom_text, BOM_COLUMNS):
        n = str(bom_path)
        pn = row["part_number"]
        if not NAME_PATTERN.match(pn):
            raise ScenarioError(
                n, line, "part_number", f"got {pn!r} (expected a part number of letters, digits, '_', '-', '.')"
            )
        if pn in seen_parts:
            raise ScenarioError(n, line, "part_number", f"duplicate part number {pn!r} (also line {seen_parts[pn]})")
        seen_parts[pn] = line
        qty = _int(n, line, "qty", row["qty"], 1, MAX_UNITS)
        if row["presentation"] not in PRESENTATIONS:
            raise ScenarioError(
                n, line, "presentation", f"got {row['presentation']!r} (expected one of: {', '.join(PRESENTATIONS)})"
            )
        if row["key"] not in ("yes", "no"):
            raise ScenarioError(n, line, "key", f"got {row['key']!r} (expected yes or no)")
        if row["operation"] not in plan_lines:
            raise ScenarioError(
                n, line, "operation", f"unknown operation {row['operation']!r} (expected one of the process plan)"
            )
        opts: list[tuple[str, str]] = []
        for item in filter(None, (s.strip() for s in row["options"].split(";"))):
            k, _, v = item.partition("=")
            if k not in known:
                raise ScenarioError(n, line, "options", f"unknown option {k!r} (expected one of: {', '.join(known)})")
            if v not in known[k]:
                raise ScenarioError(
                    n, line, "options", f"{k} has no value {v!r} (expected one of: {', '.join(sorted(known[k]))})"
                )
            opts.append((k, v))
        ppm = _float(n, line, "supplier_ppm", row["supplier_ppm"] or "0")
        if ppm > 1e6:
            raise ScenarioError(n, line, "supplier_ppm", f"got {ppm:g} (expected at most 1e6)")
        bom.append(
            BomLine(
                pn,
                row["description"],
                qty,
                row["presentation"],
                row["key"] == "yes",
                row["operation"],
                tuple(opts),
                ppm,
            )
        )
    bases = [b for b in bom if b.presentation == "pallet"]
    if len(bases) != 1:
        raise ScenarioError(
            str(bom_path),
            1,
            "presentation",
            f"{len(bases)} lines with presentation pallet (expected exactly one base part)",
        )

    mf_path, mf_text = files.text(cfg.machine_files, "a product data file")
    programs: list[ProgramConfig] = []
    have: set[tuple[str, str]] = set()
    for line, row in _rows(mf_path, mf_text, MF_COLUMNS):
        n = str(mf_path)
        key = (row["device"], row["program"])
        if key in have:
            raise ScenarioError(n, line, "program", f"duplicate program {row['program']!r} for {row['device']!r}")
        have.add(key)
        try:
            programs.append(
                ProgramConfig(
                    device=row["device"],
                    program=row["program"],
                    version=_int(n, line, "version", row["version"], 1),
                    size_bytes=_int(n, line, "size_bytes", row["size_bytes"], 0),
                    load=_float(n, line, "load_s", row["load_s"], MAX_SECONDS),
                    capability=row["capability"],
                    calibration=row["calibration"],
                )
            )
        except ValueError as exc:  # pydantic: a bad device name
            raise ScenarioError(n, line, "device", f"got {row['device']!r} (expected a device name)") from exc

    product = Product(cfg.name, tuple(bom), options, tuple(plan), tuple(programs), cfg.unit)
    for step in plan:
        for variant in product.variants():
            prog = product.program(step.operation, variant)
            if (step.device, prog) not in have:
                raise ScenarioError(
                    str(plan_path),
                    plan_lines[step.operation],
                    "program",
                    f"program {prog!r} for {step.device!r} (variant {variant}) is not in {cfg.machine_files} "
                    "(expected a row for it: a missing program is an error)",
                )
    return product, tuple(sorted(files.inputs.values()))
