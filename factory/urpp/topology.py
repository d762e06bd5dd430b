"""The URPP interconnection network: an extra-stage delta network (ESDN) of 2x2 switches.

The seed's URPP paper chooses, from the fault-tolerant multistage networks surveyed by
Adams et al., "the extra-stage delta network (ESDN) ... derived from a Delta network by
adding an extra stage of switches", fault tolerant for any *internal* link, while "a
fault in the first or last stage which isolates one processor from the rest of the
network can be detected and isolated as a processor fault".

The network built here, for ``N = 2**k`` processors:

* an **omega** (perfect-shuffle) delta network of ``k`` stages of ``N/2`` switches
  (2x2), plus one **extra stage** in front: ``k + 1`` stages in all, numbered from 0
  (the extra stage, next to the sources) to ``k`` (next to the destinations);
* before *every* stage the ``N`` lines pass through a perfect shuffle (a rotation left
  of the ``k``-bit line number); switch ``j`` of a stage takes lines ``2j`` (input 0)
  and ``2j + 1`` (input 1) and drives them again from output 0 and output 1; the
  outputs of the last stage go straight to the destinations (line ``i`` to
  destination ``i``);
* **routing tag**: one output-port digit per stage. Without the extra stage the tag is
  the destination address, most significant bit first (Patel's destination-tag
  routing, exactly one path). With it, the first digit (the port taken in the extra
  stage) is free and the other ``k`` digits are the destination address: two paths,
  which share the first-stage switch and the last-stage switch and nothing else (no
  internal switch and no switch-to-switch link), so any single fault of an internal
  switch or of a switch-to-switch link leaves every pair connected.

Graph nodes are ``("src", i)`` and ``("dst", i)`` for processor ``i`` (its network
output and input) and ``("sw", stage, index)`` for switches. Node attributes: ``kind``
(``"src"``, ``"dst"``, ``"sw"``), ``name``, and ``processor`` (sources and
destinations) or ``stage`` and ``index`` (switches). Names follow the house rule:

* switches ``urpp/sw/<stage>-<index>`` (``urpp/sw/0-3``);
* processor ports ``urpp/src/<i>`` and ``urpp/dst/<i>``;
* links ``urpp/link/<from>-<to>`` with the ends written ``src<i>``, ``sw<stage>.<index>``
  and ``dst<i>``: ``urpp/link/src5-sw0.2``, ``urpp/link/sw0.3-sw1.6``,
  ``urpp/link/sw3.1-dst2`` (a fault glob such as ``urpp/link/sw1.*`` picks the links
  leaving stage 1).

Edge attributes: ``name``; ``port``, the output port (0/1) of the switch the link leaves
or, for a link from a source, the input port of the first-stage switch it enters; and
``in_port``, the input port (0/1) of the switch the link enters (0 for a link into a
destination, which has a single input).

>>> G = build_esdn(8)
>>> G.graph["stages"], sum(1 for _, kind in G.nodes(data="kind") if kind == "sw")
(4, 16)
>>> [r.tag for r in disjoint_paths(G, 5, 2)]
[(0, 0, 1, 0), (1, 0, 1, 0)]
>>> [G.nodes[n]["name"] for n in disjoint_paths(G, 5, 2)[1].nodes]
['urpp/src/5', 'urpp/sw/0-1', 'urpp/sw/1-3', 'urpp/sw/2-2', 'urpp/sw/3-1', 'urpp/dst/2']
>>> G.edges[("sw", 0, 1), ("sw", 1, 3)]["name"]
'urpp/link/sw0.1-sw1.3'
>>> processors_of_switch(G, ("sw", 0, 2)), processors_of_switch(G, ("sw", 3, 1))
((2, 6), (2, 3))
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:
    import networkx as nx

__all__ = [
    "Link",
    "Node",
    "Route",
    "build_esdn",
    "disjoint_paths",
    "internal_links",
    "internal_switches",
    "link_name",
    "node_name",
    "processors_of_switch",
    "route_by_tag",
    "switches",
]

#: A graph node: ``("src", i)``, ``("dst", i)`` or ``("sw", stage, index)``.
Node: TypeAlias = tuple[Any, ...]
#: A directed link (graph edge): ``(from_node, to_node)``.
Link: TypeAlias = tuple[Node, Node]


@dataclass(frozen=True, slots=True)
class Route:
    """One routing path: its tag (one output-port digit per stage) and its graph nodes.

    ``nodes`` runs from ``("src", i)`` through one switch per stage to ``("dst", j)``.

    >>> r = Route(tag=(1,), nodes=(("src", 0), ("sw", 0, 0), ("dst", 1)))
    >>> r.switches, r.links[0]
    ((('sw', 0, 0),), (('src', 0), ('sw', 0, 0)))
    """

    tag: tuple[int, ...]
    nodes: tuple[Node, ...]

    @property
    def switches(self) -> tuple[Node, ...]:
        """The switches of the path, stage 0 first."""
        return self.nodes[1:-1]

    @property
    def links(self) -> tuple[Link, ...]:
        """The links (graph edges) of the path, from the source's link to the destination's."""
        return tuple(zip(self.nodes[:-1], self.nodes[1:], strict=False))


def _log2(n_ports: int) -> int:
    if isinstance(n_ports, bool) or not isinstance(n_ports, int):
        raise ValueError(f"n_ports must be an integer power of two >= 2, got {n_ports!r}")
    if n_ports < 2 or n_ports & (n_ports - 1):
        raise ValueError(f"n_ports must be a power of two >= 2 (2x2 switches), got {n_ports}")
    return n_ports.bit_length() - 1


def node_name(node: Node) -> str:
    """The house name of a graph node: ``urpp/sw/<stage>-<index>``, ``urpp/src/<i>``, ``urpp/dst/<i>``.

    >>> node_name(("sw", 2, 5)), node_name(("src", 3))
    ('urpp/sw/2-5', 'urpp/src/3')
    """
    if node[0] == "sw":
        return f"urpp/sw/{node[1]}-{node[2]}"
    if node[0] in ("src", "dst"):
        return f"urpp/{node[0]}/{node[1]}"
    raise ValueError(f"not an ESDN node: {node!r}")


def _short(node: Node) -> str:
    if node[0] == "sw":
        return f"sw{node[1]}.{node[2]}"
    return f"{node[0]}{node[1]}"


def link_name(u: Node, v: Node) -> str:
    """The house name of the link from node ``u`` to node ``v``: ``urpp/link/<from>-<to>``.

    >>> link_name(("sw", 0, 3), ("sw", 1, 6)), link_name(("src", 5), ("sw", 0, 2))
    ('urpp/link/sw0.3-sw1.6', 'urpp/link/src5-sw0.2')
    """
    node_name(u)  # validates both ends
    node_name(v)
    return f"urpp/link/{_short(u)}-{_short(v)}"


def build_esdn(n_ports: int, extra_stage: bool = True) -> nx.DiGraph:
    """The (extra-stage) omega network of 2x2 switches for ``n_ports = 2**k`` processors.

    ``k + 1`` stages with the extra stage, ``k`` without; ``n_ports / 2`` switches per
    stage (see the module docstring for the wiring, names and attributes). The graph
    attributes ``n_ports``, ``stages``, ``extra_stage`` and ``name`` (``"urpp/esdn"``)
    describe it.

    Raises ``ValueError`` if ``n_ports`` is not a power of two >= 2, and for
    ``n_ports = 2`` with the extra stage (its two paths would be two parallel links
    between the same two switches, which a ``DiGraph`` cannot hold).

    >>> G = build_esdn(16)
    >>> G.graph["stages"], G.number_of_nodes() - 2 * 16
    (5, 40)
    >>> build_esdn(8, extra_stage=False).graph["stages"]
    3
    """
    k = _log2(n_ports)
    if extra_stage and n_ports < 4:
        raise ValueError(
            "an extra-stage network needs n_ports >= 4: with 2 ports its two paths are parallel links "
            "between the same two switches"
        )
    stages = k + 1 if extra_stage else k
    mask = n_ports - 1

    def shuffle(line: int) -> int:  # perfect shuffle: rotate the k-bit line number left
        return ((line << 1) | (line >> (k - 1))) & mask if k > 0 else line

    import networkx as nx  # here, not with the module: importing the URPP costs no networkx

    G = nx.DiGraph(n_ports=n_ports, stages=stages, extra_stage=extra_stage, name="urpp/esdn")
    for i in range(n_ports):
        for kind in ("src", "dst"):
            G.add_node((kind, i), kind=kind, processor=i, name=node_name((kind, i)))
    for s in range(stages):
        for j in range(n_ports // 2):
            G.add_node(("sw", s, j), kind="sw", stage=s, index=j, name=node_name(("sw", s, j)))

    def add_link(u: Node, v: Node, port: int, in_port: int) -> None:
        G.add_edge(u, v, port=port, in_port=in_port, name=link_name(u, v))

    for i in range(n_ports):
        line = shuffle(i)
        add_link(("src", i), ("sw", 0, line >> 1), line & 1, line & 1)
    for s in range(stages):
        for j in range(n_ports // 2):
            for port in (0, 1):
                line = 2 * j + port
                if s == stages - 1:
                    add_link(("sw", s, j), ("dst", line), port, 0)
                else:
                    nxt = shuffle(line)
                    add_link(("sw", s, j), ("sw", s + 1, nxt >> 1), port, nxt & 1)
    return G


def _processor(G: nx.DiGraph, p: int | Node, kind: str) -> int:
    if isinstance(p, tuple):
        if len(p) != 2 or p[0] != kind:
            raise ValueError(f"expected a processor index or ({kind!r}, i), got {p!r}")
        p = p[1]
    n = G.graph["n_ports"]
    if isinstance(p, bool) or not isinstance(p, int) or not 0 <= p < n:
        raise ValueError(f"processor must be an integer in [0, {n}), got {p!r}")
    return p


def route_by_tag(G: nx.DiGraph, src: int | Node, tag: Sequence[int]) -> tuple[Node, ...]:
    """Follow a routing tag from source ``src``: at the switch of stage ``s`` take output ``tag[s]``.

    Walks the graph (the edges' ``port`` attributes), so it fails with ``ValueError``
    on a bad tag (wrong length, digit not 0/1) and with ``KeyError`` where the graph
    lacks the link the tag asks for (a removed, faulty link or switch).

    >>> route_by_tag(build_esdn(4), 1, (0, 1, 1))
    (('src', 1), ('sw', 0, 1), ('sw', 1, 0), ('sw', 2, 1), ('dst', 3))
    """
    stages = G.graph["stages"]
    if len(tag) != stages or any(d not in (0, 1) for d in tag):
        raise ValueError(f"a tag is {stages} digits 0/1 (one per stage), got {tuple(tag)!r}")
    node: Node = ("src", _processor(G, src, "src"))
    nodes = [node]
    (node,) = G.successors(node)
    nodes.append(node)
    for digit in tag:
        for v, attrs in G.succ[node].items():
            if attrs["port"] == digit:
                node = v
                break
        else:
            raise KeyError(f"{node_name(node)} has no link from output {digit}")
        nodes.append(node)
    return tuple(nodes)


def disjoint_paths(G: nx.DiGraph, src: int | Node, dst: int | Node) -> list[Route]:
    """Every routing path from processor ``src`` to processor ``dst``, by ascending tag.

    Two with the extra stage (tags ``(0, d...)`` and ``(1, d...)``, with ``d`` the
    destination address most significant bit first), which share only the first- and
    last-stage switches; one (tag ``d``) without.

    >>> [r.tag for r in disjoint_paths(build_esdn(8, extra_stage=False), 0, 6)]
    [(1, 1, 0)]
    """
    s = _processor(G, src, "src")
    d = _processor(G, dst, "dst")
    k = _log2(G.graph["n_ports"])
    address = tuple((d >> (k - 1 - b)) & 1 for b in range(k))
    tags = [(0, *address), (1, *address)] if G.graph["extra_stage"] else [address]
    routes = [Route(tag=tag, nodes=route_by_tag(G, s, tag)) for tag in tags]
    for r in routes:
        if r.nodes[-1] != ("dst", d):  # pragma: no cover - the wiring guarantees it
            raise RuntimeError(f"tag {r.tag} from {s} reached {r.nodes[-1]}, not ('dst', {d})")
    return routes


def switches(G: nx.DiGraph, stage: int | None = None) -> list[Node]:
    """The switches of the network (of one stage if ``stage`` is given), by stage and index."""
    return sorted(n for n, kind in G.nodes(data="kind") if kind == "sw" and (stage is None or n[1] == stage))


def internal_switches(G: nx.DiGraph) -> list[Node]:
    """The switches of the stages between the first and the last, by stage and index.

    A fault of a first- or last-stage switch is not an internal network fault: it cuts
    both processors attached to it (its two sources, or its two destinations) from the
    network and counts as a fault of both processors (see :func:`processors_of_switch`).
    Only internal faults are tolerated by the extra stage.
    """
    last = G.graph["stages"] - 1
    return [n for n in switches(G) if 0 < n[1] < last]


def internal_links(G: nx.DiGraph) -> list[Link]:
    """The switch-to-switch links, sorted; links from sources and to destinations are not internal.

    A fault of a processor's link to the first stage or from the last stage cuts that
    processor's output or input and counts as a fault of the processor.
    """
    return sorted((u, v) for u, v in G.edges if u[0] == "sw" and v[0] == "sw")


def processors_of_switch(G: nx.DiGraph, sw: Node) -> tuple[int, ...]:
    """The processors whose fault a fault of switch ``sw`` amounts to, sorted.

    A first-stage switch: the two processors whose outputs (sources) enter it; a
    last-stage switch: the two whose inputs (destinations) leave it (both, for a
    one-stage network); an internal switch: none (``()``), since the network routes
    around it.
    """
    if sw not in G or G.nodes[sw].get("kind") != "sw":
        raise ValueError(f"not a switch of this network: {sw!r}")
    procs: set[int] = set()
    if sw[1] == 0:
        procs.update(u[1] for u in G.predecessors(sw))
    if sw[1] == G.graph["stages"] - 1:
        procs.update(v[1] for v in G.successors(sw))
    return tuple(sorted(procs))
