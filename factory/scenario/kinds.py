"""The built-in kinds: importing this module registers every node kind, computer kind,
fault kind and voter that ships with factory.

Each kind registers itself in the module that models it (``@register_node_kind``,
``@register_computer_kind``, ``@register_fault_kind``, ``@register_voter``); the
packages import their modules only when asked (``import factory`` is cheap), so the
scenario schema imports this module, which names them all. A new built-in module
that registers a kind is added here (``tests/scenario/test_registries.py`` checks that
nothing registers a kind from a module this one does not import).

>>> from factory.cells.core.node import NODE_KINDS
>>> ("stations", "machine") in NODE_KINDS and ("sinks", "sink") in NODE_KINDS
True
"""

from __future__ import annotations

from ..cells.core import downtime
from ..cells.feeding import bowl, components
from ..cells.robotics import faults as robot_faults
from ..cells.robotics import placer, robot
from ..cells.special import asrs, drilling, pretest
from ..cells.stations import assembly, buffer, conveyor, machine, manual, sink, source, vision
from ..cim import area, cell, computers, host, mes, plant
from ..cim import stations as cim_stations
from ..network import links, topology
from ..urpp import faults as urpp_faults
from ..urpp import nodes, voting

__all__ = ["MODULES"]

#: The modules that register the built-in kinds (imported with this one).
MODULES = (
    downtime,
    bowl,
    components,
    robot_faults,
    placer,
    robot,
    asrs,
    drilling,
    pretest,
    assembly,
    buffer,
    conveyor,
    machine,
    manual,
    sink,
    source,
    vision,
    area,
    cell,
    computers,
    host,
    mes,
    plant,
    cim_stations,
    links,
    topology,
    urpp_faults,
    nodes,
    voting,
)
