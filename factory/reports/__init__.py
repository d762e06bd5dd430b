"""Reports: pure functions over result tables (KPIs now; statistics, OEE and
economics as they land)."""

from .kpis import SHARE_COLUMNS, STATION_COLUMNS, line_kpis, station_table, wip_integral_from_parts

__all__ = ["SHARE_COLUMNS", "STATION_COLUMNS", "line_kpis", "station_table", "wip_integral_from_parts"]
