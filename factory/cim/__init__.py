"""The CIM control hierarchy: computers on the plant network that command devices.

``cim`` imports ``cells`` (the device-control protocol), ``network`` (bus,
endpoints, messages) and ``sim``. Computer kinds register in
:data:`COMPUTER_KINDS`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

if TYPE_CHECKING:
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

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "AreaController": (".area", "AreaController"),
    "AreaControllerConfig": (".area", "AreaControllerConfig"),
    "CellController": (".cell", "CellController"),
    "CellControllerConfig": (".cell", "CellControllerConfig"),
    "COMPUTER_KINDS": (".computers", "COMPUTER_KINDS"),
    "CimContext": (".computers", "CimContext"),
    "Computer": (".computers", "Computer"),
    "ComputerConfig": (".computers", "ComputerConfig"),
    "CrashConfig": (".computers", "CrashConfig"),
    "register_computer_kind": (".computers", "register_computer_kind"),
    "HostComputer": (".host", "HostComputer"),
    "HostConfig": (".host", "HostConfig"),
    "VisionComputer": (".host", "VisionComputer"),
    "VisionComputerConfig": (".host", "VisionComputerConfig"),
    "part_ref": (".host", "part_ref"),
    "MachineFiles": (".machine_files", "MachineFiles"),
    "MissingProgram": (".machine_files", "MissingProgram"),
    "ProgramConfig": (".machine_files", "ProgramConfig"),
    "MES_TABLES": (".mes", "MES_TABLES"),
    "MesComputer": (".mes", "MesComputer"),
    "MesConfig": (".mes", "MesConfig"),
    "ListenerComputer": (".plant", "ListenerComputer"),
    "ListenerConfig": (".plant", "ListenerConfig"),
    "MaterialComputer": (".plant", "MaterialComputer"),
    "MaterialConfig": (".plant", "MaterialConfig"),
    "OrderEntryComputer": (".plant", "OrderEntryComputer"),
    "OrderEntryConfig": (".plant", "OrderEntryConfig"),
    "OrderRecord": (".plant", "OrderRecord"),
    "ProgramServer": (".plant", "ProgramServer"),
    "ProgramServerConfig": (".plant", "ProgramServerConfig"),
    "QualityComputer": (".plant", "QualityComputer"),
    "QualityConfig": (".plant", "QualityConfig"),
    "ShopFloorComputer": (".plant", "ShopFloorComputer"),
    "ShopFloorConfig": (".plant", "ShopFloorConfig"),
    "BomLine": (".product", "BomLine"),
    "OptionSpec": (".product", "OptionSpec"),
    "PlanStep": (".product", "PlanStep"),
    "Product": (".product", "Product"),
    "InspectComputer": (".stations", "InspectComputer"),
    "InspectConfig": (".stations", "InspectConfig"),
    "PretestComputer": (".stations", "PretestComputer"),
    "PretestComputerConfig": (".stations", "PretestComputerConfig"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())
