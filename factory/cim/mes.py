"""The MES: shop-floor state in an embedded SQLite database.

The MES computer keeps what the shop floor needs to know and a user may want to
query with any SQLite tool, in these tables:

* ``work_orders`` — every released work order: order, serial number, variant,
  when it was placed, released and started (the pallet loaded), its status
  (``released``, ``in-process``, ``shipped``, ``scrapped``) and the last area it
  finished; a rebuilt order has one row per work order;
* ``genealogy`` — for every unit (serial), the component lots that went into it
  and where, from the consumption reports of the cells: what the simulated
  operations actually consumed;
* ``inventory_transactions`` — material issued to units (negative) and refills
  received (positive), by part number and lot;
* ``quality_results`` — every inspection and test result, by serial;
* ``machine_files`` — the programs of every device.

It is written while the run goes on, into a temporary file, which
``RunResult.save()`` moves into the results folder as ``mes.sqlite``.
"""

from __future__ import annotations

import os
import sqlite3
import tempfile
from typing import Any, Literal

from pydantic import Field

from ..network.bus import Delivery
from ..network.messages import (
    ConsumptionReport,
    InventoryUpdate,
    OperationComplete,
    OperationStart,
    QualityResult,
    WorkOrderRelease,
)
from ..sim.simulation import Simulation
from .computers import CimContext, Computer, ComputerConfig, register_computer_kind

__all__ = ["MES_TABLES", "MesComputer", "MesConfig"]

#: Rows of the append-only tables kept in memory before they are written.
_BATCH_ROWS = 5000

MES_TABLES = {
    "work_orders": (
        "work_order TEXT PRIMARY KEY, order_id TEXT, serial TEXT, variant TEXT, placed_s REAL, "
        "released_s REAL, started_s REAL, status TEXT, completed_s REAL, last_area TEXT"
    ),
    "genealogy": (
        "serial TEXT, work_order TEXT, part_number TEXT, lot TEXT, qty INTEGER, defects INTEGER, source TEXT, t_s REAL"
    ),
    "inventory_transactions": (
        "t_s REAL, location TEXT, part_number TEXT, lot TEXT, delta INTEGER, reason TEXT, work_order TEXT"
    ),
    "quality_results": "serial TEXT, work_order TEXT, station TEXT, test TEXT, passed INTEGER, result TEXT, t_s REAL",
    "machine_files": (
        "device TEXT, program TEXT, version INTEGER, size_bytes INTEGER, load_s REAL, capability TEXT, calibration TEXT"
    ),
}


class MesConfig(ComputerConfig):
    """The MES (`kind = "mes"`): the shop-floor database."""

    doc_title = "MES"

    kind: Literal["mes"] = "mes"
    final_area: str | None = Field(None, description="Area whose completion means a work order is shipped.")


@register_computer_kind
class MesComputer(Computer):
    """See the module docstring."""

    kind = "mes"
    config_type = MesConfig
    config: MesConfig

    def __init__(self, sim: Simulation, config: MesConfig, ctx: CimContext) -> None:
        super().__init__(sim, config, ctx)
        fd, self.path_db = tempfile.mkstemp(prefix="factory-mes-", suffix=".sqlite")
        os.close(fd)
        self.db = sqlite3.connect(self.path_db)
        self.db.execute("PRAGMA journal_mode = MEMORY")
        self.db.execute("PRAGMA synchronous = OFF")
        for table, columns in MES_TABLES.items():
            self.db.execute(f"CREATE TABLE {table} ({columns})")
        self.db.executemany(
            "INSERT INTO machine_files VALUES (?, ?, ?, ?, ?, ?, ?)",
            [
                (p.device, p.program, p.version, p.size_bytes, p.load, p.capability, p.calibration)
                for p in ctx.machine_files.programs
            ],
        )
        self.serials: dict[str, str] = {}
        self.n_rows = 0
        self._rows: dict[str, list[tuple[Any, ...]]] = {
            "genealogy": [],
            "inventory_transactions": [],
            "quality_results": [],
        }
        self._n_buffered = 0

    def on_message(self, delivery: Delivery) -> None:
        msg = delivery.message
        db = self.db
        if isinstance(msg, WorkOrderRelease):
            self.serials[msg.work_order_id] = msg.serial
            db.execute(
                "INSERT OR IGNORE INTO work_orders VALUES (?, ?, ?, ?, ?, ?, NULL, 'released', NULL, NULL)",
                (msg.work_order_id, msg.order_id, msg.serial, msg.variant, msg.placed_s, msg.released_s),
            )
        elif isinstance(msg, ConsumptionReport):
            serial = self.serials.get(msg.work_order_id, "")
            rows = list(zip(msg.part_numbers, msg.lots, msg.quantities, msg.defects, strict=True))
            self._append(
                "genealogy",
                [(serial, msg.work_order_id, pn, lot, q, d, msg.source, msg.t_s) for pn, lot, q, d in rows],
            )
            self._append(
                "inventory_transactions",
                [(msg.t_s, msg.source, pn, lot, -q, "issue", msg.work_order_id) for pn, lot, q, _ in rows],
            )
        elif isinstance(msg, InventoryUpdate):
            self._append(
                "inventory_transactions",
                [(self.sim.now, msg.location, msg.part_number, msg.lot, msg.delta, msg.reason, "")],
            )
        elif isinstance(msg, QualityResult):
            row = (
                self.serials.get(msg.work_order_id, ""),
                msg.work_order_id,
                msg.station,
                msg.test,
                int(msg.passed),
                msg.result,
                msg.t_s,
            )
            self._append("quality_results", [row])
        elif isinstance(msg, OperationStart) and msg.operation.startswith("area:"):
            db.execute(
                "UPDATE work_orders SET status = 'in-process', started_s = ? "
                "WHERE work_order = ? AND started_s IS NULL",
                (msg.t_s, msg.work_order_id),
            )
        elif isinstance(msg, OperationComplete) and msg.operation.startswith("area:"):
            area = msg.operation.removeprefix("area:")
            status = (
                "scrapped" if msg.result == "scrap" else "shipped" if area == self.config.final_area else "in-process"
            )
            db.execute(
                "UPDATE work_orders SET status = ?, last_area = ?, completed_s = ? WHERE work_order = ?",
                (status, msg.operation.removeprefix("area:"), msg.t_s, msg.work_order_id),
            )

    def _append(self, table: str, rows: list[tuple[Any, ...]]) -> None:
        """Rows for an append-only table: written in batches, in the order they came."""
        self._rows[table].extend(rows)
        self.n_rows += len(rows)
        self._n_buffered += len(rows)
        if self._n_buffered >= _BATCH_ROWS:
            self._write()

    def _write(self) -> None:
        for table, rows in self._rows.items():
            if rows:
                marks = ", ".join("?" * len(rows[0]))
                self.db.executemany(f"INSERT INTO {table} VALUES ({marks})", rows)
                rows.clear()
        self._n_buffered = 0
        self.db.commit()  # each batch its own transaction: SQLite holds no run-long one

    def database_file(self) -> str:
        """Commit and close the database; its (temporary) file."""
        if self.db is not None:
            self._write()
            self.db.commit()
            self.db.close()
            self.db = None  # type: ignore[assignment]
        return self.path_db

    def stats(self) -> dict[str, Any]:
        return {**super().stats(), "db_rows": self.n_rows}
