"""Messages, the bus and the plant network.

``network`` imports ``sim`` and ``config`` only: controllers (``cim``) and the
URPP use it; devices never do (a cell controller commands its own devices
directly).
"""

from .bus import HEADER_BYTES, Bus, Delivery, Handler, Header, LocalBus, MessageRecord
from .endpoint import Endpoint
from .messages import (
    MESSAGE_TYPES,
    Ack,
    Alarm,
    ConsumptionReport,
    CustomerOrder,
    Dispatch,
    InventoryUpdate,
    MaterialRequest,
    Message,
    MessageError,
    OperationComplete,
    OperationStart,
    ProductionPerformance,
    ProgramDownload,
    ProgramRequest,
    QualityResult,
    StatusReport,
    WorkOrderRelease,
    decode,
    register_message,
)
from .topology import AreaConfig, Link, LinkConfig, NetworkConfig, OutageConfig, PlantNetwork, Transfer

__all__ = [
    "HEADER_BYTES",
    "MESSAGE_TYPES",
    "Ack",
    "Alarm",
    "AreaConfig",
    "Bus",
    "ConsumptionReport",
    "CustomerOrder",
    "Delivery",
    "Dispatch",
    "Endpoint",
    "Handler",
    "Header",
    "InventoryUpdate",
    "Link",
    "LinkConfig",
    "LocalBus",
    "MaterialRequest",
    "Message",
    "MessageError",
    "MessageRecord",
    "NetworkConfig",
    "OperationComplete",
    "OperationStart",
    "OutageConfig",
    "PlantNetwork",
    "ProductionPerformance",
    "ProgramDownload",
    "ProgramRequest",
    "QualityResult",
    "StatusReport",
    "Transfer",
    "WorkOrderRelease",
    "decode",
    "register_message",
]
