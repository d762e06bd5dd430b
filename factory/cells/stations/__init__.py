"""Plain stations: sources, sinks, buffers and magazines, machines, assembly by bill of
materials, manual stations and rework, vision and test stations, conveyors."""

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
