"""Link kinds: today's link is the registered kind ``switched`` (the default), a scenario
chooses the kind per link table, and a new kind is a new class (also after a load)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

import factory
from factory.network.topology import LINK_KINDS, SwitchedLink, Transfer, register_link_kind
from factory.scenario import ScenarioError

ROOT = Path(__file__).resolve().parents[2]
FLEX = ROOT / "scenarios" / "flexible_cell.toml"


class TracedLink(SwitchedLink):
    """A switched link that keeps the sizes of the transfers offered to it."""

    __slots__ = ("offered",)
    kind = "traced"

    def __init__(self, *args: Any) -> None:
        super().__init__(*args)
        self.offered: list[int] = []

    def offer(self, t: Transfer, d: int) -> None:
        self.offered.append(t.size_bytes)
        super().offer(t, d)

    def stats(self) -> dict[str, Any]:
        return {**super().stats(), "offered": len(self.offered)}


@pytest.fixture
def traced() -> Iterator[type[TracedLink]]:
    register_link_kind(TracedLink)
    try:
        yield TracedLink
    finally:
        del LINK_KINDS["traced"]


def test_the_default_kind_is_switched_and_an_unknown_kind_is_one_line() -> None:
    scn = factory.load_scenario(FLEX)
    assert scn.network.backbone.kind == "switched" and list(LINK_KINDS) == ["switched"]
    with pytest.raises(ScenarioError) as err:
        factory.load_scenario(FLEX, ["network.backbone.kind=carrier-pigeon"])
    assert str(err.value).endswith("network.backbone.kind: got 'carrier-pigeon' (expected one of: switched)"), str(
        err.value
    )


@pytest.mark.timeout(120)
def test_a_kind_registered_after_a_load_is_chosen_per_link_table(traced: type[TracedLink]) -> None:
    base = factory.run(FLEX, until="30m", warmup="0s", events="none")
    models: list[Any] = []
    res = factory.run(
        FLEX,
        until="30m",
        warmup="0s",
        events="none",
        overrides=["network.areas.cell.lan.kind=traced"],
        on_model=models.append,
    )
    net = models[0].network
    kinds = {name: type(link) for name, link in net.links.items()}
    lan = sorted(n for n, k in kinds.items() if k is TracedLink)
    # the cell's LAN links (of its two computers) are traced; its uplink stays switched
    assert lan == ["network/host-cell", "network/vision_pc-cell"]
    assert kinds["network/cell-backbone"] is SwitchedLink
    offered = sum(len(net.links[n].offered) for n in lan)
    sent = sum(net.links[n].n_sent for n in lan)
    assert offered == sent > 0
    rows = {row["link"]: row for row in net.link_table()}
    assert rows[lan[0]]["offered"] == len(net.links[lan[0]].offered) and "offered" not in rows["network/cell-backbone"]
    # the same behaviour as the switched link: the same run
    assert res.digest() == base.digest()
