"""The product: bill of materials, options and variants, process plan, machine files.

This is what shop-floor control keeps: which parts make a unit (and which of
them are *key components*, 100 % pretested), the options a customer orders
(every combination is a variant; lot size one), the process plan (the
operations in order, the device that does each and its program, which may
depend on the options: ``CODE-{band}``), and the machine files (the programs).
The data live in files under ``scenarios/`` and are loaded and validated by
:mod:`factory.scenario.product`.

>>> p = Product("demo", bom=(BomLine("PCB", "board", 1, "pallet", False, "load", (), 0.0),
...                          BomLine("XA", "crystal A", 1, "magazine", True, "place", (("band", "A"),), 0.0),
...                          BomLine("XB", "crystal B", 1, "magazine", True, "place", (("band", "B"),), 0.0)),
...             options=(OptionSpec("band", ("A", "B"), (0.5, 0.5)),),
...             plan=(PlanStep(1, "load", "asrs", "LOAD", ""), PlanStep(2, "place", "R01", "R01-{band}", "")))
>>> p.variants()
['A', 'B']
>>> p.items("place", "B"), p.program("place", "B"), p.parts_per_unit("A")
((('XB', 1),), 'R01-B', 2)
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

from .machine_files import ProgramConfig

__all__ = ["BomLine", "OptionSpec", "PlanStep", "Product"]


@dataclass(frozen=True)
class BomLine:
    """One line of the bill of materials."""

    part_number: str
    description: str
    qty: int
    presentation: str  # pallet (the base part), tape, magazine, bowl, tray
    key: bool  # a key component: 100 % pretested before use
    operation: str  # the process-plan operation that places it
    options: tuple[tuple[str, str], ...]  # only in variants with these option values
    supplier_ppm: float

    def applies_to(self, chosen: dict[str, str]) -> bool:
        return all(chosen.get(k) == v for k, v in self.options)


@dataclass(frozen=True)
class OptionSpec:
    """An option a customer chooses: its values and the share of orders for each."""

    name: str
    values: tuple[str, ...]
    mix: tuple[float, ...]


@dataclass(frozen=True)
class PlanStep:
    """One operation of the process plan; ``program`` may name options: ``RF-{band}``."""

    seq: int
    operation: str
    device: str
    program: str
    description: str


@dataclass
class Product:
    """See the module docstring."""

    name: str
    bom: tuple[BomLine, ...]
    options: tuple[OptionSpec, ...]
    plan: tuple[PlanStep, ...]
    programs: tuple[ProgramConfig, ...] = ()
    unit: str = "unit"
    _by_op: dict[str, list[BomLine]] = field(default_factory=dict, init=False, repr=False)
    _by_device: dict[str, PlanStep] = field(default_factory=dict, init=False, repr=False)
    _steps: dict[str, PlanStep] = field(default_factory=dict, init=False, repr=False)
    _chosen: dict[str, dict[str, str]] = field(default_factory=dict, init=False, repr=False)
    _items: dict[tuple[str, str], tuple[tuple[str, int], ...]] = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        for line in self.bom:
            self._by_op.setdefault(line.operation, []).append(line)
        for step in self.plan:
            self._by_device.setdefault(step.device, step)
            self._steps[step.operation] = step

    # -- variants ------------------------------------------------------------
    def variants(self) -> list[str]:
        """Every variant, named by its option values joined with ``-``."""
        return ["-".join(combo) for combo in itertools.product(*(o.values for o in self.options))]

    def chosen(self, variant: str) -> dict[str, str]:
        """The option values of ``variant``."""
        hit = self._chosen.get(variant)
        if hit is not None:
            return hit
        values = variant.split("-")
        if len(values) != len(self.options):
            raise KeyError(f"unknown variant {variant!r}")
        out = {o.name: v for o, v in zip(self.options, values, strict=True)}
        for o in self.options:
            if out[o.name] not in o.values:
                raise KeyError(f"unknown variant {variant!r}")
        self._chosen[variant] = out
        return out

    # -- the plan ------------------------------------------------------------
    def step(self, operation: str) -> PlanStep:
        return self._steps[operation]

    def step_of(self, device: str) -> PlanStep | None:
        """The operation ``device`` does, if any."""
        return self._by_device.get(device)

    def items(self, operation: str, variant: str) -> tuple[tuple[str, int], ...]:
        """(part number, quantity) placed by ``operation`` in ``variant``."""
        key = (operation, variant)
        hit = self._items.get(key)
        if hit is None:
            chosen = self.chosen(variant)
            hit = tuple((b.part_number, b.qty) for b in self._by_op.get(operation, []) if b.applies_to(chosen))
            self._items[key] = hit
        return hit

    def program(self, operation: str, variant: str) -> str:
        """The program ``operation`` runs for ``variant``."""
        return self._steps[operation].program.format(**self.chosen(variant))

    def parts_per_unit(self, variant: str) -> int:
        """Parts in one unit of ``variant`` (the base part included)."""
        chosen = self.chosen(variant)
        return sum(b.qty for b in self.bom if b.applies_to(chosen))

    def key_parts(self) -> set[str]:
        return {b.part_number for b in self.bom if b.key}

    def line(self, part_number: str) -> BomLine:
        return next(b for b in self.bom if b.part_number == part_number)
