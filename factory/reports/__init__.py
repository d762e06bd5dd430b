"""Reports: pure functions over result tables — KPIs, OEE, bottlenecks, availability,
statistics across replications, fault-campaign measures, economics — and the report of a
results folder (tables, CSV, one HTML page)."""

from __future__ import annotations

import importlib
import importlib.util
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .availability import availability_table
    from .bottleneck import active_periods, bottleneck, bottleneck_shares, state_intervals
    from .campaign import clopper_pearson, detection, fault_costs, fault_loss, mission_reliability
    from .display import display_frame, display_number, quantity_of
    from .economics import RobotInvestment, annualize, downtime_cost, economics_kpis, macrs_rates
    from .kpis import (
        MESSAGE_COLUMNS,
        SHARE_COLUMNS,
        STATION_COLUMNS,
        capacity_kpis,
        down_minutes,
        fault_kpis,
        line_kpis,
        line_wip,
        message_kpis,
        message_summary,
        station_table,
        wip_integral_from_parts,
    )
    from .oee import SIX_BIG_LOSSES, line_oee, oee_table, oee_waterfall
    from .orders import SIGMA_SHIFT, order_backlog, order_kpis, poisson_upper, quality_kpis, sigma_level
    from .report import CampaignReport, ReportError, RunReport, load_report, report_tables, write_html
    from .results import READ_COLUMNS, ResultsError, RunTables, live_kpis, read_run_tables, recompute_kpis, run_kpis
    from .statistics import (
        ConfidenceInterval,
        mean_ci,
        mser,
        mser_warmup,
        paired_comparison,
        paired_difference,
        replications_needed,
        summarize,
    )
    from .tables import format_tables, write_csv
    from .urpp import URPP_KPIS, urpp_kpis

__all__ = [
    "MESSAGE_COLUMNS",
    "READ_COLUMNS",
    "SHARE_COLUMNS",
    "SIGMA_SHIFT",
    "SIX_BIG_LOSSES",
    "STATION_COLUMNS",
    "URPP_KPIS",
    "CampaignReport",
    "ConfidenceInterval",
    "ReportError",
    "ResultsError",
    "RobotInvestment",
    "RunReport",
    "RunTables",
    "active_periods",
    "annualize",
    "availability_table",
    "bottleneck",
    "bottleneck_shares",
    "capacity_kpis",
    "clopper_pearson",
    "detection",
    "display_frame",
    "display_number",
    "down_minutes",
    "downtime_cost",
    "economics_kpis",
    "fault_costs",
    "fault_kpis",
    "fault_loss",
    "format_tables",
    "line_kpis",
    "line_oee",
    "line_wip",
    "live_kpis",
    "load_report",
    "macrs_rates",
    "mean_ci",
    "message_kpis",
    "message_summary",
    "mission_reliability",
    "mser",
    "mser_warmup",
    "oee_table",
    "oee_waterfall",
    "order_backlog",
    "order_kpis",
    "paired_comparison",
    "paired_difference",
    "poisson_upper",
    "quality_kpis",
    "quantity_of",
    "read_run_tables",
    "recompute_kpis",
    "replications_needed",
    "report_tables",
    "run_kpis",
    "sigma_level",
    "state_intervals",
    "station_table",
    "summarize",
    "urpp_kpis",
    "wip_integral_from_parts",
    "write_csv",
    "write_html",
]

#: Where each public name is defined: it is imported on first use (PEP 562), so importing
#: the package imports none of its modules.
_LAZY: dict[str, tuple[str, str]] = {
    "availability_table": (".availability", "availability_table"),
    "active_periods": (".bottleneck", "active_periods"),
    "bottleneck": (".bottleneck", "bottleneck"),
    "bottleneck_shares": (".bottleneck", "bottleneck_shares"),
    "state_intervals": (".bottleneck", "state_intervals"),
    "clopper_pearson": (".campaign", "clopper_pearson"),
    "detection": (".campaign", "detection"),
    "fault_costs": (".campaign", "fault_costs"),
    "fault_loss": (".campaign", "fault_loss"),
    "mission_reliability": (".campaign", "mission_reliability"),
    "display_frame": (".display", "display_frame"),
    "display_number": (".display", "display_number"),
    "quantity_of": (".display", "quantity_of"),
    "RobotInvestment": (".economics", "RobotInvestment"),
    "annualize": (".economics", "annualize"),
    "downtime_cost": (".economics", "downtime_cost"),
    "economics_kpis": (".economics", "economics_kpis"),
    "macrs_rates": (".economics", "macrs_rates"),
    "MESSAGE_COLUMNS": (".kpis", "MESSAGE_COLUMNS"),
    "SHARE_COLUMNS": (".kpis", "SHARE_COLUMNS"),
    "STATION_COLUMNS": (".kpis", "STATION_COLUMNS"),
    "capacity_kpis": (".kpis", "capacity_kpis"),
    "down_minutes": (".kpis", "down_minutes"),
    "fault_kpis": (".kpis", "fault_kpis"),
    "line_kpis": (".kpis", "line_kpis"),
    "line_wip": (".kpis", "line_wip"),
    "message_kpis": (".kpis", "message_kpis"),
    "message_summary": (".kpis", "message_summary"),
    "station_table": (".kpis", "station_table"),
    "wip_integral_from_parts": (".kpis", "wip_integral_from_parts"),
    "SIX_BIG_LOSSES": (".oee", "SIX_BIG_LOSSES"),
    "line_oee": (".oee", "line_oee"),
    "oee_table": (".oee", "oee_table"),
    "oee_waterfall": (".oee", "oee_waterfall"),
    "SIGMA_SHIFT": (".orders", "SIGMA_SHIFT"),
    "order_backlog": (".orders", "order_backlog"),
    "order_kpis": (".orders", "order_kpis"),
    "poisson_upper": (".orders", "poisson_upper"),
    "quality_kpis": (".orders", "quality_kpis"),
    "sigma_level": (".orders", "sigma_level"),
    "CampaignReport": (".report", "CampaignReport"),
    "ReportError": (".report", "ReportError"),
    "RunReport": (".report", "RunReport"),
    "load_report": (".report", "load_report"),
    "report_tables": (".report", "report_tables"),
    "write_html": (".report", "write_html"),
    "READ_COLUMNS": (".results", "READ_COLUMNS"),
    "ResultsError": (".results", "ResultsError"),
    "RunTables": (".results", "RunTables"),
    "live_kpis": (".results", "live_kpis"),
    "read_run_tables": (".results", "read_run_tables"),
    "recompute_kpis": (".results", "recompute_kpis"),
    "run_kpis": (".results", "run_kpis"),
    "ConfidenceInterval": (".statistics", "ConfidenceInterval"),
    "mean_ci": (".statistics", "mean_ci"),
    "mser": (".statistics", "mser"),
    "mser_warmup": (".statistics", "mser_warmup"),
    "paired_comparison": (".statistics", "paired_comparison"),
    "paired_difference": (".statistics", "paired_difference"),
    "replications_needed": (".statistics", "replications_needed"),
    "summarize": (".statistics", "summarize"),
    "format_tables": (".tables", "format_tables"),
    "write_csv": (".tables", "write_csv"),
    "URPP_KPIS": (".urpp", "URPP_KPIS"),
    "urpp_kpis": (".urpp", "urpp_kpis"),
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
