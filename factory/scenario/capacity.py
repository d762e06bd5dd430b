"""The line's capacity from its modelled operations (no tuned delays).

For every station on the main flow the mean time it needs per unit is worked
out from its configuration and, for stations that follow the product's process
plan, from the product data:

* a **placement robot**: registering the unit plus one ``cycle`` per component
  it places, averaged over the variants by the order mix, plus the expected
  program changeover (a program that depends on the options changes between two
  consecutive orders with probability ``1 - sum p_program^2``);
* a **machine, vision station or tester**: its ``process`` time (plus the
  expected changeover), over its ``servers``;
* a **conveyor**: one pitch time (``pitch_m / speed_m_per_s``) per unit;
* the **AS/RS**: its ``load`` time;
* a **pretest station**: its ``test`` time for every key component a unit needs
  from it, over the share of components that pass (good ones not falsely
  rejected, plus defective ones missed: ``(1 - q)(1 - false_reject) + q miss``
  for a supplier defect rate ``q``).

Each is divided by its availability (``MTTF / (MTTF + MTTR)`` of its failure
modes). The station needing the most time per unit is the bottleneck; the line's
capacity is 3600 s over that time. Rework stations are off the main flow and
left out.
"""

from __future__ import annotations

import itertools
import math
from typing import Any

from ..cells.core.node import DowntimeConfig, EquipmentConfig, NodeConfig
from ..cim.product import Product
from .schema import Scenario

__all__ = ["capacity_table", "line_capacity", "variant_mix"]

_OFF_FLOW = {"rework", "sink", "source", "buffer", "magazine", "bowl_feeder"}


def variant_mix(product: Product) -> dict[str, float]:
    """Probability of each variant under the order mix (options independent)."""
    out: dict[str, float] = {}
    for combo in itertools.product(*(zip(o.values, o.mix, strict=True) for o in product.options)):
        out["-".join(v for v, _ in combo)] = math.prod(p for _, p in combo)
    return out


def _availability(cfg: NodeConfig) -> float:
    a = 1.0
    for mode in cfg.failures if isinstance(cfg, DowntimeConfig) else ():
        a *= mode.ttf.mean / (mode.ttf.mean + mode.ttr.mean)
    return a


def _changeover(scn: Scenario, device: str, mix: dict[str, float]) -> float:
    product = scn.product
    if product is None:
        return 0.0
    step = product.step_of(device)
    if step is None:
        return 0.0
    probs: dict[str, float] = {}
    for v, p in mix.items():
        prog = product.program(step.operation, v)
        probs[prog] = probs.get(prog, 0.0) + p
    loads = {p.program: p.load for p in scn.programs if p.device == device}
    change = 1.0 - sum(p * p for p in probs.values())
    mean_load = sum(probs[prog] * loads.get(prog, 0.0) for prog in probs)
    return change * mean_load


def capacity_table(scn: Scenario) -> list[dict[str, Any]]:
    """One row per station on the main flow: mean time per unit (s) and capacity (units/h)."""
    product = scn.product
    mix = variant_mix(product) if product is not None else {}
    rows = []
    for _, _, cfg in scn.nodes():
        kind = cfg.kind
        if kind in _OFF_FLOW:
            continue
        servers = cfg.servers if isinstance(cfg, EquipmentConfig) else 1
        per_unit: float
        if kind == "placer":
            step = product.step_of(cfg.name) if product is not None else None
            if step is not None and product is not None:
                qty = sum(p * sum(q for _, q in product.items(step.operation, v)) for v, p in mix.items())
            else:
                qty = sum(pl.qty for pl in cfg.places)  # type: ignore[attr-defined]
            per_unit = cfg.index.mean + qty * cfg.cycle.mean + _changeover(scn, cfg.name, mix)  # type: ignore[attr-defined]
        elif kind in ("machine", "vision", "tester", "manual", "assembly"):
            per_unit = cfg.process.mean + _changeover(scn, cfg.name, mix)  # type: ignore[attr-defined]
        elif kind == "conveyor":
            per_unit = cfg.pitch_m / cfg.speed_m_per_s  # type: ignore[attr-defined]
        elif kind == "asrs":
            per_unit = cfg.load.mean  # type: ignore[attr-defined]
        elif kind == "pretest":
            if product is None:
                continue
            bom_ppm = {b.part_number: b.supplier_ppm for b in product.bom}
            per_unit = 0.0
            for supply in cfg.supplies:  # type: ignore[attr-defined]
                need = sum(
                    p * sum(q for pn, q in product.items(st.operation, v) if pn == supply.part)
                    for v, p in mix.items()
                    for st in product.plan
                )
                ppm = supply.supplier_ppm if supply.supplier_ppm is not None else bom_ppm.get(supply.part, 0.0)
                bad = ppm / 1e6
                passing = (1.0 - bad) * (1.0 - cfg.false_reject) + bad * cfg.miss  # type: ignore[attr-defined]
                # nothing passes (every unit bad and none missed): no capacity
                per_unit += need * cfg.test.mean / passing if passing > 0 else math.inf  # type: ignore[attr-defined]
        else:
            continue
        avail = _availability(cfg)
        # an availability that underflows to 0 (a mean time to failure of 1e-300 s) means no capacity
        time = per_unit / servers / avail if avail > 0 else math.inf
        rows.append(
            {
                "station": cfg.name,
                "kind": kind,
                "servers": servers,
                "operation_s": per_unit,
                "availability": avail,
                "time_per_unit_s": time,
                "capacity_per_hour": 3600.0 / time if time > 0 else math.inf,
            }
        )
    return rows


def line_capacity(scn: Scenario) -> tuple[float, str]:
    """(units per hour, bottleneck station) of the main flow."""
    rows = capacity_table(scn)
    if not rows:
        return math.nan, ""
    worst = max(rows, key=lambda r: r["time_per_unit_s"])
    return worst["capacity_per_hour"], worst["station"]
