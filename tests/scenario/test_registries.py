"""The registries stay open: a station or computer kind registered after a load is accepted by the next one.

The scenario schema is cached by the registries' contents, so loads reuse it while
nothing is registered, and the first load after a registration builds it again.
"""

from __future__ import annotations

from collections.abc import Generator, Iterator
from typing import Any, Literal

import pytest
import simpy
from pydantic import Field

import factory
from factory.cells import (
    NODE_KINDS,
    BuildContext,
    EquipmentConfig,
    EquipmentNode,
    Queue,
    Server,
    begin_operation,
    register_node_kind,
)
from factory.cim import COMPUTER_KINDS, CimContext, Computer, ComputerConfig, register_computer_kind
from factory.config import PositiveSeconds, Units
from factory.scenario import scenario_model
from factory.sim.part import Part
from factory.sim.simulation import Simulation

BASE = """\
[scenario]
name = "base"
until = "1h"
[[sources]]
name = "in"
part = "blank"
interarrival = "2m"
to = "m1"
[[stations]]
name = "m1"
process = "30s"
to = "out"
[[sinks]]
name = "out"
"""

#: Uses a station kind and a computer kind that the package does not have.
NEW_KINDS = """\
[scenario]
name = "open-registries"
until = "1h"
[[sources]]
name = "in"
part = "blank"
interarrival = "2m"
to = "press"
[[stations]]
name = "press"
kind = "stamper"
stroke = "30s"
strokes = 2
to = "out"
[[sinks]]
name = "out"
[[computers]]
name = "counter"
kind = "tally"
controls = ["press"]
every = 3
"""


class StamperConfig(EquipmentConfig):
    """A press that stamps each part ``strokes`` times."""

    kind: Literal["stamper"] = "stamper"
    stroke: PositiveSeconds = Field(description="Time of one stroke, seconds.")
    strokes: Units = Field(1, description="Strokes per part.")


class Stamper(EquipmentNode):
    kind = "stamper"
    config_type = StamperConfig
    config: StamperConfig

    def __init__(self, sim: Simulation, config: StamperConfig, ctx: BuildContext) -> None:
        super().__init__(sim, config, ctx)
        self.queue = Queue(sim, self.path, config.queue_capacity)
        self.inlet = self.queue

    def serve(self, server: Server) -> Generator[simpy.Event, Any, None]:
        router = self.router
        assert router is not None
        while True:
            part = yield from server.acquire(self.queue)
            server.part = part
            if self.controller is not None:
                yield from begin_operation(self, server, part)
            ok = yield from server.work(part, self.config.stroke * self.config.strokes)
            if self.controller is not None:
                self.controller.completed(self, server, part, ok)
            if ok:
                inlet = router(part).inlet
                assert inlet is not None
                yield from server.deliver_to(part, inlet)
                self.n_out += 1
            server.part = None


class TallyConfig(ComputerConfig):
    """A computer that counts the parts its devices finish, in lots of ``every``."""

    kind: Literal["tally"] = "tally"
    every: Units = Field(10, description="Parts in a lot.")


class Tally(Computer):
    kind = "tally"
    config_type = TallyConfig
    config: TallyConfig

    def __init__(self, sim: Simulation, config: TallyConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        self.parts = 0

    def completed(self, device: EquipmentNode, server: Server, part: Part, ok: bool) -> None:
        self.parts += ok

    def stats(self) -> dict[str, Any]:
        return {**super().stats(), "lots": self.parts // self.config.every}


class Registrations:
    """Kinds registered by a test; :meth:`undo` puts the registries back as they were."""

    def __init__(self) -> None:
        self.nodes = dict(NODE_KINDS)
        self.computers = dict(COMPUTER_KINDS)

    def undo(self) -> None:
        NODE_KINDS.clear()
        NODE_KINDS.update(self.nodes)
        COMPUTER_KINDS.clear()
        COMPUTER_KINDS.update(self.computers)


@pytest.fixture
def registrations() -> Iterator[Registrations]:
    reg = Registrations()
    try:
        yield reg
    finally:
        reg.undo()


def test_kinds_registered_after_a_load_are_accepted_by_the_next(registrations: Registrations) -> None:
    factory.loads_scenario(BASE)  # the schema is built
    before = scenario_model()
    assert scenario_model() is before  # and reused while nothing changes
    with pytest.raises(factory.ScenarioError, match=r"stations\[0\]\.kind: got 'stamper' \(expected one of: "):
        factory.loads_scenario(NEW_KINDS)

    register_node_kind(Stamper)
    register_computer_kind(Tally)
    scn = factory.loads_scenario(NEW_KINDS)
    assert scenario_model() is not before
    press, counter = scn.stations[0], scn.computers[0]
    assert isinstance(press, StamperConfig) and (press.stroke, press.strokes) == (30.0, 2)
    assert isinstance(counter, TallyConfig) and counter.every == 3

    res = factory.run(scn, events="none")
    stations = res.stations
    # a part every 2 min from 2 min on, 60 s of stamping each: the 29 that arrive by 58 min are out by 1 h
    assert stations.loc["press", "parts_out"] == 29
    row = res.computers.set_index("computer").loc["counter"]
    assert (row["kind"], row["devices"], row["lots"]) == ("tally", 1, 29 // 3)

    # the new kinds' own configuration types validate their keys
    with pytest.raises(factory.ScenarioError, match=r"stations\[0\]\.strokes: got 0 \(expected a whole number >= 1\)"):
        factory.loads_scenario(NEW_KINDS.replace("strokes = 2", "strokes = 0"))
    with pytest.raises(factory.ScenarioError, match=r"computers\[0\]\.every: got 20000 \(expected a whole number <= "):
        factory.loads_scenario(NEW_KINDS.replace("every = 3", "every = 20000"))

    registrations.undo()
    assert scenario_model() is before  # cached by the registries' contents
    with pytest.raises(factory.ScenarioError, match=r"stations\[0\]\.kind: got 'stamper'"):
        factory.loads_scenario(NEW_KINDS)


def test_a_kind_name_is_registered_once(registrations: Registrations) -> None:
    register_node_kind(Stamper)
    register_node_kind(Stamper)  # the same class again: fine

    class Other(Stamper):
        pass

    with pytest.raises(ValueError, match="already registered"):
        register_node_kind(Other)
