"""Load experiments on the URPP network: uniform random traffic, offered load against latency,
accepted throughput and the share of hops cut through (BookSim style)."""

from __future__ import annotations

import math
from collections.abc import Generator, Iterable
from dataclasses import dataclass
from typing import Any

import simpy

from ..sim.simulation import Simulation
from .switching import SwitchingConfig, SwitchNetwork
from .topology import build_esdn

__all__ = ["LoadRow", "offered_load_sweep", "run_uniform_traffic"]


# -- load experiments ----------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class LoadRow:
    """One point of :func:`offered_load_sweep` (measured after the warm-up).

    Attributes:
        offered_load: messages generated per processor per message time ``L/B``
            (the share of a processor link's capacity offered).
        accepted_throughput: messages delivered (first copies) per processor per ``L/B``.
        latency_mean_s: mean latency, send to first delivery, of the messages sent after
            the warm-up and delivered by the end, seconds (send-queue time included).
        network_latency_mean_s: the same from the start on the processor link, seconds.
        cut_through_fraction: share of switch hops cut through.
        sent, delivered: messages sent and delivered after the warm-up.
        duplicates: copies received after the first, after the warm-up.
        lost: messages all of whose copies were dropped, after the warm-up.
        backlog: messages still waiting in the send queues at the end.
    """

    offered_load: float
    accepted_throughput: float
    latency_mean_s: float
    network_latency_mean_s: float
    cut_through_fraction: float
    sent: int
    delivered: int
    duplicates: int
    lost: int
    backlog: int


def _traffic(
    sim: Simulation,
    net: SwitchNetwork,
    p: int,
    rate_per_s: float,
    length_bits: int,
    multicast: bool,
    stop_s: float,
) -> Generator[simpy.Event, Any, None]:
    rng = sim.stream(f"urpp/traffic/{p}")
    n = net.n_ports
    while True:
        yield sim.timeout(float(rng.exponential(1.0 / rate_per_s)))
        if sim.now >= stop_s:
            return
        d = int(rng.integers(n - 1))
        net.send(p, d + 1 if d >= p else d, length_bits, multicast=multicast)


def run_uniform_traffic(
    n_ports: int,
    load: float,
    *,
    config: SwitchingConfig | None = None,
    length_bits: int = 1024,
    multicast: bool = True,
    duration_slots: float = 500.0,
    warmup_slots: float = 100.0,
    seed: int = 0,
    extra_stage: bool = True,
) -> tuple[Simulation, SwitchNetwork]:
    """Run uniform random traffic on a fresh network; return the simulation and network.

    Each processor sends messages of ``length_bits`` to uniformly chosen other
    processors, as a Poisson process of ``load`` messages per message time ``L/B``
    (stream ``urpp/traffic/<i>``), for ``duration_slots`` message times; the counters
    start over after ``warmup_slots``.
    """
    if not load > 0:
        raise ValueError(f"load must be > 0, got {load}")
    if not 0 <= warmup_slots < duration_slots:
        raise ValueError(f"warmup_slots must be in [0, duration_slots), got {warmup_slots}")
    cfg = config if config is not None else SwitchingConfig()
    t_msg = length_bits / cfg.bandwidth_bps
    sim = Simulation(seed, events="none")
    net = SwitchNetwork(sim, build_esdn(n_ports, extra_stage=extra_stage), cfg)
    until = duration_slots * t_msg
    for p in range(n_ports):
        sim.process(_traffic(sim, net, p, load / t_msg, length_bits, multicast, until))
    sim.run(until, warmup=warmup_slots * t_msg)
    return sim, net


def _row(net: SwitchNetwork, load: float, warmup_s: float, end_s: float, t_msg: float) -> LoadRow:
    recs = [r for r in net.records if r.sent_s >= warmup_s]
    done = [r for r in recs if r.delivered]
    window = end_s - warmup_s
    accepted = sum(1 for r in net.records if r.delivered and r.delivered_s >= warmup_s)
    st = net.stats
    return LoadRow(
        offered_load=load,
        accepted_throughput=accepted * t_msg / (net.n_ports * window),
        latency_mean_s=sum(r.latency_s for r in done) / len(done) if done else math.nan,
        network_latency_mean_s=sum(r.delivered_s - r.injected_s for r in done) / len(done) if done else math.nan,
        cut_through_fraction=st.cut_through_fraction,
        sent=len(recs),
        delivered=accepted,
        duplicates=st.duplicates,
        lost=st.lost,
        backlog=sum(1 for r in net.records if math.isnan(r.injected_s) and r.outstanding > 0),
    )


def offered_load_sweep(
    n_ports: int,
    loads: Iterable[float],
    *,
    config: SwitchingConfig | None = None,
    length_bits: int = 1024,
    multicast: bool = True,
    duration_slots: float = 500.0,
    warmup_slots: float = 100.0,
    seed: int = 0,
    extra_stage: bool = True,
) -> list[LoadRow]:
    """Average latency, accepted throughput and cut-through share against offered load.

    One fresh run of uniform random traffic per load (see :func:`run_uniform_traffic`;
    the same seed for every load, so the loads share random numbers), measured from
    ``warmup_slots`` to ``duration_slots`` message times ``L/B``. Offered load and
    accepted throughput are in messages per processor per ``L/B`` (BookSim's
    latency-against-offered-load table).

    >>> rows = offered_load_sweep(8, [0.1], duration_slots=60.0, warmup_slots=10.0, seed=1)
    >>> rows[0].offered_load, 0.0 < rows[0].accepted_throughput < 0.2, rows[0].lost
    (0.1, True, 0)
    """
    cfg = config if config is not None else SwitchingConfig()
    t_msg = length_bits / cfg.bandwidth_bps
    rows = []
    for load in loads:
        sim, net = run_uniform_traffic(
            n_ports,
            load,
            config=cfg,
            length_bits=length_bits,
            multicast=multicast,
            duration_slots=duration_slots,
            warmup_slots=warmup_slots,
            seed=seed,
            extra_stage=extra_stage,
        )
        rows.append(_row(net, float(load), warmup_slots * t_msg, sim.now, t_msg))
    return rows
