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
