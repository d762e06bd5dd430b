"""Messages, the bus, its transports and the plant network.

``network`` imports ``sim`` and ``config`` only: controllers (``cim``) and the
URPP use it; devices never do (a cell controller commands its own devices
directly).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

if TYPE_CHECKING:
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

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "HEADER_BYTES": (".bus", "HEADER_BYTES"),
    "Bus": (".bus", "Bus"),
    "Delivery": (".bus", "Delivery"),
    "Handler": (".bus", "Handler"),
    "Header": (".bus", "Header"),
    "LocalBus": (".bus", "LocalBus"),
    "MessageRecord": (".bus", "MessageRecord"),
    "Endpoint": (".endpoint", "Endpoint"),
    "MESSAGE_TYPES": (".messages", "MESSAGE_TYPES"),
    "Ack": (".messages", "Ack"),
    "Alarm": (".messages", "Alarm"),
    "ConsumptionReport": (".messages", "ConsumptionReport"),
    "CustomerOrder": (".messages", "CustomerOrder"),
    "Dispatch": (".messages", "Dispatch"),
    "InventoryUpdate": (".messages", "InventoryUpdate"),
    "MaterialRequest": (".messages", "MaterialRequest"),
    "Message": (".messages", "Message"),
    "MessageError": (".messages", "MessageError"),
    "OperationComplete": (".messages", "OperationComplete"),
    "OperationStart": (".messages", "OperationStart"),
    "ProductionPerformance": (".messages", "ProductionPerformance"),
    "ProgramDownload": (".messages", "ProgramDownload"),
    "ProgramRequest": (".messages", "ProgramRequest"),
    "QualityResult": (".messages", "QualityResult"),
    "StatusReport": (".messages", "StatusReport"),
    "WorkOrderRelease": (".messages", "WorkOrderRelease"),
    "decode": (".messages", "decode"),
    "register_message": (".messages", "register_message"),
    "AreaConfig": (".topology", "AreaConfig"),
    "Link": (".topology", "Link"),
    "LinkConfig": (".topology", "LinkConfig"),
    "NetworkConfig": (".topology", "NetworkConfig"),
    "OutageConfig": (".topology", "OutageConfig"),
    "PlantNetwork": (".topology", "PlantNetwork"),
    "Transfer": (".topology", "Transfer"),
    "TRANSPORTS": (".transport", "TRANSPORTS"),
    "AgentRequest": (".transport", "AgentRequest"),
    "LocalTransport": (".transport", "LocalTransport"),
    "Transport": (".transport", "Transport"),
    "TransportError": (".transport", "TransportError"),
    "TransportOptions": (".transport", "TransportOptions"),
    "register_transport": (".transport", "register_transport"),
    "transport_of": (".transport", "transport_of"),
    "ZenohOptions": (".zenoh_bus", "ZenohOptions"),
    "ZenohTransport": (".zenoh_bus", "ZenohTransport"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())
