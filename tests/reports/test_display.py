"""Numbers a person reads are rounded for display only; the stored values stay exact."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from factory.reports import display_frame, display_number, format_tables, quantity_of, write_csv
from factory.reports.display import RESIDUE_FLOOR

#: A station table as the simulation computes it: two waits that are zero in exact arithmetic
#: come out as float residue.
STATIONS = pd.DataFrame(
    {
        "station": ["cv-f12", "R10", "cv-b12"],
        "utilization": [0.24731, 0.49312, 0.23113],
        "starved_share": [0.75269, 0.50688, 0.76887 - 1e-17],
        "mean_wait_s": [7.98e-16, 0.0026712, 3.2e-15],
        "mean_queue_len": [0.24721, 6.823e-05, 0.23461],
        "parts_out": [89.0, 92.0, 84.0],
    }
)


def _row(text: str, station: str) -> list[str]:
    (line,) = [ln for ln in text.splitlines() if ln.split() and ln.split()[0] == station]
    return line.split()


def test_residue_is_shown_as_zero_and_ordinary_values_keep_their_meaning() -> None:
    text = format_tables({"stations": STATIONS})
    assert "e-16" not in text and "e-15" not in text
    header = text.splitlines()[1].split()
    units = ["utilization", "[%]", "starved_share", "[%]", "mean_wait_s", "[s]", "mean_queue_len", "parts_out"]
    assert header == ["station", *units, "[parts]"]
    assert _row(text, "cv-f12") == ["cv-f12", "24.7", "75.3", "0", "0.2472", "89"]
    assert _row(text, "R10") == ["R10", "49.3", "50.7", "0.002671", "6.823e-05", "92"]
    assert _row(text, "cv-b12") == ["cv-b12", "23.1", "76.9", "0", "0.2346", "84"]


def test_the_stored_csv_keeps_the_exact_values(tmp_path: Path) -> None:
    (path,) = write_csv({"stations": STATIONS}, tmp_path)
    back = pd.read_csv(path)
    assert back["mean_wait_s"].tolist() == [7.98e-16, 0.0026712, 3.2e-15]
    pd.testing.assert_frame_equal(back, STATIONS)  # every float reads back bit for bit


def test_a_kpi_table_is_shown_by_the_quantity_of_each_row() -> None:
    kpis = pd.DataFrame(
        {
            "kpi": ["parts_out", "lead_time_mean_s", "line_oee", "fault_detect_mean_s", "npv", "bottleneck"],
            "value": [151, 3.2e-15, 0.741427, math.nan, -12345.678, "identify"],
        }
    )
    assert display_frame(kpis)["value"].tolist() == ["151", "0", "0.7414", "-", "-12346", "identify"]


@pytest.mark.parametrize(
    ("name", "tolerance"),
    [
        ("lead_time_mean_s", lambda x: 5e-4 * abs(x)),  # 4 significant digits
        ("throughput_per_hour", lambda x: 5e-4 * abs(x)),
        ("starved_share", lambda x: 5e-4),  # percent with one decimal: 0.05 points
        ("roi_percent", lambda x: 0.05),
        ("npv", lambda x: 0.5 if abs(x) >= 100 else 0.005),  # whole dollars from 100 up, else cents
        ("dpmo", lambda x: 5e-4 * abs(x)),
    ],
)
def test_displayed_numbers_read_back_within_their_rounding(name: str, tolerance) -> None:
    rng = np.random.default_rng(4)
    quantity = quantity_of(name)
    values = np.concatenate([10.0 ** rng.uniform(-6, 7, 300) * rng.choice([-1, 1], 300), [0.0, 1.0, 0.5]])
    if quantity == "share":
        values = rng.uniform(0, 1, 300)
    for x in values:
        text = display_number(float(x), quantity)
        shown = float(text) / (100.0 if quantity == "share" else 1.0)
        if abs(x) < RESIDUE_FLOOR[quantity]:
            assert shown == 0.0
        else:
            assert abs(shown - x) <= tolerance(x) * (1 + 1e-9), (name, x, text)
        assert "e+" not in text  # large values in full


def test_counts_stay_exact_and_missing_values_are_marked() -> None:
    assert [display_number(v, "count") for v in (0, 12, 36960.0, 2.5, 1e-12)] == ["0", "12", "36960", "2.5", "0"]
    assert display_number(math.nan, "duration") == "-" and display_number(None, missing="–") == "–"
    assert display_number(True) == "yes" and display_number(-1e-13, "duration") == "0"
    # no absolute floor for plain numbers (tiny probabilities), only relative to their column
    assert display_number(1e-15, "number") == "1e-15"
    assert display_number(1e-15, "number", scale=2.0) == "0"


def test_the_html_tables_show_numbers_rounded_too() -> None:
    from factory.reports.html_page import table_html

    t = pd.DataFrame({"station": ["m1"], "mean_wait_s": [7.98e-16], "starved_share": [0.25], "servers": [2]})
    page = table_html(t, "stations")
    cells = [c.split(">", 1)[1] for c in page.split("<td")[1:]]
    assert [c.split("<", 1)[0] for c in cells] == ["m1", "0", "25.0", "2"]
