"""Material-flow stations on the kernel: sources, sinks, buffers, machines,
conveyors, bowl feeders, magazines, robots, vision and manual stations,
assembly, failures, repair crews, maintenance and shifts.

Each node kind registers itself in :data:`NODE_KINDS` (see
:func:`register_node_kind`); the scenario loader builds its schema from there.
"""

from ..config import Config
from .asrs import Asrs, AsrsConfig
from .assembly import Assembly, AssemblyConfig
from .buffer import Buffer, BufferConfig, Magazine, MagazineConfig
from .control import DeviceController, Recipe, begin_operation
from .conveyor import Conveyor, ConveyorConfig
from .drilling import Drilling, DrillingConfig, InterpolationConfig
from .failures import (
    CalendarConfig,
    CrewConfig,
    FailureModeConfig,
    MaintenanceConfig,
    RepairCrews,
    breakdown,
)
from .feeder import BowlFeeder, BowlFeederConfig, HopperConfig, JamConfig
from .feeders import Feeder, FeederConfig
from .machine import Machine, MachineConfig
from .manual import Manual, ManualConfig, OperatorPoolConfig, Rework, ReworkConfig
from .node import (
    NODE_KINDS,
    BuildContext,
    DowntimeConfig,
    EquipmentConfig,
    EquipmentNode,
    Node,
    NodeConfig,
    kinds_in,
    register_node_kind,
)
from .placer import PlaceConfig, Placer, PlacerConfig
from .pretest import Pretest, PretestConfig
from .queues import Inlet, ModelError, Queue, TypedQueue
from .robot import GripperConfig, PickConfig, Robot, RobotConfig
from .routes import RouteSpec
from .server import Server, Stop
from .sink import Sink, SinkConfig
from .source import ScheduleEntry, Source, SourceConfig
from .vision import Tester, TesterConfig, Vision, VisionConfig

__all__ = [
    "NODE_KINDS",
    "Asrs",
    "AsrsConfig",
    "Assembly",
    "AssemblyConfig",
    "BowlFeeder",
    "BowlFeederConfig",
    "Buffer",
    "BufferConfig",
    "BuildContext",
    "CalendarConfig",
    "Config",
    "Conveyor",
    "ConveyorConfig",
    "CrewConfig",
    "DeviceController",
    "DowntimeConfig",
    "Drilling",
    "DrillingConfig",
    "EquipmentConfig",
    "EquipmentNode",
    "FailureModeConfig",
    "Feeder",
    "FeederConfig",
    "GripperConfig",
    "HopperConfig",
    "Inlet",
    "InterpolationConfig",
    "JamConfig",
    "Machine",
    "MachineConfig",
    "Magazine",
    "MagazineConfig",
    "MaintenanceConfig",
    "Manual",
    "ManualConfig",
    "ModelError",
    "Node",
    "NodeConfig",
    "OperatorPoolConfig",
    "PickConfig",
    "PlaceConfig",
    "Placer",
    "PlacerConfig",
    "Pretest",
    "PretestConfig",
    "Queue",
    "Recipe",
    "RepairCrews",
    "Rework",
    "ReworkConfig",
    "Robot",
    "RobotConfig",
    "RouteSpec",
    "ScheduleEntry",
    "Server",
    "Sink",
    "SinkConfig",
    "Source",
    "SourceConfig",
    "Stop",
    "Tester",
    "TesterConfig",
    "TypedQueue",
    "Vision",
    "VisionConfig",
    "begin_operation",
    "breakdown",
    "kinds_in",
    "register_node_kind",
]
