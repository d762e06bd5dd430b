"""Plain stations: sources, sinks, buffers and magazines, machines, assembly by bill of
materials, manual stations and rework, vision and test stations, conveyors."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..._lazy import lazy_namespace

if TYPE_CHECKING:
    from .assembly import Assembly, AssemblyConfig, consume_into
    from .buffer import Buffer, BufferConfig, Magazine, MagazineConfig
    from .conveyor import Conveyor, ConveyorConfig, ConveyorStop
    from .machine import Machine, MachineConfig
    from .manual import Manual, ManualConfig, OperatorPoolConfig, Rework, ReworkConfig
    from .sink import Sink, SinkConfig
    from .source import ScheduleEntry, Source, SourceConfig
    from .vision import Tester, TesterConfig, Vision, VisionConfig

__all__ = [
    "Assembly",
    "AssemblyConfig",
    "Buffer",
    "BufferConfig",
    "Conveyor",
    "ConveyorConfig",
    "ConveyorStop",
    "Machine",
    "MachineConfig",
    "Magazine",
    "MagazineConfig",
    "Manual",
    "ManualConfig",
    "OperatorPoolConfig",
    "Rework",
    "ReworkConfig",
    "ScheduleEntry",
    "Sink",
    "SinkConfig",
    "Source",
    "SourceConfig",
    "Tester",
    "TesterConfig",
    "Vision",
    "VisionConfig",
    "consume_into",
]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "Assembly": (".assembly", "Assembly"),
    "AssemblyConfig": (".assembly", "AssemblyConfig"),
    "consume_into": (".assembly", "consume_into"),
    "Buffer": (".buffer", "Buffer"),
    "BufferConfig": (".buffer", "BufferConfig"),
    "Magazine": (".buffer", "Magazine"),
    "MagazineConfig": (".buffer", "MagazineConfig"),
    "Conveyor": (".conveyor", "Conveyor"),
    "ConveyorConfig": (".conveyor", "ConveyorConfig"),
    "ConveyorStop": (".conveyor", "ConveyorStop"),
    "Machine": (".machine", "Machine"),
    "MachineConfig": (".machine", "MachineConfig"),
    "Manual": (".manual", "Manual"),
    "ManualConfig": (".manual", "ManualConfig"),
    "OperatorPoolConfig": (".manual", "OperatorPoolConfig"),
    "Rework": (".manual", "Rework"),
    "ReworkConfig": (".manual", "ReworkConfig"),
    "Sink": (".sink", "Sink"),
    "SinkConfig": (".sink", "SinkConfig"),
    "ScheduleEntry": (".source", "ScheduleEntry"),
    "Source": (".source", "Source"),
    "SourceConfig": (".source", "SourceConfig"),
    "Tester": (".vision", "Tester"),
    "TesterConfig": (".vision", "TesterConfig"),
    "Vision": (".vision", "Vision"),
    "VisionConfig": (".vision", "VisionConfig"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())
