"""Transports: how the controllers' messages travel in a run, as one registered kind each.

A **transport** is what ``factory.run(..., bus=...)``, ``factory run --bus NAME`` and
``run_campaign(..., bus=...)`` take. It is a subclass of :class:`Transport`,
registered by name with :func:`register_transport`, with a typed, defaulted,
validated options model (a :class:`TransportOptions`, the house's
:class:`~factory.config.Config`). It

* opens the run's :class:`~factory.network.bus.Bus` (:meth:`Transport.open`; the
  bus moves the bytes, says where it listens, reports its own KPIs and hands over
  injections and its agent hub: see the hooks of :class:`~factory.network.bus.Bus`);
* declares what it offers, before the run: faults injected from outside
  (:meth:`Transport.accepts_injections`), cell controllers run by agent processes
  (:meth:`Transport.agents`), whether a campaign may use it
  (:meth:`Transport.check_campaign`);
* contributes its command-line options to ``factory run``
  (:meth:`Transport.add_arguments`, :meth:`Transport.from_args`,
  :meth:`Transport.refuse_args`), so the command has no code of its own for any
  transport.

A transport is configuration: immutable, picklable (a campaign ships it to its
workers), reusable for many runs; each run gets a bus of its own. Two are
registered: ``local`` (:class:`LocalTransport`, the simulated plant network only)
and ``zenoh`` (:class:`~factory.network.zenoh_bus.ZenohTransport`, the same timing
with the bytes over Eclipse Zenoh, and agents). A name is shorthand for the
registered transport with its default options:

>>> transport_of("local")
LocalTransport()
>>> transport_of("zenoh").accepts_injections()
False
>>> transport_of("pigeon")
Traceback (most recent call last):
...
ValueError: bus 'pigeon' is not available (expected one of: local, zenoh)

See docs/network.md ("A new transport") for how to add one.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeVar

from pydantic import ValidationError

from ..config import Config

if TYPE_CHECKING:
    from ..sim.simulation import Simulation
    from .bus import Bus
    from .topology import PlantNetwork

__all__ = [
    "TRANSPORTS",
    "AgentHost",
    "AgentRequest",
    "LocalTransport",
    "Transport",
    "TransportError",
    "TransportOptions",
    "register_transport",
    "transport_of",
    "transports",
]


class TransportError(ValueError):
    """Options a transport refuses, or a run it cannot serve: one line.

    ``option`` names the option at fault (a field of the transport's options, e.g.
    ``listen``; None: the run as a whole); the command line shows it as the flag
    that sets it (:meth:`Transport.flag`).
    """

    def __init__(self, message: str, option: str | None = None) -> None:
        self.message = message
        self.option = option
        super().__init__(f"{option}: {message}" if option else message)


class TransportOptions(Config):
    """Options of a transport (the base has none). Subclasses add typed, defaulted fields."""

    doc_title = "transport options"


@dataclass(frozen=True)
class AgentRequest:
    """Cell controllers a transport's run leaves to agent processes (``factory agent``).

    Attributes:
        cells: agent name -> the cell controllers it runs.
        connect_s: wall-clock seconds to wait for the agents to connect.
    """

    cells: Mapping[str, Sequence[str]]
    connect_s: float = 60.0


class AgentChannel(Protocol):
    """One agent's channel (the :class:`~factory.cim.agent.Channel` protocol)."""

    def send(self, data: bytes) -> None: ...

    def recv(self, timeout_s: float) -> bytes | None: ...


class AgentHost(Protocol):
    """What a bus that hosts agents hands the kernel (:meth:`Bus.agent_hub`): a channel
    per agent and their presence (see :class:`~factory.network.agent_channel.AgentHub`)."""

    def channel(self, name: str) -> AgentChannel: ...

    def wait_for(self, names: list[str], timeout_s: float) -> None:
        """Wait until every agent of ``names`` is connected (``TimeoutError`` after ``timeout_s``)."""

    def wait_gone(self, names: list[str], timeout_s: float) -> bool:
        """Wait until every agent of ``names`` is gone; False if some still were after ``timeout_s``."""
        ...

    def close(self) -> None: ...


class Transport:
    """Base of every transport; see the module docstring.

    Subclasses set :attr:`name`, :attr:`description` and :attr:`options_type`,
    implement :meth:`open`, and override what they offer. Construct with an options
    object or with its fields as keywords (``ZenohTransport(listen="tcp/...")``);
    bad values raise :class:`TransportError` naming the option.
    """

    #: The registered name (``--bus NAME``, ``bus="NAME"``).
    name: ClassVar[str] = ""
    #: One line for ``factory run --help``.
    description: ClassVar[str] = ""
    #: The options model.
    options_type: ClassVar[type[TransportOptions]] = TransportOptions
    #: Command-line flag of each option (default: ``--`` and the option with ``-`` for ``_``).
    flags: ClassVar[Mapping[str, str]] = {}

    def __init__(self, options: TransportOptions | None = None, /, **values: Any) -> None:
        if options is None:
            try:
                options = self.options_type(**values)
            except ValidationError as exc:
                err = exc.errors()[0]
                loc = err.get("loc", ())
                option = str(loc[0]) if loc else str((err.get("ctx") or {}).get("key", "")) or None
                raise TransportError(str(err.get("msg", exc)), option) from None
        elif values:
            raise TypeError("give the options either as an options object or as keywords, not both")
        elif not isinstance(options, self.options_type):
            raise TypeError(f"{type(self).__name__} takes {self.options_type.__name__}, got {type(options).__name__}")
        self.options = options

    def __repr__(self) -> str:
        given = ", ".join(f"{k}={v!r}" for k, v in self.options.model_dump(exclude_defaults=True).items())
        return f"{type(self).__name__}({given})"

    def __eq__(self, other: object) -> bool:
        return type(other) is type(self) and other.options == self.options

    def __hash__(self) -> int:
        return hash((type(self), repr(self)))

    # -- the run's bus -------------------------------------------------------
    def open(self, sim: Simulation, network: PlantNetwork, run: str) -> Bus:  # pragma: no cover - abstract
        """The bus of one run on ``sim`` over ``network``; ``run`` is the run's key (bus keys,
        zenoh keys). ``factory.run`` closes it (:meth:`Bus.close`) when the run ends or fails."""
        raise NotImplementedError

    # -- what it offers ------------------------------------------------------
    def accepts_injections(self) -> bool:
        """Whether faults published from outside reach the run: then ``factory.run`` applies
        them at poll instants (:mod:`factory.faults.live`) and hands the bus the taker
        (:meth:`Bus.take_injections`). Default: no."""
        return False

    def agents(self) -> AgentRequest | None:
        """The cell controllers this run leaves to agent processes (the bus then hosts them:
        :meth:`Bus.agent_hub`), or None (default): the kernel runs every controller."""
        return None

    def check_campaign(self) -> None:
        """Raise :class:`TransportError` if replications of a campaign (many runs, at once,
        on workers nobody watches) cannot use this transport as configured. Default: they can."""

    # -- the command line ----------------------------------------------------
    @classmethod
    def flag(cls, option: str | None) -> str:
        """The command-line flag of ``option`` (for messages)."""
        if option is None:
            return ""
        if option.startswith("-"):  # already a flag
            return option
        return cls.flags.get(option, "--" + option.replace("_", "-"))

    @classmethod
    def add_arguments(cls, parser: argparse.ArgumentParser) -> None:
        """Add this transport's options to ``factory run`` (default: none). Every transport's
        options are on the command; give them defaults that :meth:`refuse_args` can tell
        from a given value (None, False, [])."""

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> Transport:
        """The transport ``factory run --bus NAME ...`` asks for (default: the default
        options). Raises :class:`TransportError` (with the flag in the message or as ``option``)."""
        return cls()

    @classmethod
    def refuse_args(cls, args: argparse.Namespace) -> None:
        """Raise :class:`TransportError` if options of this transport were given while
        another one is chosen (default: it has none)."""


#: Registered transports by name (the built-in ``zenoh`` is registered when its module is
#: imported: :func:`transports` makes sure it is).
TRANSPORTS: dict[str, type[Transport]] = {}

T = TypeVar("T", bound=type[Transport])


def register_transport(cls: T) -> T:
    """Class decorator: register a :class:`Transport` subclass under its ``name``."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    if cls.name in TRANSPORTS and TRANSPORTS[cls.name] is not cls:
        raise ValueError(f"transport {cls.name!r} is already registered ({TRANSPORTS[cls.name].__name__})")
    TRANSPORTS[cls.name] = cls
    return cls


def transports() -> dict[str, type[Transport]]:
    """:data:`TRANSPORTS`, with the built-in ones registered (``zenoh``'s module is imported
    only when a transport is looked up by name or listed: ``import factory`` does not pay for it)."""
    from . import zenoh_bus  # noqa: F401  (registers "zenoh")

    return TRANSPORTS


def transport_of(bus: Transport | str) -> Transport:
    """``bus`` itself, or the registered transport of that name with its default options.

    Raises:
        ValueError: no transport of that name.
    """
    if isinstance(bus, Transport):
        return bus
    cls = transports().get(bus) if isinstance(bus, str) else None
    if cls is None:
        raise ValueError(f"bus {bus!r} is not available (expected one of: {', '.join(transports())})")
    return cls()


@register_transport
class LocalTransport(Transport):
    """The simulated plant network only: a :class:`~factory.network.bus.LocalBus` (no options)."""

    name = "local"
    description = "the simulated plant network"

    def open(self, sim: Simulation, network: PlantNetwork, run: str) -> Bus:
        from .bus import LocalBus

        return LocalBus(sim, network, run=run)
