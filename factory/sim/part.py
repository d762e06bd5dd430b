"""The part: the entity that flows through a factory model."""

from __future__ import annotations

from typing import Any

__all__ = ["Part"]


class Part:
    """One physical part (or an assembly carrying its components).

    Attributes:
        id: unique within a simulation, in order of creation.
        type: the part type (``"widget"``); an assembly step may change it.
        origin: path of the node that created it (``cells/in``).
        created: creation time in seconds.
        entered: time it entered the system (left its source), or ``None``.
        defects: defects it carries (quality model); ``defective`` is ``defects > 0``.
        defects_made: defects ever made in it, including the ones repaired since
            (first-pass quality); grows only through :meth:`add_defects`.
        opportunities: opportunities for a defect so far (placements, joints), for DPMO.
        components: parts consumed into this one by assembly, if any.
        queued_at: time it entered the queue it is waiting in (statistics).
        attrs: free-form attributes (order number, variant, ...).
    """

    __slots__ = (
        "attrs",
        "components",
        "created",
        "defects",
        "defects_made",
        "entered",
        "id",
        "opportunities",
        "origin",
        "queued_at",
        "type",
    )

    def __init__(self, pid: int, ptype: str, origin: str, created: float) -> None:
        self.id = pid
        self.type = ptype
        self.origin = origin
        self.created = created
        self.entered: float | None = None
        self.defects = 0
        self.defects_made = 0
        self.opportunities = 0
        self.components: list[Part] | None = None
        self.queued_at = created
        self.attrs: dict[str, Any] | None = None

    def add_defects(self, n: int) -> None:
        """It gets ``n`` new defects (a bad placement, a bad joint, a bad component)."""
        self.defects += n
        self.defects_made += n

    @property
    def defective(self) -> bool:
        """Whether it carries at least one defect."""
        return self.defects > 0

    @defective.setter
    def defective(self, value: bool) -> None:
        if value and self.defects == 0:
            self.add_defects(1)
        elif not value:
            self.defects = 0

    def __repr__(self) -> str:
        return f"Part({self.id}, {self.type!r})"
