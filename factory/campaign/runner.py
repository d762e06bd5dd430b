"""Run a campaign: serially, on a local process pool, or on a Dask cluster.

>>> import pathlib, tempfile
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "c.toml").write_text('''
... [campaign]
... name = "doc"
... scenario = "%s"
... replications = 2
... until = "1h"
... warmup = "0s"
... [[factors]]
... name = "servers"
... key = "stations.m1.servers"
... values = [1, 2]
... ''' % (pathlib.Path(__file__).parents[2] / "scenarios" / "two_machines.toml"))
>>> df = run_campaign(d / "c.toml")
>>> list(df["point"]), list(df["seed"])
(['servers=1|none', 'servers=1|none', 'servers=2|none', 'servers=2|none'], [0, 1, 0, 1])

Every replication runs in a worker (:func:`~factory.campaign.replication.run_replication`)
and comes back as a row; the parent stamps the attempts, writes the row to the
store and reports progress. A model error is a failed row, not retried. A
worker that dies (``BrokenProcessPool``; Dask ``KilledWorker`` or a closed
comm) costs the replications it was running an attempt; they are run again —
on a local pool first one at a time, so a crash is pinned on its replication —
up to :data:`MAX_ATTEMPTS`, then recorded failed with ``worker crashed 3 times``.
"""

from __future__ import annotations

import concurrent.futures as cf
import logging
import multiprocessing
import os
import uuid
from collections import deque
from collections.abc import Callable, Iterable
from concurrent.futures.process import BrokenProcessPool
from typing import Any

import pandas as pd

from ..network.transport import Transport, TransportError, transport_of
from .replication import FIXED_COLUMNS, RUN_COLUMNS, Task, failed_row, run_replication, task_for, worker_init
from .spec import Campaign, CampaignError, load_campaign
from .store import ResultStore

__all__ = ["MAX_ATTEMPTS", "Progress", "results_frame", "run_campaign", "run_tasks"]

log = logging.getLogger(__name__)

#: Attempts of a replication whose worker keeps dying.
MAX_ATTEMPTS = 3

#: ``progress(done, total)``: replications finished (including resumed ones) of all selected.
Progress = Callable[[int, int], None]
Deliver = Callable[[dict[str, Any]], None]
Worker = Callable[[Task], dict[str, Any]]


def run_campaign(
    path: str | os.PathLike[str],
    *,
    workers: int = 1,
    scheduler: str | None = None,
    out: str | os.PathLike[str] | None = None,
    replications: int | None = None,
    until: float | str | None = None,
    only: str | None = None,
    progress: Progress | None = None,
    bus: Transport | str = "local",
) -> pd.DataFrame:
    """Run the campaign file ``path``; return one row per (design point, replication).

    Args:
        path: the campaign file (see :mod:`factory.campaign.spec`).
        workers: local worker processes (1 and no ``scheduler``: serial, in-process).
        scheduler: address of a Dask scheduler (``tcp://HOST:PORT``).
        out: result folder (resumable); ``None`` keeps the results in memory only.
        replications: replace the file's ``replications``.
        until: replace the file's ``until`` (seconds or a duration).
        only: ``POINT:REP`` (one pair) or ``POINT`` (its replications), POINT by name or index.
        progress: called as ``progress(done, total)``.
        bus: the transport of every replication's messages (a name: its default options).
            A campaign may use a transport whose
            :meth:`~factory.network.transport.Transport.check_campaign` passes: ``local``,
            and ``zenoh`` with a private socket per run (no ``listen``), no injection and
            no agents (nobody watches a replication; the digests are the local ones).

    Returns:
        The rows sorted by (point_index, replication): point, point_index, fault_set,
        the factors, replication, seed, status, error, attempts, wall_s (s), digest,
        the scalar KPIs, down_minutes (min) and mission; ``df.attrs`` holds
        ``campaign`` (its name) and ``baseline`` (the baseline point's name).

    Raises:
        CampaignError: invalid campaign file, arguments or result folder.
        KeyboardInterrupt: interrupted; the finished replications are in ``out``.
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CampaignError("--workers", 0, "", f"got {workers!r} (expected a whole number >= 1)")
    try:
        transport = transport_of(bus)
        transport.check_campaign()
    except TransportError as exc:
        raise CampaignError("--bus", 0, "", f"{transport.name}: {exc}") from None
    except ValueError as exc:
        raise CampaignError("--bus", 0, "", str(exc)) from None
    campaign = load_campaign(path, replications=replications, until=until)
    tasks = [task_for(campaign, p, r, transport) for p, r in campaign.select(only)]
    client = _connect(scheduler) if scheduler is not None else None
    try:
        store = ResultStore.open(out, campaign) if out is not None else None
        rows: dict[tuple[int, int], dict[str, Any]] = {}
        if store is not None:
            finished = store.finished()
            for t in tasks:
                if t.key in finished:
                    rows[t.key] = store.read(*t.key)
        pending = [t for t in tasks if t.key not in rows]
        total = len(tasks)
        if progress is not None:
            progress(len(rows), total)
        log.info("campaign %s: %d replications, %d to run", campaign.name, total, len(pending))

        def deliver(row: dict[str, Any]) -> None:
            if store is not None:
                store.write(row)
            rows[(int(row["point_index"]), int(row["replication"]))] = row
            if progress is not None:
                progress(len(rows), total)

        if client is not None:
            _run_dask(client, pending, deliver, campaign.name)
        else:
            run_tasks(pending, deliver, workers=workers)
    finally:
        if client is not None:
            client.close()
    df = results_frame([rows[t.key] for t in tasks], campaign)
    df.attrs.update({"campaign": campaign.name, "baseline": campaign.baseline})
    return df


def results_frame(rows: Iterable[dict[str, Any]], campaign: Campaign) -> pd.DataFrame:
    """The result table of ``rows`` with the documented column order and dtypes."""
    ordered = sorted(rows, key=lambda r: (int(r["point_index"]), int(r["replication"])))
    factor_cols = [f.name for f in campaign.factors]
    head = [*FIXED_COLUMNS, *factor_cols, *RUN_COLUMNS]
    kpis: dict[str, None] = {}
    for row in ordered:
        for key in row:
            if key not in head and key not in ("down_minutes", "mission"):
                kpis.setdefault(key)
    columns = [*head, *kpis, "down_minutes", "mission"]
    df = pd.DataFrame.from_records(ordered, columns=columns)
    df["mission"] = df["mission"].astype("boolean")
    for col in ("point_index", "replication", "seed", "attempts"):
        df[col] = df[col].astype("int64")
    df["error"] = df["error"].fillna("").astype(str)
    df["digest"] = df["digest"].fillna("").astype(str)
    return df.reset_index(drop=True)


# -- local backends ------------------------------------------------------------
def run_tasks(tasks: list[Task], deliver: Deliver, *, workers: int = 1, function: Worker = run_replication) -> None:
    """Run ``tasks`` serially (``workers == 1``) or on a spawned process pool; ``deliver`` each row.

    ``function`` runs one task in a worker (a module-level function, picklable by
    reference); the default is :func:`~factory.campaign.replication.run_replication`.
    """
    if not tasks:
        return
    if workers == 1:
        for t in tasks:
            deliver(function(t))
        return
    attempts: dict[tuple[int, int], int] = {}
    queue: deque[Task] = deque(tasks)
    while queue:
        suspects = [t for t in queue if attempts.get(t.key, 0) > 0]
        if suspects:  # run the replications of a crashed pool alone, to find the one that crashes
            batch, width = suspects, 1
        else:
            batch, width = list(queue), min(workers, len(queue))
        for t in batch:
            queue.remove(t)
        queue.extend(_pool_round(batch, width, attempts, deliver, function))


def _pool_round(
    batch: list[Task], width: int, attempts: dict[tuple[int, int], int], deliver: Deliver, function: Worker
) -> list[Task]:
    """Run ``batch`` on one pool of ``width`` processes, at most ``width`` at a time;
    return the tasks to run again after a crash."""
    todo = deque(batch)
    again: list[Task] = []
    ctx = multiprocessing.get_context("spawn")
    pool = cf.ProcessPoolExecutor(max_workers=width, mp_context=ctx, initializer=worker_init)
    running: dict[cf.Future[dict[str, Any]], Task] = {}
    broken = False
    try:
        while todo or running:
            while todo and not broken and len(running) < width:
                t = todo.popleft()
                try:
                    running[pool.submit(function, t)] = t
                except BrokenProcessPool:
                    todo.appendleft(t)
                    broken = True
            if not running:
                break
            done, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for fut in done:
                t = running.pop(fut)
                try:
                    row = fut.result()
                except BrokenProcessPool:
                    broken = True
                    n = attempts[t.key] = attempts.get(t.key, 0) + 1
                    log.warning("replication %s:%d: worker crashed (attempt %d)", t.point, t.replication, n)
                    if n >= MAX_ATTEMPTS:
                        deliver(failed_row(t, f"worker crashed {n} times", n))
                    else:
                        again.append(t)
                    continue
                except Exception as exc:  # the task could not be run at all (e.g. not picklable)
                    row = failed_row(t, f"{type(exc).__name__}: {exc}", attempts.get(t.key, 0) + 1)
                else:
                    row["attempts"] = attempts.get(t.key, 0) + 1
                deliver(row)
            if broken and not running:
                break
    except BaseException:
        _kill(pool)
        raise
    pool.shutdown(wait=True, cancel_futures=True)
    return again + list(todo)


def _kill(pool: cf.ProcessPoolExecutor) -> None:
    """Stop a pool now (Ctrl-C): cancel what waits, terminate the workers."""
    found = getattr(pool, "_processes", None)  # the pool has no public way to kill its workers
    procs = list(found.values()) if isinstance(found, dict) else []
    pool.shutdown(wait=False, cancel_futures=True)
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)


# -- Dask ----------------------------------------------------------------------
def _connect(scheduler: str) -> Any:
    if not isinstance(scheduler, str) or "://" not in scheduler:
        raise CampaignError("--scheduler", 0, "", f"got {scheduler!r} (expected an address such as tcp://HOST:PORT)")
    try:
        import distributed
    except ImportError:
        raise CampaignError(
            "--scheduler", 0, "", "dask distributed is not installed (expected: pip install 'factory[dask]')"
        ) from None
    try:
        return distributed.Client(scheduler, timeout="10s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise CampaignError("--scheduler", 0, "", f"cannot connect to {scheduler}: {exc}") from None


def _crash_types() -> tuple[type[BaseException], ...]:
    from distributed.comm.core import CommClosedError
    from distributed.scheduler import KilledWorker

    return (KilledWorker, CommClosedError)


def _run_dask(client: Any, tasks: list[Task], deliver: Deliver, name: str) -> None:
    """Run ``tasks`` on a Dask cluster (one future per replication, unique keys)."""
    if not tasks:
        return
    import distributed

    crashes = _crash_types()
    attempts: dict[tuple[int, int], int] = {}
    tag = uuid.uuid4().hex[:8]

    def submit(t: Task) -> Any:
        n = attempts.get(t.key, 0)
        key = f"factory-campaign-{name}-{t.point_index}-{t.replication}-a{n}-{tag}"
        fut = client.submit(run_replication, t, pure=False, key=key)
        owner[fut.key] = t
        return fut

    owner: dict[str, Task] = {}
    futures = [submit(t) for t in tasks]
    submitted = list(futures)
    pending = distributed.as_completed(futures)
    try:
        for fut in pending:
            t = owner.pop(fut.key)
            try:
                row = fut.result()
            except crashes as exc:
                n = attempts[t.key] = attempts.get(t.key, 0) + 1
                log.warning("replication %s:%d: worker crashed (attempt %d): %s", t.point, t.replication, n, exc)
                if n >= MAX_ATTEMPTS:
                    deliver(failed_row(t, f"worker crashed {n} times", n))
                else:
                    fut2 = submit(t)
                    submitted.append(fut2)
                    pending.add(fut2)
                continue
            except Exception as exc:
                row = failed_row(t, f"{type(exc).__name__}: {exc}", attempts.get(t.key, 0) + 1)
            else:
                row["attempts"] = attempts.get(t.key, 0) + 1
            deliver(row)
            fut.release()
    except BaseException:
        client.cancel(submitted)
        raise
