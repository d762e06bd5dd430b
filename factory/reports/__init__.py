"""Reports: pure functions over result tables (KPIs now; statistics, OEE and
economics as they land)."""

from .kpis import (
    MESSAGE_COLUMNS,
    SHARE_COLUMNS,
    STATION_COLUMNS,
    line_kpis,
    message_kpis,
    message_summary,
    station_table,
    wip_integral_from_parts,
)
from .orders import SIGMA_SHIFT, order_backlog, order_kpis, poisson_upper, quality_kpis, sigma_level

__all__ = [
    "MESSAGE_COLUMNS",
    "SHARE_COLUMNS",
    "SIGMA_SHIFT",
    "STATION_COLUMNS",
    "line_kpis",
    "message_kpis",
    "message_summary",
    "order_backlog",
    "order_kpis",
    "poisson_upper",
    "quality_kpis",
    "sigma_level",
    "station_table",
    "wip_integral_from_parts",
]
