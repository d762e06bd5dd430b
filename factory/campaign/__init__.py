"""Campaigns: many (design point, replication) runs of one scenario, in parallel.

::

    from factory.campaign import run_campaign
    df = run_campaign("campaign.toml", workers=4, out="out/")  # one row per (point, replication)

The campaign file format is documented in :mod:`factory.campaign.spec` (which
loads it), its tables and their bounds in :mod:`factory.campaign.schema`, what it
means (design points, seeds) in :mod:`factory.campaign.design`, the result folder in
:mod:`factory.campaign.store`, the backends and retries in
:mod:`factory.campaign.runner`, the command in :mod:`factory.cli.campaign`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_namespace

if TYPE_CHECKING:
    from .replication import Task, run_replication
    from .runner import MAX_ATTEMPTS, results_frame, run_campaign
    from .spec import Campaign, CampaignError, Condition, DesignPoint, Factor, FaultSet, load_campaign
    from .store import ResultStore

__all__ = [
    "MAX_ATTEMPTS",
    "Campaign",
    "CampaignError",
    "Condition",
    "DesignPoint",
    "Factor",
    "FaultSet",
    "ResultStore",
    "Task",
    "load_campaign",
    "results_frame",
    "run_campaign",
    "run_replication",
]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "Task": (".replication", "Task"),
    "run_replication": (".replication", "run_replication"),
    "MAX_ATTEMPTS": (".runner", "MAX_ATTEMPTS"),
    "results_frame": (".runner", "results_frame"),
    "run_campaign": (".runner", "run_campaign"),
    "Campaign": (".spec", "Campaign"),
    "CampaignError": (".spec", "CampaignError"),
    "Condition": (".spec", "Condition"),
    "DesignPoint": (".spec", "DesignPoint"),
    "Factor": (".spec", "Factor"),
    "FaultSet": (".spec", "FaultSet"),
    "load_campaign": (".spec", "load_campaign"),
    "ResultStore": (".store", "ResultStore"),
}


__getattr__, __dir__ = lazy_namespace(__name__, _LAZY, __all__, globals())
