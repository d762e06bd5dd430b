"""The station core: what every station is made of.

Nodes and their kind registry (:mod:`.node`), servers with exact equipment states
(:mod:`.server`), input queues (:mod:`.queues`), routing of finished parts
(:mod:`.routing`), downtime — failure modes, repair crews, maintenance and shift
calendars (:mod:`.downtime`) —, how a controller commands its devices
(:mod:`.control`) and the motion-controller protocol of robot stations
(:mod:`.motion`).
"""

from .control import Consumption, ControlledDevice, DeviceController, Recipe, begin_operation
from .downtime import (
    BreakdownParams,
    CalendarConfig,
    CrewConfig,
    FailureModeConfig,
    MaintenanceConfig,
    RepairCrews,
    StationBreakdown,
    breakdown,
)
from .motion import MotionConfig, MotionController, MotionResult, controlled_motion, motion_controller_of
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
from .queues import Inlet, ModelError, Queue, TypedQueue
from .routing import Route, Router, RouteSpec, make_router
from .server import Phase, Server, Stop

__all__ = [
    "NODE_KINDS",
    "BreakdownParams",
    "BuildContext",
    "CalendarConfig",
    "Consumption",
    "ControlledDevice",
    "CrewConfig",
    "DeviceController",
    "DowntimeConfig",
    "EquipmentConfig",
    "EquipmentNode",
    "FailureModeConfig",
    "Inlet",
    "MaintenanceConfig",
    "ModelError",
    "MotionConfig",
    "MotionController",
    "MotionResult",
    "Node",
    "NodeConfig",
    "Phase",
    "Queue",
    "Recipe",
    "RepairCrews",
    "Route",
    "RouteSpec",
    "Router",
    "Server",
    "StationBreakdown",
    "Stop",
    "TypedQueue",
    "begin_operation",
    "breakdown",
    "controlled_motion",
    "kinds_in",
    "make_router",
    "motion_controller_of",
    "register_node_kind",
]
