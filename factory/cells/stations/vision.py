"""Vision stations: inspection with recognition, miss and false-alarm probabilities.

Each part is inspected for ``process`` seconds. It is *recognised* with
probability ``recognition``; an unrecognised part is rejected. A recognised
defective part is detected (rejected) with probability ``1 - miss`` and escapes
otherwise; a good part is rejected by a false alarm with probability
``false_reject``. Rejected parts go to ``reject_to`` (rework, a manual station)
or, without it, are scrapped. Counts by outcome are in the station's row.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from typing import Any, Literal

import simpy
from pydantic import Field

from ...config import Dist, Name, Probability
from ...sim.simulation import Simulation
from ..core.control import begin_operation
from ..core.node import BuildContext, EquipmentConfig, EquipmentNode, Node, register_node_kind
from ..core.queues import Queue
from ..core.routing import RouteSpec
from ..core.server import Server

__all__ = ["Tester", "TesterConfig", "Vision", "VisionConfig"]


class VisionConfig(EquipmentConfig):
    """A machine-vision station (`kind = "vision"`)."""

    doc_title = "vision"

    kind: Literal["vision"] = "vision"
    process: Dist = Field(description="Inspection time per part, seconds (distribution).")
    recognition: Probability = Field(1.0, description="Probability that a part is recognised.")
    miss: Probability = Field(0.0, description="Probability that a defective part is not detected.")
    false_reject: Probability = Field(0.0, description="Probability that a good part is rejected.")
    reject_to: Name | None = Field(None, description="Where rejected parts go; omitted = scrapped.")

    def route_specs(self) -> dict[str, RouteSpec]:
        out = super().route_specs()
        if self.reject_to is not None:
            out["reject_to"] = RouteSpec("fixed", (self.reject_to,))
        return out


@register_node_kind
class Vision(EquipmentNode):
    """See the module docstring."""

    kind = "vision"
    config_type = VisionConfig
    config: VisionConfig

    def __init__(self, sim: Simulation, config: VisionConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self.queue = Queue(sim, self.path, config.queue_capacity)
        self.inlet = self.queue
        self._process = config.process.sampler(sim.stream(f"{self.path}/process"))
        self._rng = sim.stream(f"{self.path}/inspection")
        self._reject: Node | None = None
        self.outcomes = {
            "passed": 0,
            "unrecognised": 0,
            "detected": 0,
            "escaped": 0,
            "false_reject": 0,
        }

    def connect(self, nodes: Mapping[str, Node]) -> None:
        super().connect(nodes)
        if self.config.reject_to is not None:
            self._reject = nodes[self.config.reject_to]

    def _judge(self, defective: bool) -> str:
        cfg = self.config
        u = self._rng.random()
        if u >= cfg.recognition:
            return "unrecognised"
        v = self._rng.random()
        if defective:
            return "escaped" if v < cfg.miss else "detected"
        return "false_reject" if v < cfg.false_reject else "passed"

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        log = self.sim.recorder.log
        while True:
            part = yield from server.acquire(self.queue)
            server.part = part
            if self.controller is not None:
                yield from begin_operation(self, server, part)
            log("start", server.path, part.id, "")
            ok = yield from server.work(part, self._process())
            if not ok:
                if self.controller is not None:
                    self.controller.completed(self, server, part, False)
                server.part = None
                continue
            outcome = self._judge(part.defective)
            kept = outcome in ("passed", "escaped") or self._reject is not None
            if self.controller is not None and kept:
                self.controller.completed(self, server, part, True)
            self.outcomes[outcome] += 1
            log("inspect", server.path, part.id, outcome)
            if self.controller is not None:
                self.controller.inspected(self, part, outcome)
            if outcome in ("passed", "escaped"):
                assert self.router is not None
                yield from server.deliver(part, self.router(part))
                self.n_out += 1
            elif self._reject is not None:
                yield from server.deliver(part, self._reject)
                self.n_out += 1
            else:
                self.scrap(part, f"rejected:{outcome}")
                if self.controller is not None:
                    self.controller.completed(self, server, part, False)
            server.part = None

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        for k, v in self.outcomes.items():
            row[f"inspect_{k}"] = v
        return row

    def reset(self, now: float) -> None:
        super().reset(now)
        self.outcomes = dict.fromkeys(self.outcomes, 0)


class TesterConfig(VisionConfig):
    """A test station (`kind = "tester"`): a functional or programming step judged like an
    inspection — every unit is identified from its pallet (``recognition = 1``)."""

    doc_title = "tester"

    kind: Literal["tester"] = "tester"  # type: ignore[assignment]


@register_node_kind
class Tester(Vision):
    """See :class:`TesterConfig`."""

    kind = "tester"
    config_type = TesterConfig  # type: ignore[assignment]
