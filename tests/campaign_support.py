"""Shared by the campaign tests: their data files and a comparison of result tables."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

DATA = Path(__file__).resolve().parent / "campaign" / "data"
SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "two_machines.toml"

#: Columns that depend on the machine and the backend, not on the model.
VOLATILE = ["wall_s", "attempts"]


def same_rows(a: pd.DataFrame, b: pd.DataFrame) -> None:
    """``a`` and ``b`` have equal rows, except for wall time and attempts."""
    pd.testing.assert_frame_equal(
        a.drop(columns=VOLATILE).reset_index(drop=True), b.drop(columns=VOLATILE).reset_index(drop=True)
    )


__all__ = ["DATA", "SCENARIO", "VOLATILE", "same_rows"]
