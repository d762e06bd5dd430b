"""Material-flow stations on the kernel, in five rooms:

* :mod:`factory.cells.core` — the station core: nodes and the kind registry, servers
  with exact equipment states, queues, routing, downtime (failures, crews,
  maintenance, calendars), device control and the motion-controller protocol;
* :mod:`factory.cells.stations` — plain stations: sources, sinks, buffers,
  magazines, machines, assembly, manual and rework, vision and test, conveyors;
* :mod:`factory.cells.feeding` — bowl feeders and the component feeders of
  placement robots;
* :mod:`factory.cells.robotics` — robot and placer stations and their robot
  sub-simulations;
* :mod:`factory.cells.special` — the AS/RS, pretest and drilling cells.

The public names of all five are importable from :mod:`factory.cells`.

Each node kind registers itself in :data:`NODE_KINDS` (see
:func:`register_node_kind`); the scenario loader builds its schema from there.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from ..config import Config
    from .core import (
        NODE_KINDS,
        BuildContext,
        CalendarConfig,
        Consumption,
        ControlledDevice,
        CrewConfig,
        DeviceController,
        DowntimeConfig,
        EquipmentConfig,
        EquipmentNode,
        FailureModeConfig,
        Inlet,
        MaintenanceConfig,
        ModelError,
        Node,
        NodeConfig,
        Queue,
        Recipe,
        RepairCrews,
        RouteSpec,
        Server,
        Stop,
        TypedQueue,
        begin_operation,
        breakdown,
        kinds_in,
        register_node_kind,
    )
    from .feeding import BowlFeeder, BowlFeederConfig, Feeder, FeederConfig, HopperConfig, JamConfig
    from .robotics import (
        GripperConfig,
        PickConfig,
        PlaceConfig,
        Placer,
        PlacerConfig,
        Robot,
        RobotConfig,
        RobotModelConfig,
    )
    from .special import Asrs, AsrsConfig, Drilling, DrillingConfig, InterpolationConfig, Pretest, PretestConfig
    from .stations import (
        Assembly,
        AssemblyConfig,
        Buffer,
        BufferConfig,
        Conveyor,
        ConveyorConfig,
        Machine,
        MachineConfig,
        Magazine,
        MagazineConfig,
        Manual,
        ManualConfig,
        OperatorPoolConfig,
        Rework,
        ReworkConfig,
        ScheduleEntry,
        Sink,
        SinkConfig,
        Source,
        SourceConfig,
        Tester,
        TesterConfig,
        Vision,
        VisionConfig,
    )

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
    "Consumption",
    "ControlledDevice",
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
    "RobotModelConfig",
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

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "Config": ("..config", "Config"),
    "NODE_KINDS": (".core", "NODE_KINDS"),
    "BuildContext": (".core", "BuildContext"),
    "CalendarConfig": (".core", "CalendarConfig"),
    "Consumption": (".core", "Consumption"),
    "ControlledDevice": (".core", "ControlledDevice"),
    "CrewConfig": (".core", "CrewConfig"),
    "DeviceController": (".core", "DeviceController"),
    "DowntimeConfig": (".core", "DowntimeConfig"),
    "EquipmentConfig": (".core", "EquipmentConfig"),
    "EquipmentNode": (".core", "EquipmentNode"),
    "FailureModeConfig": (".core", "FailureModeConfig"),
    "Inlet": (".core", "Inlet"),
    "MaintenanceConfig": (".core", "MaintenanceConfig"),
    "ModelError": (".core", "ModelError"),
    "Node": (".core", "Node"),
    "NodeConfig": (".core", "NodeConfig"),
    "Queue": (".core", "Queue"),
    "Recipe": (".core", "Recipe"),
    "RepairCrews": (".core", "RepairCrews"),
    "RouteSpec": (".core", "RouteSpec"),
    "Server": (".core", "Server"),
    "Stop": (".core", "Stop"),
    "TypedQueue": (".core", "TypedQueue"),
    "begin_operation": (".core", "begin_operation"),
    "breakdown": (".core", "breakdown"),
    "kinds_in": (".core", "kinds_in"),
    "register_node_kind": (".core", "register_node_kind"),
    "BowlFeeder": (".feeding", "BowlFeeder"),
    "BowlFeederConfig": (".feeding", "BowlFeederConfig"),
    "Feeder": (".feeding", "Feeder"),
    "FeederConfig": (".feeding", "FeederConfig"),
    "HopperConfig": (".feeding", "HopperConfig"),
    "JamConfig": (".feeding", "JamConfig"),
    "GripperConfig": (".robotics", "GripperConfig"),
    "PickConfig": (".robotics", "PickConfig"),
    "PlaceConfig": (".robotics", "PlaceConfig"),
    "Placer": (".robotics", "Placer"),
    "PlacerConfig": (".robotics", "PlacerConfig"),
    "Robot": (".robotics", "Robot"),
    "RobotConfig": (".robotics", "RobotConfig"),
    "RobotModelConfig": (".robotics", "RobotModelConfig"),
    "Asrs": (".special", "Asrs"),
    "AsrsConfig": (".special", "AsrsConfig"),
    "Drilling": (".special", "Drilling"),
    "DrillingConfig": (".special", "DrillingConfig"),
    "InterpolationConfig": (".special", "InterpolationConfig"),
    "Pretest": (".special", "Pretest"),
    "PretestConfig": (".special", "PretestConfig"),
    "Assembly": (".stations", "Assembly"),
    "AssemblyConfig": (".stations", "AssemblyConfig"),
    "Buffer": (".stations", "Buffer"),
    "BufferConfig": (".stations", "BufferConfig"),
    "Conveyor": (".stations", "Conveyor"),
    "ConveyorConfig": (".stations", "ConveyorConfig"),
    "Machine": (".stations", "Machine"),
    "MachineConfig": (".stations", "MachineConfig"),
    "Magazine": (".stations", "Magazine"),
    "MagazineConfig": (".stations", "MagazineConfig"),
    "Manual": (".stations", "Manual"),
    "ManualConfig": (".stations", "ManualConfig"),
    "OperatorPoolConfig": (".stations", "OperatorPoolConfig"),
    "Rework": (".stations", "Rework"),
    "ReworkConfig": (".stations", "ReworkConfig"),
    "ScheduleEntry": (".stations", "ScheduleEntry"),
    "Sink": (".stations", "Sink"),
    "SinkConfig": (".stations", "SinkConfig"),
    "Source": (".stations", "Source"),
    "SourceConfig": (".stations", "SourceConfig"),
    "Tester": (".stations", "Tester"),
    "TesterConfig": (".stations", "TesterConfig"),
    "Vision": (".stations", "Vision"),
    "VisionConfig": (".stations", "VisionConfig"),
}


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use, or a sub-module."""
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module, __name__), attr)
    elif not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
