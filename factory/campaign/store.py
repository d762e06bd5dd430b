"""The result store of a campaign: a folder that survives interruptions.

Layout of ``OUT``::

    OUT/campaign.json                       manifest (written once, when OUT is started)
    OUT/replications/<point>-<rep>.parquet  one single-row table per finished replication
    OUT/summary.csv                         mean ± half width per design point (the command)

The manifest holds the store format (:data:`STORE_FORMAT`), the campaign name,
the sha256 of the campaign file's bytes and of the scenario file's, the
scenario's ``inputs`` — every file any design point reads (the product data
files; a factor may point a point at others), each ``{"path", "sha256"}`` with
the path relative to the scenario's folder — and their ``inputs_sha256``
(:mod:`factory.provenance`), the ``versions`` of factory, Python and the
dependencies, the command-line overrides (``replications``, ``until_s``), the
design points (factors, fault set, overrides, faults), the replications, the
seed of every replication and the creation time (UTC).
Every file is written atomically (a temporary file in the same folder, then
``os.replace``) by the parent process. Re-running into ``OUT`` checks the
manifest and skips the replications whose file exists; it refuses (a
:class:`~factory.campaign.spec.CampaignError`, exit code 2) a store of another
format, a changed campaign file, scenario file or input, other versions, other
``--replications`` or another ``--until``, one line naming what differs.
"""

from __future__ import annotations

import datetime as _dt
import json
import logging
import os
import re
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..atomic import write_text_atomic, write_with
from ..provenance import Input, inputs_sha256, version_changes, versions
from ..scenario.loader import load as load_scenario
from ..sim.timeparse import format_duration
from .spec import Campaign, CampaignError

__all__ = ["MANIFEST", "STORE_FORMAT", "ResultStore", "campaign_inputs", "manifest_of"]

log = logging.getLogger(__name__)

#: Version of the store layout (2: the manifest records the inputs and the versions).
STORE_FORMAT = 2
#: Name of the manifest file.
MANIFEST = "campaign.json"

_ROW_FILE = re.compile(r"^(\d+)-(\d+)\.parquet$")


def campaign_inputs(campaign: Campaign) -> tuple[Input, ...]:
    """Every file any design point of ``campaign`` reads, sorted by path (relative to the scenario's folder).

    Each distinct set of overrides is loaded once, now: the hashes are of the files as they are.

    Raises:
        ScenarioError: a design point no longer loads.
    """
    found: dict[str, Input] = {}
    done: set[tuple[str, ...]] = set()
    for point in campaign.points:
        if point.overrides in done:
            continue
        done.add(point.overrides)
        for item in load_scenario(campaign.scenario_path, list(point.overrides)).inputs:
            found.setdefault(item.path, item)
    return tuple(sorted(found.values()))


def manifest_of(campaign: Campaign) -> dict[str, Any]:
    """The manifest of ``campaign`` (JSON-safe); it loads every design point to hash its inputs."""
    inputs = campaign_inputs(campaign)
    return {
        "store_format": STORE_FORMAT,
        "campaign": campaign.name,
        "campaign_file": campaign.path,
        "campaign_sha256": campaign.sha256,
        "scenario_file": campaign.scenario_path,
        "scenario_sha256": campaign.scenario_sha256,
        "inputs": [i.as_dict() for i in inputs],
        "inputs_sha256": inputs_sha256(inputs),
        "versions": versions(),
        "overrides": {"replications": None, "until_s": None, **campaign.overrides},
        "replications": campaign.replications,
        "until_s": campaign.until_s,
        "warmup_s": campaign.warmup_s,
        "seed": campaign.seed,
        "seeds": [campaign.seed_of(r) for r in range(campaign.replications)],
        "baseline": campaign.baseline,
        "points": [p.manifest() for p in campaign.points],
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }


def _horizon(until_s: Any) -> str:
    return "the scenario's until" if until_s is None else format_duration(float(until_s))


class ResultStore:
    """The folder ``out`` of one campaign; see the module docstring for the layout."""

    def __init__(self, out: Path, manifest: dict[str, Any]) -> None:
        self.out = out
        self.manifest = manifest
        self.rows_dir = out / "replications"

    @classmethod
    def open(cls, out: str | os.PathLike[str], campaign: Campaign) -> ResultStore:
        """Start ``out`` for ``campaign``, or resume it if it holds the same campaign.

        Raises:
            CampaignError: ``out`` is not a folder, or it was started for another
                campaign file, scenario file or other command-line overrides.
        """
        root = Path(out)
        if root.exists() and not root.is_dir():
            raise CampaignError(str(out), 0, "", "not a folder (expected a result folder for --out)")
        mpath = root / MANIFEST
        fresh = manifest_of(campaign)
        if mpath.exists():
            try:
                old = json.loads(mpath.read_text(encoding="utf-8"))
            except (OSError, ValueError) as exc:
                raise CampaignError(str(mpath), 0, "", f"unreadable manifest ({exc}) (use a new --out)") from None
            if not isinstance(old, dict):
                raise CampaignError(str(mpath), 0, "", "unreadable manifest (not a JSON object) (use a new --out)")
            cls._check_format(old, str(mpath))
            cls._check(old, fresh, campaign, str(out))
            cls._check_provenance(old, fresh, campaign, str(out), str(mpath))
            store = cls(root, old)
        else:
            if root.exists() and any(root.iterdir()):
                raise CampaignError(str(out), 0, "", "folder is not empty and has no campaign.json (use a new --out)")
            write_text_atomic(mpath, json.dumps(fresh, indent=2) + "\n")
            store = cls(root, fresh)
        store.rows_dir.mkdir(parents=True, exist_ok=True)
        return store

    @staticmethod
    def _check_format(old: dict[str, Any], mpath: str) -> None:
        found = old.get("store_format")
        if found == STORE_FORMAT:
            return
        if isinstance(found, int) and not isinstance(found, bool) and found > STORE_FORMAT:
            why = "started by a newer factory (use it, or a new --out)"
        else:
            why = "started by an older factory, which did not record the inputs and versions (use a new --out)"
        shown = "no store format" if found is None else f"store format {found!r}"
        raise CampaignError(mpath, 0, "", f"{shown} (expected {STORE_FORMAT}): {why}")

    @staticmethod
    def _check_provenance(old: dict[str, Any], fresh: dict[str, Any], campaign: Campaign, out: str, mpath: str) -> None:
        if old.get("inputs_sha256") != fresh["inputs_sha256"]:
            then = {str(i.get("path")): i.get("sha256") for i in old.get("inputs") or [] if isinstance(i, dict)}
            now = {i["path"]: i["sha256"] for i in fresh["inputs"]}
            folder = Path(campaign.scenario_path).parent
            for rel in sorted(set(then) | set(now)):
                if then.get(rel) == now.get(rel):
                    continue
                if rel not in then:
                    what = f"input {rel} is read now but was not when {out} was started"
                elif rel not in now:
                    what = f"input {rel} was read when {out} was started but is not now"
                else:
                    what = f"input {rel} changed since {out} was started"
                raise CampaignError(str(folder / rel), 0, "", f"{what} (use a new --out)")
            raise CampaignError(mpath, 0, "", f"inputs_sha256 differs from that of {out} (use a new --out)")
        changes = version_changes(old.get("versions") or {}, fresh["versions"])
        if changes:
            raise CampaignError(
                mpath,
                0,
                "",
                f"{out} was started under other versions: {', '.join(changes)} "
                "(resume under those versions, or use a new --out)",
            )

    @staticmethod
    def _check(old: dict[str, Any], fresh: dict[str, Any], campaign: Campaign, out: str) -> None:
        if old.get("campaign_sha256") != fresh["campaign_sha256"]:
            raise CampaignError(
                campaign.path, 0, "", f"campaign file changed since {out} was started (use a new --out)"
            )
        if old.get("scenario_sha256") != fresh["scenario_sha256"]:
            raise CampaignError(
                campaign.scenario_path, 0, "", f"scenario file changed since {out} was started (use a new --out)"
            )
        if old.get("replications") != fresh["replications"]:
            raise CampaignError(
                "--replications",
                0,
                "",
                f"{fresh['replications']} replications differ from the {old.get('replications')} of {out}"
                f" (use --replications {old.get('replications')} or a new --out)",
            )
        if old.get("until_s") != fresh["until_s"]:
            then, now = (_horizon(v) for v in (old.get("until_s"), fresh["until_s"]))
            hint = (
                "no --until"
                if old.get("until_s") is None or old["overrides"].get("until_s") is None
                else f"--until {then}"
            )
            raise CampaignError(
                "--until", 0, "", f"horizon {now} differs from the {then} of {out} (use {hint} or a new --out)"
            )

    def path_of(self, point_index: int, replication: int) -> Path:
        """The file of one replication."""
        return self.rows_dir / f"{point_index}-{replication}.parquet"

    def finished(self) -> set[tuple[int, int]]:
        """``(point_index, replication)`` of every replication with a file."""
        out: set[tuple[int, int]] = set()
        if self.rows_dir.is_dir():
            for entry in os.scandir(self.rows_dir):
                m = _ROW_FILE.match(entry.name)
                if m:
                    out.add((int(m.group(1)), int(m.group(2))))
        return out

    def read(self, point_index: int, replication: int) -> dict[str, Any]:
        """The row of one finished replication."""
        rows: list[dict[str, Any]] = pq.read_table(self.path_of(point_index, replication)).to_pylist()
        return rows[0]

    def write(self, row: dict[str, Any]) -> None:
        """Write one row atomically to its replication file."""
        table = pa.Table.from_pylist([row])
        target = self.path_of(int(row["point_index"]), int(row["replication"]))
        write_with(target, lambda p: pq.write_table(table, p))
        log.debug("wrote %s", target)

    def write_summary(self, summary: pd.DataFrame) -> Path:
        """Write ``summary.csv`` atomically; returns its path."""
        target = self.out / "summary.csv"
        write_with(target, lambda p: summary.to_csv(p, index=False, float_format="%.10g"))
        return target
