"""Reports: pure functions over result tables — KPIs, OEE, bottlenecks, availability,
statistics across replications, fault-campaign measures, economics — and the report of a
results folder (tables, CSV, one HTML page)."""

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
