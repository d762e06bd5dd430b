"""The station core: what every station is made of.

Nodes and their kind registry (:mod:`.node`), servers with exact equipment states
(:mod:`.server`), input queues (:mod:`.queues`), routing of finished parts
(:mod:`.routing`), downtime — failure modes, repair crews, maintenance and shift
calendars (:mod:`.downtime`) —, how a controller commands its devices
(:mod:`.control`) and the motion-controller protocol of robot stations
(:mod:`.motion`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..._lazy import lazy_namespace

if TYPE_CHECKING:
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

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "Consumption": (".control", "Consumption"),
    "ControlledDevice": (".control", "ControlledDevice"),
    "DeviceController": (".control", "DeviceController"),
    "Recipe": (".control", "Recipe"),
    "begin_operation": (".control", "begin_operation"),
    "BreakdownParams": (".downtime", "BreakdownParams"),
    "CalendarConfig": (".downtime", "CalendarConfig"),
    "CrewConfig": (".downtime", "CrewConfig"),
    "FailureModeConfig": (".downtime", "FailureModeConfig"),
    "MaintenanceConfig": (".downtime", "MaintenanceConfig"),
    "RepairCrews": (".downtime", "RepairCrews"),
    "StationBreakdown": (".downtime", "StationBreakdown"),
    "breakdown": (".downtime", "breakdown"),
    "MotionConfig": (".motion", "MotionConfig"),
    "MotionController": (".motion", "MotionController"),
    "MotionResult": (".motion", "MotionResult"),
    "controlled_motion": (".motion", "controlled_motion"),
    "motion_controller_of": (".motion", "motion_controller_of"),
    "NODE_KINDS": (".node", "NODE_KINDS"),
    "BuildContext": (".node", "BuildContext"),
    "DowntimeConfig": (".node", "DowntimeConfig"),
    "EquipmentConfig": (".node", "EquipmentConfig"),
    "EquipmentNode": (".node", "EquipmentNode"),
    "Node": (".node", "Node"),
    "NodeConfig": (".node", "NodeConfig"),
    "kinds_in": (".node", "kinds_in"),
    "register_node_kind": (".node", "register_node_kind"),
    "Inlet": (".queues", "Inlet"),
    "ModelError": (".queues", "ModelError"),
    "Queue": (".queues", "Queue"),
    "TypedQueue": (".queues", "TypedQueue"),
    "Route": (".routing", "Route"),
    "Router": (".routing", "Router"),
    "RouteSpec": (".routing", "RouteSpec"),
    "make_router": (".routing", "make_router"),
    "Phase": (".server", "Phase"),
    "Server": (".server", "Server"),
    "Stop": (".server", "Stop"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())
