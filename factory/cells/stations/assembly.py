"""Assembly by bill of materials (kitting): several inputs become one part.

An assembly station keeps one input lane per component type (each of capacity
``buffer``). A server waits until a whole kit of the ``bom`` is there, takes
it, and works for ``process`` seconds. The kit's *base* part (the first BOM
entry unless ``base`` says otherwise; its quantity must be 1) carries on as the
assembly, with its type changed to ``output``; the other parts are *consumed*
into it (they leave the system as ``consume``, listed in its ``components``).
"""

from __future__ import annotations

from collections.abc import Generator
from typing import Any, Literal, cast

import simpy
from pydantic import Field, model_validator

from ...config import Dist, Name, Units, config_error
from ...sim.part import Part
from ...sim.simulation import Simulation
from ...sim.states import State
from ..core.control import begin_operation
from ..core.node import BuildContext, EquipmentConfig, EquipmentNode, register_node_kind
from ..core.queues import TypedQueue
from ..core.server import Server

__all__ = ["Assembly", "AssemblyConfig", "consume_into"]


class AssemblyConfig(EquipmentConfig):
    """An assembly station (`kind = "assembly"`)."""

    doc_title = "assembly"

    kind: Literal["assembly"] = "assembly"
    bom: dict[Name, Units] = Field(
        description="Bill of materials: part type = quantity per assembly. `buffer` is per type."
    )
    base: Name | None = Field(None, description="Part type that carries the assembly (default: the first BOM entry).")
    output: Name | None = Field(None, description="Type of the finished assembly (default: the base type).")
    process: Dist = Field(description="Assembly time per unit, seconds (distribution).")

    @model_validator(mode="after")
    def _base(self) -> AssemblyConfig:
        if not self.bom:
            raise config_error("empty bill of materials (expected at least one part type)", sub="bom")
        base = self.base_type
        if base not in self.bom:
            raise config_error(f"{base!r} is not in the bill of materials (expected one of its types)", sub="base")
        if self.bom[base] != 1:
            where = "base" if self.base is not None else f"bom.{base}"
            raise config_error(
                f"the base part {base!r} has quantity {self.bom[base]} (expected 1: the base carries the assembly)",
                sub=where,
            )
        return self

    def accepted_types(self) -> set[str] | None:
        return set(self.bom)

    def output_types(self, arriving: set[str]) -> set[str]:
        return {self.output_type}

    @property
    def base_type(self) -> str:
        return self.base if self.base is not None else next(iter(self.bom))

    @property
    def output_type(self) -> str:
        return self.output if self.output is not None else self.base_type


def consume_into(node: EquipmentNode, base: Part, component: Part) -> None:
    """Record ``component`` as consumed into ``base``."""
    if base.components is None:
        base.components = []
    base.components.append(component)
    node.sim.recorder.leave(component, "consume", node.path, str(base.id))


@register_node_kind
class Assembly(EquipmentNode):
    """See the module docstring."""

    kind = "assembly"
    config_type = AssemblyConfig
    config: AssemblyConfig

    def __init__(self, sim: Simulation, config: AssemblyConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self.lanes = TypedQueue(sim, self.path, config.bom, config.queue_capacity)
        self.inlet = self.lanes
        self._needs = tuple(config.bom.items())
        self._process = config.process.sampler(sim.stream(f"{self.path}/process"))
        self.n_consumed = 0

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        lanes = self.lanes
        needs = self._needs
        base_type = self.config.base_type
        output = self.config.output_type
        log = self.sim.recorder.log
        while True:
            got = yield from server.wait_for(lambda: lanes.get_kit(needs), lanes.cancel_kit, State.STARVED)
            kit = cast(list[Part], got.value)
            base = next(p for p in kit if p.type == base_type)
            server.part = base
            if self.controller is not None:
                yield from begin_operation(self, server, base)
            log("start", server.path, base.id, "")
            for p in kit:
                if p is not base:
                    consume_into(self, base, p)
                    self.n_consumed += 1
            ok = yield from server.work(base, self._process())
            if self.controller is not None:
                self.controller.completed(self, server, base, ok)
            if ok:
                base.type = output
                self.apply_quality(base)
                assert self.router is not None
                yield from server.deliver(base, self.router(base))
                self.n_out += 1
            server.part = None
