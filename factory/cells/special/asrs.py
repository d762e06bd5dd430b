"""The AS/RS: bar-coded pallets, each carrying one order, released on command.

An automated storage and retrieval system holds ``pallets`` bar-coded pallets
and the base parts of the product (a circuit board). Its controller asks it to
release a pallet for a work order (:meth:`Asrs.release`); the AS/RS retrieves a
free pallet and loads the base part onto it (``load`` seconds) — the unit that
then travels the line, with the work order, order, variant and pallet in its
attributes. When the unit leaves the system (shipped or scrapped) its pallet
comes back after ``return_time`` seconds. Releases wait for a free pallet
(the AS/RS is starved meanwhile), so the pallets bound the work in process.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Generator
from typing import Any, Literal

import simpy
from pydantic import Field

from ...config import Dist, Name, Seconds, Units
from ...sim.part import Part
from ...sim.simulation import Simulation
from ...sim.states import State
from ..core.node import BuildContext, DowntimeConfig, EquipmentNode, register_node_kind
from ..core.routing import Route
from ..core.server import Server
from ..feeding.components import Feeder, FeederConfig

__all__ = ["Asrs", "AsrsConfig"]


class AsrsConfig(DowntimeConfig):
    """An AS/RS releasing bar-coded pallets (`kind = "asrs"`); it needs a controller."""

    doc_title = "asrs"

    kind: Literal["asrs"] = "asrs"
    part: Name = Field("board", description="Type of the base part loaded on each pallet.")
    pallets: Units = Field(description="Bar-coded pallets in circulation.")
    load: Dist = Field(description="Time to retrieve a pallet and load the base part, seconds.")
    return_time: Seconds = Field(60.0, description="Time for an empty pallet to come back, seconds.")
    base: FeederConfig | None = Field(
        None, description="The stock of base parts, counted by lot (see *feeder*); none = not tracked."
    )
    to: Route = Field(description="Where loaded pallets go.")

    def creates(self) -> set[str]:
        return {self.part}

    def takes_parts(self) -> bool:
        return False

    def needs_route(self) -> bool:
        return True

    def needs_controller(self) -> bool:
        return True


@register_node_kind
class Asrs(EquipmentNode):
    """See the module docstring."""

    kind = "asrs"
    config_type = AsrsConfig
    config: AsrsConfig

    def __init__(self, sim: Simulation, config: AsrsConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx, n_servers=1)
        self.free_pallets: deque[str] = deque(f"P{i:03d}" for i in range(1, config.pallets + 1))
        self.requests: deque[dict[str, Any]] = deque()
        self._request_ev: simpy.Event | None = None
        self._pallet_ev: simpy.Event | None = None
        self._load = config.load.sampler(sim.stream(f"{self.path}/load"))
        self.feeders = {config.base.part: Feeder(sim, self, config.base)} if config.base is not None else {}
        #: (part number, lot, units, defective) of the base part of the last unit, for its controller.
        self.last_consumed = {0: []}
        sim.recorder.leave_hooks.append(self._left)

    def release(self, attrs: dict[str, Any]) -> None:
        """Release a pallet carrying a unit with ``attrs`` (work order, order, variant, ...)."""
        self.requests.append(dict(attrs))
        if self._request_ev is not None:
            ev, self._request_ev = self._request_ev, None
            ev.succeed()

    def _wait_request(self) -> simpy.Event:
        ev = self.sim.event()
        if self.requests:
            ev.succeed()
        else:
            self._request_ev = ev
        return ev

    def _wait_pallet(self) -> simpy.Event:
        ev = self.sim.event()
        if self.free_pallets:
            ev.succeed()
        else:
            self._pallet_ev = ev
        return ev

    def _left(self, part: Part, fate: str) -> None:
        attrs = part.attrs
        if attrs is None or attrs.get("asrs") != self.name or fate == "consume":
            return
        pallet = str(attrs["pallet"])
        timer = self.sim.timeout(self.config.return_time)
        timer.callbacks.append(lambda _: self._returned(pallet))

    def _returned(self, pallet: str) -> None:
        self.free_pallets.append(pallet)
        self.sim.recorder.log("pallet-back", self.path, -1, pallet)
        if self._pallet_ev is not None:
            ev, self._pallet_ev = self._pallet_ev, None
            ev.succeed()

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        rec = self.sim.recorder
        assert self.router is not None
        while True:
            if not self.requests:
                yield from server.wait_for(self._wait_request, lambda _: None, State.STARVED)
                continue
            if not self.free_pallets:
                yield from server.wait_for(self._wait_pallet, lambda _: None, State.STARVED)
                continue
            if self.config.base is not None:
                base = self.feeders[self.config.base.part]
                if base.level == 0:
                    yield from server.wait_for(base.available, lambda _: None, State.STARVED)
                    continue
            attrs = self.requests.popleft()
            part = rec.new_part(self.config.part, self.path)
            part.attrs = {**attrs, "asrs": self.name, "pallet": self.free_pallets.popleft()}
            server.part = part
            consumed = self.last_consumed[0] = []
            if self.config.base is not None:
                (lot, n, bad), *_ = self.feeders[self.config.base.part].take(1)
                rec.component(self.config.base.part, lot, n, bad, "placed", part.id, self.path)
                part.add_defects(bad)
                part.opportunities += 1
                consumed.append((self.config.base.part, lot, n, bad))
            yield from server.work(part, self._load())
            if self.controller is not None:
                self.controller.completed(self, server, part, True)
            yield from server.deliver(part, self.router(part))
            self.n_out += 1
            server.part = None

    def raw_stats(self) -> dict[str, Any]:
        row = super().raw_stats()
        row["pallets_free"] = len(self.free_pallets)
        row["releases_waiting"] = len(self.requests)
        return row
