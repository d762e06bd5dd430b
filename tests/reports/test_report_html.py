"""The HTML reports open in a real headless Chromium without errors, with every plot drawn.

A run with failures and a synthetic campaign (see test_report_tables.py) are turned
into HTML; the page must be self-contained (no external URL, no script), log no
console error, show every expected ``figure.plot`` with a non-empty SVG inside, and
a screenshot must not be blank.
"""

from __future__ import annotations

import io
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from test_report_tables import make_campaign_folder, make_run_folder

from factory.reports.html import CAMPAIGN_FIGURES, RUN_FIGURES, campaign_report_html, run_report_html
from factory.reports.report import CampaignReport, RunReport, load_report, write_html

CHROMIUM = Path("/usr/bin/chromium")
CHROMEDRIVER = Path("/usr/bin/chromedriver")

needs_chromium = pytest.mark.skipif(
    not CHROMIUM.exists() or not CHROMEDRIVER.exists(),
    reason="needs Debian's chromium and chromedriver (/usr/bin/chromium, /usr/bin/chromedriver); CI installs them",
)


@pytest.fixture(scope="module")
def run_report(tmp_path_factory: pytest.TempPathFactory) -> RunReport:
    report = load_report(make_run_folder(tmp_path_factory.mktemp("run")))
    assert isinstance(report, RunReport)
    return report


@pytest.fixture(scope="module")
def campaign_report(tmp_path_factory: pytest.TempPathFactory) -> CampaignReport:
    report = load_report(make_campaign_folder(tmp_path_factory.mktemp("campaign")))
    assert isinstance(report, CampaignReport)
    return report


@pytest.fixture(scope="module")
def driver() -> Iterator[Any]:
    if not CHROMIUM.exists() or not CHROMEDRIVER.exists():
        pytest.skip("needs /usr/bin/chromium and /usr/bin/chromedriver (CI installs them)")
    from selenium import webdriver
    from selenium.webdriver.chrome.options import Options
    from selenium.webdriver.chrome.service import Service

    options = Options()
    for arg in (
        "--headless=new",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-dev-shm-usage",
        "--window-size=1280,1024",
    ):
        options.add_argument(arg)
    options.binary_location = str(CHROMIUM)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(str(CHROMEDRIVER)), options=options)
    try:
        yield drv
    finally:
        drv.quit()


def _self_contained(text: str) -> None:
    assert text.startswith("<!DOCTYPE html>")
    assert "<script" not in text.lower()
    assert not re.search(r"""(?:src|href)\s*=\s*["'](?!#|data:)""", text), "a link to another resource"
    assert not re.search(r"url\(\s*['\"]?(?!#|data:)", text), "a CSS url() to another resource"
    assert "http://" not in text.replace("http://www.w3.org/", "") and "https://" not in text


def _check_page(driver: Any, path: Path, figures: tuple[str, ...], shot: Path) -> None:
    from PIL import Image
    from selenium.webdriver.support.ui import WebDriverWait

    driver.get(path.as_uri())
    # a big page on a busy machine may still be parsing when get() returns
    WebDriverWait(driver, 60).until(lambda d: d.execute_script("return document.readyState") == "complete")
    found = driver.execute_script("return Array.from(document.querySelectorAll('figure.plot')).map(f => f.id)")
    assert list(found) == list(figures)
    for fig in driver.find_elements("css selector", "figure.plot"):
        fid = fig.get_attribute("id")
        assert fig.size["width"] > 100 and fig.size["height"] > 100, (fid, fig.size)
        svg = fig.find_element("css selector", "svg, img")
        rect = driver.execute_script("return arguments[0].getBoundingClientRect().toJSON()", svg)
        assert rect["width"] > 100 and rect["height"] > 50, (fid, rect)
        assert fig.find_element("css selector", "figcaption").text.strip(), fid
    tables = driver.find_elements("css selector", "table")
    assert tables and all(t.size["height"] > 0 for t in tables)
    errors = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
    assert not errors, errors

    png = driver.get_screenshot_as_png()
    shot.write_bytes(png)
    pixels = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    assert pixels.shape[0] > 500 and pixels.shape[1] > 500
    non_white = (pixels < 245).any(axis=2).mean()
    assert non_white > 0.01, f"only {non_white:.2%} non-white pixels"
    colours = len(np.unique(pixels.reshape(-1, 3)[::7], axis=0))
    assert colours > 20, f"only {colours} distinct colours"


@pytest.mark.timeout(180)
@needs_chromium
def test_run_report_in_chromium(run_report: RunReport, driver: Any, tmp_path: Path) -> None:
    page = write_html(run_report, tmp_path / "run.html")
    text = page.read_text(encoding="utf-8")
    _self_contained(text)
    assert run_report_html(run_report) == text  # deterministic: same results, same page
    for table_id in ("table-kpis", "table-station-states", "table-availability", "table-oee", "table-bottleneck"):
        assert f'id="{table_id}"' in text
    assert "mttr_s [s]" in text and "productive [%]" in text
    _check_page(driver, page, RUN_FIGURES, tmp_path / "run.png")


@pytest.mark.timeout(180)
@needs_chromium
def test_campaign_report_in_chromium(campaign_report: CampaignReport, driver: Any, tmp_path: Path) -> None:
    page = write_html(campaign_report, tmp_path / "campaign.html")
    text = page.read_text(encoding="utf-8")
    _self_contained(text)
    assert campaign_report_html(campaign_report) == text
    for table_id in ("table-kpi-means", "table-paired", "table-fault-loss", "table-mission", "table-roi"):
        assert f'id="{table_id}"' in text
    assert "Clopper" in text
    _check_page(driver, page, CAMPAIGN_FIGURES, tmp_path / "campaign.png")


def test_run_report_without_events(run_report: RunReport, tmp_path: Path) -> None:
    """A run kept without events still gives a page: the event-based parts are left out with a note."""
    folder = tmp_path / "no-events"
    folder.mkdir()
    for f in run_report.path.iterdir():
        (folder / f.name).write_bytes(f.read_bytes())
    events = pd.read_parquet(folder / "events.parquet")
    events.iloc[0:0].to_parquet(folder / "events.parquet", index=False)
    report = load_report(folder)
    assert isinstance(report, RunReport)
    text = run_report_html(report)
    assert 'id="state-timeline"' not in text and 'id="bottleneck"' not in text
    assert 'id="throughput"' in text and 'id="station-states"' in text and 'id="oee-waterfall"' in text
    assert "no state events" in text
