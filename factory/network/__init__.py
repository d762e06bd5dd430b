"""Messages, the bus, its transports and the plant network.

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
from .transport import (
    TRANSPORTS,
    AgentRequest,
    LocalTransport,
    Transport,
    TransportError,
    TransportOptions,
    register_transport,
    transport_of,
)
from .zenoh_bus import ZenohOptions, ZenohTransport

__all__ = [
    "HEADER_BYTES",
    "MESSAGE_TYPES",
    "TRANSPORTS",
    "Ack",
    "AgentRequest",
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
    "LocalTransport",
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
    "Transport",
    "TransportError",
    "TransportOptions",
    "WorkOrderRelease",
    "ZenohOptions",
    "ZenohTransport",
    "decode",
    "register_message",
    "register_transport",
    "transport_of",
]
