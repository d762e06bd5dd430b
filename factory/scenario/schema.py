"""The scenario schema, composed from the components' own configurations.

The node sections (``[[sources]]``, ``[[stations]]``, ``[[sinks]]``) accept
every kind registered in :data:`factory.cells.NODE_KINDS`, chosen by ``kind``
(default ``source``, ``machine`` and ``sink``), and ``[[computers]]`` every kind
in :data:`factory.cim.computers.COMPUTER_KINDS`. The registries stay open: a kind
registered at any time is accepted by the next load. The schema is built again
only when the registries changed (it is cached by their contents). The validated
document becomes a frozen :class:`Scenario`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, Discriminator, Field, Tag, create_model, field_validator

from ..cells.core.downtime import CalendarConfig, CrewConfig
from ..cells.core.node import NODE_KINDS, Node, NodeConfig
from ..cells.stations.manual import OperatorPoolConfig
from ..cim.computers import COMPUTER_KINDS, Computer, ComputerConfig
from ..cim.machine_files import ProgramConfig
from ..cim.product import Product
from ..config import Config, Name, PositiveSeconds, Seconds, Seed, config_error
from ..faults.spec import FaultSpec
from ..network.topology import NetworkConfig
from ..provenance import Input, inputs_sha256
from . import kinds  # noqa: F401  (registers every built-in kind: the schema knows them all)
from .economics import EconomicsConfig
from .expand import Origin
from .locate import Path
from .product import ProductConfig
from .urpp import UrppScenarioConfig

__all__ = [
    "DEFAULT_KINDS",
    "ResultsConfig",
    "Scenario",
    "ScenarioMeta",
    "registry_key",
    "scenario_model",
]

#: Kind of a node table that does not say ``kind``.
DEFAULT_KINDS = {"sources": "source", "stations": "machine", "sinks": "sink"}


class ScenarioMeta(Config):
    """The `[scenario]` table."""

    doc_title = "scenario"

    name: str = Field(description="Name of the scenario (in results and reports).")
    description: str = Field("", description="Free text.")
    until: PositiveSeconds = Field(description="Default horizon, seconds (`--until` overrides).")
    warmup: Seconds = Field(0.0, description="Statistics are reset at this time, seconds.")
    seed: Seed = Field(0, description="Default root seed (`--seed` overrides).")

    @field_validator("name")
    @classmethod
    def _nonempty(cls, v: str) -> str:
        if not v.strip():
            raise config_error("empty name (expected a non-empty string)")
        return v


class ResultsConfig(Config):
    """The `[results]` table: what a run records."""

    doc_title = "results"

    interval: PositiveSeconds | None = Field(
        None,
        description="Time-series interval, seconds (default 1h; until/24 under a day, until/1000 over 1000 h).",
    )
    events: Literal["none", "summary", "full"] = Field(
        "summary",
        description="Events kept in the results (`--events` overrides); the digest always covers all.",
    )


def _kind_of(default: str) -> Any:
    def pick(value: Any) -> Any:
        if isinstance(value, dict):
            kind = value.get("kind", default)
            return kind if isinstance(kind, str) else repr(kind)
        return value.kind if isinstance(value, NodeConfig | ComputerConfig) else default

    return pick


def _section_type(section: str, nodes: tuple[tuple[str, str, type[Node]], ...]) -> Any:
    members = tuple(Annotated[cls.config_type, Tag(kind)] for s, kind, cls in nodes if s == section)
    return Annotated[Union[members], Discriminator(_kind_of(DEFAULT_KINDS[section]))]  # noqa: UP007


def scenario_model() -> type[BaseModel]:
    """The pydantic model of a whole (expanded) scenario document, with every kind registered now.

    Built once per state of the registries: a load after a new :func:`~factory.cells.register_node_kind`
    or :func:`~factory.cim.computers.register_computer_kind` builds it again, other loads reuse it.
    """
    return _model_for(registry_key())


RegistryKey = tuple[tuple[tuple[str, str, type[Node]], ...], tuple[tuple[str, type[Computer]], ...]]


def registry_key() -> RegistryKey:
    """The registries' contents the schema depends on: (section, kind, class) of every node kind
    and (kind, class) of every computer kind, sorted."""
    nodes = tuple(sorted(((s, k, c) for (s, k), c in NODE_KINDS.items()), key=lambda t: (t[0], t[1])))
    computers = tuple(sorted(COMPUTER_KINDS.items(), key=lambda t: t[0]))
    return nodes, computers


@lru_cache(maxsize=4)
def _model_for(key: RegistryKey) -> type[BaseModel]:
    """The scenario model for the registries' contents ``key`` (see :func:`registry_key`)."""
    nodes, computers = key
    fields: dict[str, Any] = {
        "scenario": (ScenarioMeta, ...),
        "results": (ResultsConfig, Field(default_factory=ResultsConfig)),
        "crews": (dict[Name, CrewConfig], Field(default_factory=dict)),
        "calendars": (dict[Name, CalendarConfig], Field(default_factory=dict)),
        "operators": (dict[Name, OperatorPoolConfig], Field(default_factory=dict)),
    }
    for section in ("sources", "stations", "sinks"):
        fields[section] = (list[_section_type(section, nodes)], Field(default_factory=list))  # type: ignore[misc]
    fields["network"] = (NetworkConfig, Field(default_factory=NetworkConfig))
    fields["computers"] = (list[_computer_type(computers)], Field(default_factory=list))  # type: ignore[misc]
    fields["programs"] = (list[ProgramConfig], Field(default_factory=list))
    fields["product"] = (ProductConfig | None, Field(None))
    fields["faults"] = (list[FaultSpec], Field(default_factory=list))
    fields["economics"] = (EconomicsConfig | None, Field(None))
    fields["urpp"] = (UrppScenarioConfig | None, Field(None))
    return create_model("ScenarioDocument", __base__=Config, **fields)


def _computer_type(computers: tuple[tuple[str, type[Computer]], ...]) -> Any:
    members = tuple(Annotated[cls.config_type, Tag(kind)] for kind, cls in computers)
    return Annotated[Union[members], Discriminator(_kind_of(""))]  # noqa: UP007


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: its tables, and where it came from.

    Attributes:
        meta: the `[scenario]` table.
        results: the `[results]` table.
        sources, stations, sinks: node configurations, in file order (repeats expanded).
        crews, calendars, operators: shared resources by name.
        network: the plant network (`[network]`).
        computers: the control system's computers (`[[computers]]`), in file order.
        programs: the machine files (`[[programs]]`, and those of the product).
        product: the product data (`[product]`), loaded from its files.
        faults: the fault schedule (`[[faults]]`), in file order.
        economics: the `[economics]` table, if any.
        urpp: the `[urpp]` table (a URPP as the robots' control computer), if any.
        path: the file it was loaded from (``"<memory>"`` if none).
        sha256: sha256 of the file's bytes (of the canonical text for in-memory scenarios).
        inputs: every other file the scenario read (its product data files), sorted by
            path: path relative to the scenario's folder and sha256 of the bytes parsed
            (:class:`factory.provenance.Input`); none for a scenario that points at no file.
        inputs_sha256: sha256 over them all (:func:`factory.provenance.inputs_sha256`).
        document: the expanded, validated document (plain data).
    """

    meta: ScenarioMeta
    results: ResultsConfig
    sources: tuple[NodeConfig, ...]
    stations: tuple[NodeConfig, ...]
    sinks: tuple[NodeConfig, ...]
    crews: dict[str, CrewConfig]
    calendars: dict[str, CalendarConfig]
    operators: dict[str, OperatorPoolConfig]
    network: NetworkConfig = field(default_factory=NetworkConfig)
    computers: tuple[ComputerConfig, ...] = ()
    programs: tuple[ProgramConfig, ...] = ()
    product: Product | None = None
    faults: tuple[FaultSpec, ...] = ()
    economics: EconomicsConfig | None = None
    urpp: UrppScenarioConfig | None = None
    path: str = "<memory>"
    sha256: str = ""
    inputs: tuple[Input, ...] = ()
    document: dict[str, Any] = field(default_factory=dict, repr=False, compare=False)
    origins: dict[tuple[str, int], Origin] = field(default_factory=dict, repr=False, compare=False)
    positions: dict[Path, int] = field(default_factory=dict, repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.meta.name

    @property
    def inputs_sha256(self) -> str:
        """sha256 over :attr:`inputs` (``path\\0sha256\\n`` lines sorted by path)."""
        return inputs_sha256(self.inputs)

    @property
    def has_control_system(self) -> bool:
        """Whether the scenario declares computers (and so a bus and a network)."""
        return bool(self.computers)

    def nodes(self) -> list[tuple[str, int, NodeConfig]]:
        """Every node configuration as (section, index, config), in build order."""
        out: list[tuple[str, int, NodeConfig]] = []
        for section in ("sources", "stations", "sinks"):
            for i, cfg in enumerate(getattr(self, section)):
                out.append((section, i, cfg))
        return out
