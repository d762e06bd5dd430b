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

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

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


def __getattr__(name: str) -> Any:
    """A public name, imported from its module on first use, or a sub-module."""
    if name in _LAZY:
        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(module, __name__), attr)
    elif not name.startswith("__") and importlib.util.find_spec(f"{__name__}.{name}") is not None:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
