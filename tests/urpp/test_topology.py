"""The extra-stage delta network: sizes, tag routing against networkx, the two disjoint
paths, tolerance of any single internal switch or link fault, names and errors."""

from __future__ import annotations

import itertools
import math

import networkx as nx
import pytest

from factory.urpp.topology import (
    Route,
    build_esdn,
    disjoint_paths,
    internal_links,
    internal_switches,
    link_name,
    node_name,
    processors_of_switch,
    route_by_tag,
    switches,
)


@pytest.mark.parametrize(("n", "stages", "n_switches"), [(4, 3, 6), (8, 4, 16), (16, 5, 40), (64, 7, 224)])
def test_sizes_with_extra_stage(n: int, stages: int, n_switches: int) -> None:
    G = build_esdn(n)
    assert G.graph["stages"] == stages
    assert len(switches(G)) == n_switches
    assert all(len(switches(G, s)) == n // 2 for s in range(stages))
    # every switch is 2x2, every source one output, every destination one input
    for sw in switches(G):
        assert G.in_degree(sw) == 2 and G.out_degree(sw) == 2
        assert sorted(G.edges[sw, v]["port"] for v in G.successors(sw)) == [0, 1]
        assert sorted(G.edges[u, sw]["in_port"] for u in G.predecessors(sw)) == [0, 1]
    for i in range(n):
        assert G.out_degree(("src", i)) == 1 and G.in_degree(("src", i)) == 0
        assert G.in_degree(("dst", i)) == 1 and G.out_degree(("dst", i)) == 0


@pytest.mark.parametrize("n", [2, 4, 8, 16, 64])
def test_sizes_without_extra_stage(n: int) -> None:
    G = build_esdn(n, extra_stage=False)
    k = int(math.log2(n))
    assert G.graph["stages"] == k
    assert len(switches(G)) == (n // 2) * k  # Patel: (N/2) log2 N switches


@pytest.mark.parametrize("n", [4, 8, 16])
@pytest.mark.parametrize("extra", [True, False])
def test_tag_routes_are_all_simple_paths(n: int, extra: bool) -> None:
    G = build_esdn(n, extra_stage=extra)
    for s, d in itertools.product(range(n), repeat=2):
        routes = disjoint_paths(G, s, d)
        by_tag = {r.nodes for r in routes}
        by_nx = {tuple(p) for p in nx.all_simple_paths(G, ("src", s), ("dst", d))}
        assert by_tag == by_nx
        assert len(routes) == (2 if extra else 1)
        for r in routes:
            assert route_by_tag(G, s, r.tag) == r.nodes
            # the tag is the port taken at each switch
            assert tuple(G.edges[u, v]["port"] for u, v in r.links[1:]) == r.tag


@pytest.mark.parametrize("n", [4, 8, 16, 32, 64])
def test_two_paths_share_only_first_and_last_switch(n: int) -> None:
    G = build_esdn(n)
    for s, d in itertools.product(range(n), repeat=2):
        a, b = disjoint_paths(G, s, d)
        assert a.tag[1:] == b.tag[1:] and (a.tag[0], b.tag[0]) == (0, 1)
        assert set(a.switches) & set(b.switches) == {a.switches[0], a.switches[-1]}
        assert a.switches[0] == b.switches[0] and a.switches[-1] == b.switches[-1]
        assert not set(a.links[1:-1]) & set(b.links[1:-1])  # no switch-to-switch link shared


def _all_connected(G: nx.DiGraph, n: int) -> bool:
    targets = {("dst", j) for j in range(n)}
    return all(targets <= nx.descendants(G, ("src", i)) for i in range(n))


@pytest.mark.parametrize("n", [8, 16, 32])
def test_any_single_internal_fault_is_tolerated(n: int) -> None:
    G = build_esdn(n)
    assert _all_connected(G, n)
    for sw in internal_switches(G):
        H = G.copy()
        H.remove_node(sw)
        assert _all_connected(H, n), sw
    for u, v in internal_links(G):
        H = G.copy()
        H.remove_edge(u, v)
        assert _all_connected(H, n), (u, v)


@pytest.mark.parametrize("n", [8, 16])
def test_without_extra_stage_an_internal_fault_disconnects(n: int) -> None:
    G = build_esdn(n, extra_stage=False)
    for u, v in internal_links(G):
        H = G.copy()
        H.remove_edge(u, v)
        assert not _all_connected(H, n)


def test_internal_sets() -> None:
    G = build_esdn(8)
    assert {sw[1] for sw in internal_switches(G)} == {1, 2}
    assert len(internal_switches(G)) == 8
    links = internal_links(G)
    assert len(links) == 3 * 8  # three gaps between four stages, N lines each
    assert all(u[0] == "sw" and v[0] == "sw" and v[1] == u[1] + 1 for u, v in links)


@pytest.mark.parametrize("n", [4, 8, 16])
def test_processors_of_switch(n: int) -> None:
    G = build_esdn(n)
    last = G.graph["stages"] - 1
    seen_src: list[int] = []
    seen_dst: list[int] = []
    for sw in switches(G):
        procs = processors_of_switch(G, sw)
        if sw[1] == 0:
            assert len(procs) == 2
            seen_src += procs
            # removing it cuts exactly these processors' outputs
            H = G.copy()
            H.remove_node(sw)
            cut = [i for i in range(n) if not any(H.has_edge(("src", i), v) for v in G.successors(("src", i)))]
            assert tuple(cut) == procs
        elif sw[1] == last:
            assert procs == (2 * sw[2], 2 * sw[2] + 1)
            seen_dst += procs
        else:
            assert procs == ()
    assert sorted(seen_src) == sorted(seen_dst) == list(range(n))
    with pytest.raises(ValueError, match="not a switch"):
        processors_of_switch(G, ("src", 0))


def test_one_stage_network() -> None:
    G = build_esdn(2, extra_stage=False)
    assert processors_of_switch(G, ("sw", 0, 0)) == (0, 1)
    assert internal_switches(G) == [] and internal_links(G) == []
    assert [r.tag for r in disjoint_paths(G, 1, 0)] == [(0,)]


def test_names() -> None:
    G = build_esdn(8)
    names = [d for _, d in G.nodes(data="name")] + [d for _, _, d in G.edges(data="name")]
    assert len(names) == len(set(names))
    assert all(name.startswith("urpp/") for name in names)
    assert G.nodes[("sw", 2, 3)]["name"] == "urpp/sw/2-3" == node_name(("sw", 2, 3))
    assert G.nodes[("dst", 7)]["name"] == "urpp/dst/7"
    for u, v, name in G.edges(data="name"):
        assert name == link_name(u, v)
    src = ("src", 5)
    (first,) = G.successors(src)
    assert G.edges[src, first]["name"] == f"urpp/link/src5-sw0.{first[2]}"
    (last,) = G.predecessors(("dst", 2))
    assert G.edges[last, ("dst", 2)]["name"] == f"urpp/link/sw3.{last[2]}-dst2"
    assert link_name(("sw", 0, 3), ("sw", 1, 6)) == "urpp/link/sw0.3-sw1.6"


def test_route_dataclass_is_frozen() -> None:
    r = disjoint_paths(build_esdn(4), 0, 3)[0]
    assert isinstance(r, Route)
    with pytest.raises(AttributeError):
        r.tag = (1, 1, 1)  # type: ignore[misc]
    assert r.nodes[0] == ("src", 0) and r.nodes[-1] == ("dst", 3)
    assert len(r.switches) == 3 and len(r.links) == 4


@pytest.mark.parametrize("bad", [0, 1, 3, 6, 12, -4, 2.0, True, "8"])
def test_bad_sizes(bad: object) -> None:
    with pytest.raises(ValueError, match="power of two"):
        build_esdn(bad)  # type: ignore[arg-type]


def test_two_ports_with_extra_stage_is_refused() -> None:
    with pytest.raises(ValueError, match="n_ports >= 4"):
        build_esdn(2)


def test_bad_routes() -> None:
    G = build_esdn(8)
    with pytest.raises(ValueError, match="4 digits"):
        route_by_tag(G, 0, (0, 1, 1))
    with pytest.raises(ValueError, match="4 digits"):
        route_by_tag(G, 0, (0, 1, 2, 0))
    with pytest.raises(ValueError, match="processor"):
        disjoint_paths(G, 8, 0)
    with pytest.raises(ValueError, match="processor"):
        disjoint_paths(G, ("dst", 1), 0)
    assert disjoint_paths(G, ("src", 1), ("dst", 0)) == disjoint_paths(G, 1, 0)
    # a removed link: the tag cannot be followed
    r = disjoint_paths(G, 0, 5)[0]
    H = G.copy()
    H.remove_edge(*r.links[2])
    with pytest.raises(KeyError):
        route_by_tag(H, 0, r.tag)
