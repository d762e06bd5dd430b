"""The CIM control hierarchy: computers on the plant network that command devices.

``cim`` imports ``cells`` (the device-control protocol), ``network`` (bus,
endpoints, messages) and ``sim``. Computer kinds register in
:data:`COMPUTER_KINDS`.
"""

from .area import AreaController, AreaControllerConfig
from .cell import CellController, CellControllerConfig
from .computers import COMPUTER_KINDS, CimContext, Computer, ComputerConfig, CrashConfig, register_computer_kind
from .host import HostComputer, HostConfig, VisionComputer, VisionComputerConfig, part_ref
from .machine_files import MachineFiles, MissingProgram, ProgramConfig
from .mes import MES_TABLES, MesComputer, MesConfig
from .plant import (
    ListenerComputer,
    ListenerConfig,
    MaterialComputer,
    MaterialConfig,
    OrderEntryComputer,
    OrderEntryConfig,
    OrderRecord,
    ProgramServer,
    ProgramServerConfig,
    QualityComputer,
    QualityConfig,
    ShopFloorComputer,
    ShopFloorConfig,
)
from .product import BomLine, OptionSpec, PlanStep, Product
from .stations import InspectComputer, InspectConfig, PretestComputer, PretestComputerConfig

__all__ = [
    "COMPUTER_KINDS",
    "MES_TABLES",
    "AreaController",
    "AreaControllerConfig",
    "BomLine",
    "CellController",
    "CellControllerConfig",
    "CimContext",
    "Computer",
    "ComputerConfig",
    "CrashConfig",
    "HostComputer",
    "HostConfig",
    "InspectComputer",
    "InspectConfig",
    "ListenerComputer",
    "ListenerConfig",
    "MachineFiles",
    "MaterialComputer",
    "MaterialConfig",
    "MesComputer",
    "MesConfig",
    "MissingProgram",
    "OptionSpec",
    "OrderEntryComputer",
    "OrderEntryConfig",
    "OrderRecord",
    "PlanStep",
    "PretestComputer",
    "PretestComputerConfig",
    "Product",
    "ProgramConfig",
    "ProgramServer",
    "ProgramServerConfig",
    "QualityComputer",
    "QualityConfig",
    "ShopFloorComputer",
    "ShopFloorConfig",
    "VisionComputer",
    "VisionComputerConfig",
    "part_ref",
    "register_computer_kind",
]
