"""Machine files: the programs of every device, kept by shop-floor control.

A program has an id, a version, the size of its image (which travels over the
network when it is downloaded) and the time a device takes to load it. A
program may be tied to a part type (a robot's pick program for a housing) or a
product variant. Asking for a program that is not in the machine files is an
error (:class:`MissingProgram`), never a default.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from pydantic import Field

from ..config import Config, Count, Name, PositiveCount, Seconds

__all__ = ["MachineFiles", "MissingProgram", "ProgramConfig"]


class ProgramConfig(Config):
    """One program of the machine files (``[[programs]]``)."""

    doc_title = "program"

    device: Name = Field(description="Device (station) that runs it.")
    program: str = Field(description="Program id.")
    part: Name | None = Field(None, description="Part type it handles, if it is specific to one.")
    variant: str | None = Field(None, description="Product variant it is for, if it is specific to one.")
    version: PositiveCount = Field(1, description="Version number.")
    size_bytes: Count = Field(4096, description="Size of the program image, bytes (sent over the network).")
    load: Seconds = Field(0.5, description="Time for the device to load it, seconds (a changeover).")
    capability: str = Field("", description="What the device must be able to do to run it.")
    calibration: str = Field("", description="Calibration state the program assumes (`calibrated`, ...).")


class MissingProgram(LookupError):
    """A device needs a program the machine files do not have."""


@dataclass
class MachineFiles:
    """The programs, looked up by device and part type or variant."""

    programs: tuple[ProgramConfig, ...] = ()

    def __post_init__(self) -> None:
        self._by_part = {(p.device, p.part): p for p in self.programs if p.part is not None}
        self._by_variant = {(p.device, p.variant): p for p in self.programs if p.variant is not None}
        self._by_id = {(p.device, p.program): p for p in self.programs}

    def program(self, device: str, program: str) -> ProgramConfig:
        """Program ``program`` of ``device``."""
        try:
            return self._by_id[(device, program)]
        except KeyError:
            raise MissingProgram(f"no program {program!r} for device {device!r} in the machine files") from None

    def has(self, device: str, program: str) -> bool:
        return (device, program) in self._by_id

    @classmethod
    def of(cls, programs: Iterable[ProgramConfig]) -> MachineFiles:
        return cls(tuple(programs))

    def for_part(self, device: str, part: str) -> ProgramConfig:
        """The program ``device`` runs for part type ``part``."""
        try:
            return self._by_part[(device, part)]
        except KeyError:
            raise MissingProgram(f"no program for part {part!r} on device {device!r} in the machine files") from None

    def for_variant(self, device: str, variant: str) -> ProgramConfig:
        """The program ``device`` runs for product variant ``variant``."""
        try:
            return self._by_variant[(device, variant)]
        except KeyError:
            raise MissingProgram(
                f"no program for variant {variant!r} on device {device!r} in the machine files"
            ) from None

    def has_part(self, device: str, part: str) -> bool:
        return (device, part) in self._by_part

    def table(self) -> list[dict[str, object]]:
        """One row per program."""
        return [p.model_dump() for p in self.programs]
