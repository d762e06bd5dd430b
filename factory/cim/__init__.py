"""The CIM control hierarchy: computers on the plant network that command devices.

``cim`` imports ``cells`` (the device-control protocol), ``network`` (bus,
endpoints, messages) and ``sim``. Computer kinds register in
:data:`COMPUTER_KINDS`.
"""

from .computers import COMPUTER_KINDS, CimContext, Computer, ComputerConfig, CrashConfig, register_computer_kind
from .host import HostComputer, HostConfig, VisionComputer, VisionComputerConfig, part_ref
from .machine_files import MachineFiles, MissingProgram, ProgramConfig

__all__ = [
    "COMPUTER_KINDS",
    "CimContext",
    "Computer",
    "ComputerConfig",
    "CrashConfig",
    "HostComputer",
    "HostConfig",
    "MachineFiles",
    "MissingProgram",
    "ProgramConfig",
    "VisionComputer",
    "VisionComputerConfig",
    "part_ref",
    "register_computer_kind",
]
