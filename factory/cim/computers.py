"""Computers of the control system: simulated entities with a role, a host and failures.

Each computer is declared in ``[[computers]]`` with a ``kind`` (its role), the
network ``area`` it sits in (none: on the backbone) and the devices it
``controls`` through the cell's local I/O. It attaches to the bus at its host
``cim/<name>`` and talks to other computers only through it. A computer may
**crash** (``crashes = { ttf = ..., ttr = ... }``): while it is down it hears
nothing (messages to it are lost, so senders retry and give up), and the devices
it controls stop (booked as down, failure mode ``controller:<name>``). When it
is back it sends its unacknowledged commands again and tells its *peers* (the
computers it refers to in its configuration and the ones that refer to it) with
a ``status-report`` of state ``restarted``; each peer then sends again the
commands it had given up on for it and the reports it sent while it was down
(:class:`~factory.network.endpoint.Endpoint`). So a crash delays the work, it
does not lose it.

New roles register with :func:`register_computer_kind`; the scenario schema picks
them up.
"""

from __future__ import annotations

from collections.abc import Generator, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import simpy
from pydantic import Field

from ..cells.core.control import DeviceController
from ..cells.core.node import EquipmentNode, Node
from ..config import Config, Dist, Name, PositiveSeconds, SmallCount
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from ..network.bus import Bus, Delivery
from ..network.endpoint import Endpoint
from ..network.messages import Message, StatusReport
from ..network.topology import PlantNetwork
from ..sim.simulation import Simulation
from .io import DeviceIo
from .machine_files import MachineFiles
from .product import Product

__all__ = [
    "COMPUTER_KINDS",
    "CimContext",
    "Computer",
    "ComputerConfig",
    "ComputerCrash",
    "CrashConfig",
    "register_computer_kind",
]


class CrashConfig(Config):
    """How often a computer crashes and how long it takes to bring it back."""

    doc_title = "crashes"

    ttf: Dist = Field(description="Time between crashes, seconds (distribution).")
    ttr: Dist = Field(description="Time to restart, seconds (distribution).")


class ComputerConfig(Config):
    """Fields every computer has."""

    name: Name = Field(description="Unique name; the computer's path is `cim/<name>`.")
    kind: str = Field("", description="The computer's role (each kind's table fixes it).")
    area: Name | None = Field(
        None, description="Network area it is attached to (`[network.areas.<name>]`); none = backbone."
    )
    controls: list[Name] = Field(default_factory=list, description="Devices (stations) it commands through local I/O.")
    model: str = Field("", description="The machine, for the record (`HP A400`, `Stratus XA2000`, ...).")
    crashes: CrashConfig | None = Field(None, description="Crashes and restarts (see *crashes*).")
    ack_timeout: PositiveSeconds = Field(
        0.5, description="Time to wait for an acknowledgement before a retry, seconds."
    )
    retries: SmallCount = Field(3, description="Retries of an unacknowledged command before giving up.")

    def references(self) -> list[tuple[tuple[str | int, ...], str, str]]:
        """(key path, ``device``/``computer``/``area``, name) this table refers to."""
        refs: list[tuple[tuple[str | int, ...], str, str]] = [
            (("controls", i), "device", d) for i, d in enumerate(self.controls)
        ]
        if self.area is not None:
            refs.append((("area",), "area", self.area))
        return refs

    def computer_refs(self) -> list[str]:
        """Names of the computers this configuration refers to."""
        return [name for _, kind, name in self.references() if kind == "computer"]

    def programs_needed(self, arriving: Mapping[str, set[str]]) -> list[tuple[str, str, tuple[str | int, ...]]]:
        """(device, part type, key path of the reason) for each program the machine files must have,
        given the part types that can reach each node."""
        return []


@dataclass
class CimContext:
    """What computers get when the model is built."""

    bus: Bus
    network: PlantNetwork
    nodes: Mapping[str, Node]
    machine_files: MachineFiles
    product: Product | None = None
    computers: dict[str, Computer] = field(default_factory=dict)


class Computer(DeviceController):
    """Base of all computers; subclasses set ``kind`` and ``config_type`` and handle messages."""

    kind: ClassVar[str] = ""
    config_type: ClassVar[type[ComputerConfig]] = ComputerConfig

    def __init__(self, sim: Simulation, config: ComputerConfig, ctx: CimContext) -> None:
        self.sim = sim
        self.config = config
        self.ctx = ctx
        self.name = config.name
        self.path = f"cim/{config.name}"
        self.up = True
        self.n_crashes = 0
        self.down_s = 0.0
        self.down_since: float | None = None
        sim.register(self.path, self)
        ctx.network.add_host(self.path, config.area)
        self.endpoint = Endpoint(
            ctx.bus, self.path, self._deliver, host=self.path, ack_timeout_s=config.ack_timeout, retries=config.retries
        )
        self.devices = self._claim_devices(ctx)
        #: The local I/O to its devices (an agent's computer gets one that asks the kernel).
        self.io = DeviceIo(self.devices)
        ctx.computers[config.name] = self

    def _claim_devices(self, ctx: CimContext) -> list[EquipmentNode]:
        """Become the controller of the devices in ``controls`` (in that order)."""
        devices: list[EquipmentNode] = []
        for name in self.config.controls:
            device = ctx.nodes[name]
            if not isinstance(device, EquipmentNode):
                raise ValueError(f"{self.path}: {name!r} is not a device with servers")
            if device.controller is not None:
                raise ValueError(f"{self.path}: {name!r} is already controlled")
            device.controller = self
            devices.append(device)
        return devices

    # -- messages ------------------------------------------------------------
    def send(self, dest: str, message: Message) -> simpy.Event:
        """Send ``message`` to computer ``dest`` (a name) over the bus."""
        return self.endpoint.send(f"cim/{dest}", message)

    @property
    def product(self) -> Product:
        """The product data (shop-floor control's BOM, process plan, machine files)."""
        if self.ctx.product is None:
            raise ValueError(f"{self.path}: this computer needs a [product] in the scenario")
        return self.ctx.product

    def _deliver(self, delivery: Delivery) -> None:
        if self.up:
            msg = delivery.message
            if isinstance(msg, StatusReport) and msg.state == "restarted":
                since = msg.since_s if msg.since_s is not None else msg.t_s
                self.endpoint.resend(msg.source, since)
            self.on_message(delivery)

    def peers(self) -> list[str]:
        """Computers it refers to or that refer to it (names, sorted): the ones it tells
        when it is back from a crash."""
        mine = set(self.config.computer_refs())
        theirs = {c.name for c in self.ctx.computers.values() if self.name in c.config.computer_refs()}
        return sorted((mine | theirs) - {self.name})

    def on_message(self, delivery: Delivery) -> None:
        """A message for this computer arrived (only while it is up)."""

    # -- life cycle ----------------------------------------------------------
    def start(self) -> None:
        """Start the computer's processes (crashes)."""
        if self.config.crashes is not None:
            self.sim.process(self._crashes(self.config.crashes))

    def _crashes(self, cfg: CrashConfig) -> Generator[simpy.Event, Any, None]:
        ttf = cfg.ttf.sampler(self.sim.stream(f"{self.path}/crashes/ttf"))
        ttr = cfg.ttr.sampler(self.sim.stream(f"{self.path}/crashes/ttr"))
        while True:
            yield self.sim.timeout(ttf())
            self.crash()
            yield self.sim.timeout(ttr())
            self.restart()

    def crash(self) -> None:
        """The computer goes down: it hears nothing and its devices stop."""
        if not self.up:
            return
        self.up = False
        self.endpoint.alive = False
        self.n_crashes += 1
        self.down_since = self.sim.now
        self.sim.recorder.log("crash", self.path)
        self.io.stop(f"controller:{self.name}")

    def restart(self) -> None:
        """The computer is back (its state kept on disk survives)."""
        if self.up:
            return
        self.up = True
        self.endpoint.alive = True
        self.sim.recorder.log("restart", self.path)
        since = self.down_since if self.down_since is not None else self.sim.now
        self.down_since = None
        self.down_s += self.sim.now - since
        self.io.resume(f"controller:{self.name}")
        self.endpoint.resume()
        announce = StatusReport(source=self.path, state="restarted", t_s=self.sim.now, since_s=since)
        for peer in self.peers():
            self.send(peer, announce)
        self.on_restart(since)

    def fault_refusal(self) -> str | None:
        """Why faults from outside (a ``computer-crash``) may not hit it now (None: they may)."""
        return None

    def on_restart(self, down_since: float) -> None:
        """Hook: the computer is back after being down since ``down_since`` (seconds)."""

    # -- results (collected by factory.run into the result tables) ------------
    def order_rows(self) -> list[dict[str, Any]]:
        """Hook: the rows of the orders table (orders.csv, docs/results.md) of the customer
        orders this computer keeps; none by default (the shop-floor computer keeps them)."""
        return []

    def database_file(self) -> str | None:
        """Hook: the file of the database this computer keeps, committed and closed (call it
        once, after the run; factory.run saves it as mes.sqlite); None by default (the MES
        keeps one)."""
        return None

    def stats(self) -> dict[str, Any]:
        """A row of the computers table."""
        return {
            "computer": self.name,
            "path": self.path,
            "kind": self.kind,
            "model": self.config.model,
            "area": self.config.area or "backbone",
            "devices": len(self.devices),
            "crashes": self.n_crashes,
            "down_s": self.down_s,
            "retries": self.endpoint.n_retries,
            "given_up": self.endpoint.n_given_up,
            "undelivered": self.endpoint.given_up,
            "resent": self.endpoint.n_resent,
            "duplicates": self.endpoint.n_duplicates,
        }


C = TypeVar("C", bound=type[Computer])

#: Registered computer kinds.
COMPUTER_KINDS: dict[str, type[Computer]] = {}


def register_computer_kind(cls: C) -> C:
    """Class decorator: make ``cls`` available to scenarios as ``kind = cls.kind``."""
    if not cls.kind:
        raise ValueError(f"{cls.__name__} has no kind")
    if cls.kind in COMPUTER_KINDS and COMPUTER_KINDS[cls.kind] is not cls:
        raise ValueError(f"computer kind {cls.kind!r} is already registered")
    COMPUTER_KINDS[cls.kind] = cls
    return cls


@register_fault_kind
class ComputerCrash(FaultKind):
    """A computer (a controller, the MES, ...) crashes and restarts after ``duration``: it
    hears nothing while down and the devices it controls stop (see :meth:`Computer.crash`)."""

    name = "computer-crash"
    description = "The computer is down for `duration`; its devices stop; peers resend when it is back."
    target = "computer"

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, Computer) and entity.fault_refusal() is None

    def refusal(self, entity: Any) -> str | None:
        return entity.fault_refusal() if isinstance(entity, Computer) else None

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        entity.crash()
        done = ctx.sim.timeout(duration_s)
        done.callbacks.append(lambda _: entity.restart())
        return Injected(done, (entity.path, *(d.path for d in entity.devices)))
