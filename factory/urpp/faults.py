"""URPP fault kinds: an internal switch or link of the URPP network fails (see
:mod:`factory.urpp.switching`); registered with :func:`register_urpp_fault_kinds`."""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from ..config import Config
from ..faults.registry import FaultContext, FaultKind, Injected, register_fault_kind
from .elements import LinkElement, SwitchElement

if TYPE_CHECKING:
    from .switching import SwitchNetwork

__all__ = ["URPP_TARGET_CLASS", "UrppLinkFault", "UrppSwitchFault", "register_urpp_fault_kinds"]


#: The fault target class the URPP fault kinds need (a key and description for
#: ``factory.faults.registry.TARGET_CLASSES``).
URPP_TARGET_CLASS: tuple[str, str] = (
    "urpp",
    "urpp/sw/<stage>-<index>, urpp/link/<from>-<to>, urpp/node/<i> or urpp/version/<task>/<v> (URPP parts)",
)


# -- fault kinds (registered by register_urpp_fault_kinds) ------------------------------------


def _inject(
    ctx: FaultContext, entity: Any, duration_s: float, fail: Callable[[str], int], repair: Callable[[str], None]
) -> Injected:
    if entity.network.sim is not ctx.sim:
        raise ValueError(f"{entity.name} belongs to another simulation")
    fail(entity.name)
    done = ctx.sim.timeout(duration_s)
    done.callbacks.append(lambda _: repair(entity.name))
    return Injected(done, (entity.name,))


@register_fault_kind
class UrppSwitchFault(FaultKind):
    """A URPP network switch fails for ``duration``: it drops the messages in it and those
    reaching it; the copies on the other path get through (see :meth:`SwitchNetwork.fail_switch`)."""

    name = "urpp-switch"
    description = "A URPP switch fails for `duration`, dropping what is in it and what reaches it."
    target = "urpp"

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, SwitchElement)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        net: SwitchNetwork = entity.network
        return _inject(ctx, entity, duration_s, net.fail_switch, net.repair_switch)


@register_fault_kind
class UrppLinkFault(FaultKind):
    """A URPP network link fails for ``duration``: it drops the messages on it and those that
    would start on it (see :meth:`SwitchNetwork.fail_link`)."""

    name = "urpp-link"
    description = "A URPP link fails for `duration`, dropping what is on it and what reaches it."
    target = "urpp"

    def accepts(self, entity: Any) -> bool:
        return isinstance(entity, LinkElement)

    def inject(self, ctx: FaultContext, entity: Any, duration_s: float, params: Config) -> Injected:
        net: SwitchNetwork = entity.network
        return _inject(ctx, entity, duration_s, net.fail_link, net.repair_link)


def register_urpp_fault_kinds() -> tuple[str, ...]:
    """Register ``urpp-switch`` and ``urpp-link`` with :func:`factory.faults.register_fault_kind`
    (done when this module is imported; again is harmless). Returns the kinds' names."""
    for cls in (UrppSwitchFault, UrppLinkFault):
        register_fault_kind(cls)
    return (UrppSwitchFault.name, UrppLinkFault.name)
