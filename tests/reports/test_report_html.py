"""The HTML reports: self-contained, the same page for the same results, and drawn in Chromium.

A run with failures and a synthetic campaign (see test_report_tables.py) are turned
into HTML. Everything that can be checked on the page's text always runs: the page
is self-contained (no external URL, no script or style sheet fetched, images and
plots inline), the same results give the same bytes (in this process and in a fresh
one), every expected ``figure.plot`` holds a well-formed inline SVG that draws
something and has a caption, every expected table is there with units in its
headers, and every link of the page leads to a part of it. Only the rendering needs
a browser: in a real headless Chromium the page logs no console error, every plot
and table takes up room, and a screenshot is not blank (skipped without
``/usr/bin/chromium`` and ``/usr/bin/chromedriver``).
"""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from html.parser import HTMLParser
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

RUN_TABLES = ("table-kpis", "table-station-states", "table-availability", "table-oee", "table-bottleneck")
CAMPAIGN_TABLES = ("table-kpi-means", "table-paired", "table-fault-loss", "table-mission", "table-roi")
SVG = "{http://www.w3.org/2000/svg}"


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
def run_page(run_report: RunReport, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_html(run_report, tmp_path_factory.mktemp("run-page") / "run.html")


@pytest.fixture(scope="module")
def campaign_page(campaign_report: CampaignReport, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_html(campaign_report, tmp_path_factory.mktemp("campaign-page") / "campaign.html")


# ---------------------------------------------------------------------------- checks on the text


class _Page(HTMLParser):
    """The parts of a page the checks look at: every tag with its attributes, the ids,
    the links, and per ``figure.plot`` its id, whether it holds an ``<svg>`` and its caption."""

    def __init__(self, text: str) -> None:
        super().__init__(convert_charrefs=True)
        self.tags: list[tuple[str, dict[str, str]]] = []
        self.ids: list[str] = []
        self.figures: list[dict[str, Any]] = []
        self.tables: dict[str, dict[str, Any]] = {}
        self._figure: dict[str, Any] | None = None
        self._caption = False
        self._table: dict[str, Any] | None = None
        self._cell: str | None = None
        self.feed(text)
        self.close()

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = {k: v or "" for k, v in attrs}
        self.tags.append((tag, a))
        if "id" in a:
            self.ids.append(a["id"])
        if tag == "figure" and "plot" in a.get("class", "").split():
            self._figure = {"id": a.get("id", ""), "svg": 0, "caption": ""}
            self.figures.append(self._figure)
        elif tag == "svg" and self._figure is not None:
            self._figure["svg"] += 1
        elif tag == "figcaption":
            self._caption = True
        elif tag == "table":
            self._table = {"headers": [], "rows": 0}
            self.tables[a.get("id", "")] = self._table
        elif tag == "th" and self._table is not None:
            self._cell = ""
        elif tag == "tr" and self._table is not None:
            self._table["rows"] += 1

    def handle_endtag(self, tag: str) -> None:
        if tag == "figure":
            self._figure = None
        elif tag == "figcaption":
            self._caption = False
        elif tag == "table":
            self._table = None
        elif tag == "th" and self._table is not None and self._cell is not None:
            self._table["headers"].append(self._cell)
            self._cell = None

    def handle_data(self, data: str) -> None:
        if self._caption and self._figure is not None:
            self._figure["caption"] += data
        if self._cell is not None:
            self._cell += data


def _self_contained(text: str) -> None:
    """Nothing on the page is fetched from elsewhere: no script, no external style sheet,
    frame or object, every link and source within the page or a data: URL, images inline."""
    assert text.startswith("<!DOCTYPE html>")
    page = _Page(text)
    tags = {t for t, _ in page.tags}
    assert not tags & {"script", "iframe", "frame", "object", "embed", "base", "audio", "video", "source"}, tags
    for tag, attrs in page.tags:
        for name in ("src", "href", "xlink:href", "srcset", "data", "poster", "action"):
            value = attrs.get(name)
            if value is not None:
                assert value.startswith(("#", "data:")), f"<{tag} {name}={value!r}>: a link to another resource"
        if tag == "link":
            assert attrs.get("rel") == "icon" and attrs.get("href", "").startswith("data:"), attrs
        if tag == "img":
            assert attrs.get("src", "").startswith("data:image/"), attrs  # images inline
    # the same in the inline SVGs and the style sheet (attributes the HTML parser sees as text)
    assert not re.search(r"""(?:src|href)\s*=\s*["'](?!#|data:)""", text), "a link to another resource"
    assert not re.search(r"url\(\s*['\"]?(?!#|data:)", text), "a CSS url() to another resource"
    assert "@import" not in text
    assert "http://" not in text.replace("http://www.w3.org/", "") and "https://" not in text


def _check_text(text: str, figures: tuple[str, ...], tables: tuple[str, ...]) -> _Page:
    """The page's plots and tables, from its text."""
    _self_contained(text)
    page = _Page(text)
    assert [f["id"] for f in page.figures] == list(figures)
    for fig in page.figures:
        assert fig["svg"] == 1, fig["id"]
        assert len(fig["caption"].strip()) > 40, fig["id"]
    # each plot is a well-formed SVG of a sensible size that draws something
    svgs = re.findall(r'<figure class="plot" id="([^"]+)">\s*(<svg .*?</svg>)\s*<figcaption>', text, flags=re.DOTALL)
    assert [fid for fid, _ in svgs] == list(figures)
    for fid, svg in svgs:
        root = ET.fromstring(svg)
        assert root.tag == f"{SVG}svg" and root.get("aria-label") == fid
        width, height = (float(root.get(k, "0").removesuffix("pt")) for k in ("width", "height"))
        assert width > 400 and height > 100, (fid, width, height)
        assert len(root.findall(f".//{SVG}path")) + len(root.findall(f".//{SVG}use")) > 10, fid
        assert root.findall(f".//{SVG}text"), fid  # text stays text (axis labels)
    # every link of the page leads to one part of it: the section bar, and the SVGs' own
    # references (clip paths, glyphs), whose ids are salted with the figure id
    references = [v[1:] for _, attrs in page.tags for k, v in attrs.items() if k.endswith("href") and v[:1] == "#"]
    references += re.findall(r"url\(#([^)]+)\)", text)
    assert references
    count = {i: 0 for i in references}
    for i in page.ids:
        if i in count:
            count[i] += 1
    assert all(n == 1 for n in count.values()), sorted(i for i, n in count.items() if n != 1)[:5]
    for table_id in tables:
        assert table_id in page.tables, table_id
        assert page.tables[table_id]["rows"] >= 2, table_id  # a header and at least one row
    return page


def test_run_page_from_its_text(run_report: RunReport, run_page: Path) -> None:
    text = run_page.read_text(encoding="utf-8")
    page = _check_text(text, RUN_FIGURES, RUN_TABLES)
    headers = page.tables["table-availability"]["headers"] + page.tables["table-station-states"]["headers"]
    assert "mttr_s [s]" in headers and "productive [%]" in headers  # units in the headers, shares in %
    assert len(page.tables["table-station-states"]["headers"]) == 2 + 8  # station, kind, the eight states
    assert f"seed {run_report.summary['seed']}" in text and str(run_report.summary["digest"]) in text


def test_campaign_page_from_its_text(campaign_report: CampaignReport, campaign_page: Path) -> None:
    text = campaign_page.read_text(encoding="utf-8")
    page = _check_text(text, CAMPAIGN_FIGURES, CAMPAIGN_TABLES)
    assert "Clopper" in text
    assert "unit" in page.tables["table-kpi-means"]["headers"]  # the unit of each row's values
    assert page.tables["table-points"]["rows"] == 1 + len(campaign_report.points)


def test_the_same_results_give_the_same_page(
    run_report: RunReport, campaign_report: CampaignReport, run_page: Path, campaign_page: Path
) -> None:
    """The folders read afresh and rendered again, after other plots were drawn in this process
    (matplotlib's counters have moved on): the same bytes as the pages written first."""
    again = load_report(run_report.path)
    assert isinstance(again, RunReport)
    assert run_report_html(again).encode() == run_page.read_bytes()
    again_c = load_report(campaign_report.path)
    assert isinstance(again_c, CampaignReport)
    assert campaign_report_html(again_c).encode() == campaign_page.read_bytes()


_FRESH = """
import sys
from factory.reports.report import load_report, write_html
for folder, out in zip(sys.argv[1::2], sys.argv[2::2]):
    write_html(load_report(folder), out)
"""


@pytest.mark.timeout(180)
def test_the_same_results_give_the_same_page_in_a_fresh_process(
    run_page: Path, campaign_page: Path, run_report: RunReport, campaign_report: CampaignReport
) -> None:
    """Another process, with another hash seed, writes the same bytes: nothing of this
    process's state (ids, counters, set order) leaks into the page."""
    pairs = [(run_report.path, run_page), (campaign_report.path, campaign_page)]
    args = [str(a) for folder, page in pairs for a in (folder, page.with_name(f"fresh-{page.name}"))]
    env = {**os.environ, "PYTHONHASHSEED": "12345"}
    done = subprocess.run([sys.executable, "-c", _FRESH, *args], capture_output=True, text=True, timeout=170, env=env)
    assert done.returncode == 0, done.stderr
    for _, page in pairs:
        assert page.with_name(f"fresh-{page.name}").read_bytes() == page.read_bytes(), page.name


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
    figures = tuple(f for f in RUN_FIGURES if f not in ("state-timeline", "bottleneck"))
    _check_text(text, figures, ("table-kpis", "table-station-states", "table-oee"))
    assert "no state events" in text


# ---------------------------------------------------------------------------- the rendering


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
def test_run_report_in_chromium(run_page: Path, driver: Any, tmp_path: Path) -> None:
    _check_page(driver, run_page, RUN_FIGURES, tmp_path / "run.png")


@pytest.mark.timeout(180)
@needs_chromium
def test_campaign_report_in_chromium(campaign_page: Path, driver: Any, tmp_path: Path) -> None:
    _check_page(driver, campaign_page, CAMPAIGN_FIGURES, tmp_path / "campaign.png")
